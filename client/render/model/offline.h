// Takes on disk (or fetched from the history) shown in every mode without a server: the expert
// performs, the player's take is replayed, or the player's take drives the gated playback as if
// it were live. The results of a take on disk are computed with ComputeFeedback, with what the
// gate did that the take records (FeedbackOptionsFor); those of a session on a server are the
// feedback the server stored.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "emotion/playback.h"
#include "emotion/routine.h"
#include "model/source.h"

namespace emotion::render {

// The words spoken for each coach event (issue: spoken prompts).
std::string ReachedPrompt(const Milestone& m);       // "Prayer pose. Bring your palms together..."
std::string CompletedPrompt(const Milestone& m);     // the milestone's encouragement
std::string FinishedPrompt(const Routine& routine);  // "Well done. That was the sun salutation."
// The gate's hint (CoachEvent::kAssist): "Try to raise your left arm about 20 degrees."
std::string AssistPrompt(const std::string& hint);
// Instead of the encouragement when the gate's policy let the player go on without the pose.
std::string SkippedPrompt();

class OfflineSession final : public ViewSource {
 public:
  // `player_path` may be empty (expert playback only); `expert_path` empty: the routine's expert
  // take (MakeExpertTake); `routine_id` empty: the take's routine, else sun-salutation.
  static Result<std::unique_ptr<OfflineSession>> Open(const std::string& player_path,
                                                      const std::string& expert_path,
                                                      const std::string& routine_id);
  // `server_feedback`: for a session on a server, the feedback the server stored for it (the
  // one the therapist's report shows), shown in the results as it is, or why there is none, shown
  // instead: the results of a session on a server are never computed here. Without it (takes on
  // disk) the results are computed from the takes, rated with the player take's gate records.
  static Result<std::unique_ptr<OfflineSession>> FromTakes(
      Routine routine, Take expert, std::optional<Take> player, std::string source,
      std::optional<Result<Feedback>> server_feedback = std::nullopt);

  // The view at time t of the mode's timeline. Prompts of coach events after the previous call's
  // time and up to t are appended to `prompts` (if given); going back in time starts over
  // silently. In expert playback milestone k's ReachedPrompt comes as the expert sets off toward
  // it (ExpertCueTimeS). Results are computed once, on first use.
  ViewState View(Mode mode, double t, std::vector<Prompt>* prompts) override;
  double Duration(Mode mode) const override;
  // Expert and playback: the third milestone; live: holding the first.
  double TypicalTime(Mode mode) const override;
  // Playback with a player take, else expert playback.
  Mode DefaultMode() const override { return player_ ? Mode::kPlayback : Mode::kExpert; }

  // Expert playback: when the expert sets off toward milestone k (1..N): the take's start for the
  // first, the end of the expert's hold of k-1 for the others. The banner names k from then on.
  double ExpertCueTimeS(std::uint32_t k) const;

  const Routine& routine() const { return routine_; }
  const Take& expert() const { return expert_; }
  const std::optional<Take>& player() const { return player_; }

 private:
  OfflineSession() = default;
  Status Prepare();
  void FillExpert(ViewState& v, double t, std::vector<Prompt>* prompts);
  void FillLive(ViewState& v, double t, std::vector<Prompt>* prompts);
  void FillResults(ViewState& v);
  void FillMilestone(ViewState& v, std::uint32_t k) const;

  Routine routine_;
  Take expert_;
  std::optional<Take> player_;
  std::string source_;
  std::vector<double> expert_marks_, player_marks_;

  // Live: the gated playback, advanced through the player's frames up to live_frame_.
  std::unique_ptr<GatedPlayback> live_;
  std::size_t live_frame_ = 0;
  double live_t_ = -1;
  PlaybackStep live_step_;
  std::vector<std::uint32_t>
      live_skipped_;  // milestones the replay's gate let the player go on from
  double expert_prompt_t_ = -1;
  std::optional<ResultsView> results_;
  std::optional<Result<Feedback>> server_feedback_;
};

}  // namespace emotion::render

#include "model/offline.h"

#include <algorithm>

#include "emotion/feedback_options.h"
#include "emotion/take_file.h"
#include "model/timeline.h"

namespace emotion::render {
namespace {

// Between milestones, where no gate state says: the player against the expert as the live gate
// compares them (PoseErrorsDeg: heading-aligned, twist weighed), so the colours mean the same.
std::array<SegmentError, kSegmentCount> DirectErrors(const Pose& player, const Pose& target,
                                                     const GateConfig& gate) {
  const std::array<double, kSegmentCount> deg = PoseErrorsDeg(player, target);
  std::array<SegmentError, kSegmentCount> errors{};
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    errors[i].error_deg = deg[i];
    errors[i].weighed = gate.weights[i] > 0;
    errors[i].within = !errors[i].weighed || errors[i].error_deg <= gate.tolerance_deg;
  }
  return errors;
}

// What the client says for a coach event of the gated playback; empty when there is nothing to say.
std::string EventPrompt(const CoachEvent& e, const Routine& routine) {
  if (e.kind == CoachEvent::Kind::kFinished) return FinishedPrompt(routine);
  if (e.milestone < 1 || e.milestone > routine.milestones.size()) return "";
  const Milestone& m = routine.milestones[e.milestone - 1];
  switch (e.kind) {
    case CoachEvent::Kind::kMilestoneReached:
      return ReachedPrompt(m);
    case CoachEvent::Kind::kMilestoneCompleted:
      return e.skipped ? SkippedPrompt() : CompletedPrompt(m);
    case CoachEvent::Kind::kAssist:
      return e.hint.empty() ? "" : AssistPrompt(e.hint);
    case CoachEvent::Kind::kFinished:
      break;
  }
  return "";
}

}  // namespace

std::string ReachedPrompt(const Milestone& m) {
  std::string text = m.title;
  if (!m.instruction.empty()) text += ". " + m.instruction;
  return text;
}

std::string CompletedPrompt(const Milestone& m) {
  return m.encouragement.empty() ? std::string("Well done.") : m.encouragement;
}

std::string FinishedPrompt(const Routine& routine) {
  return "Well done. That was the " + routine.title + ". Take a moment to breathe.";
}

std::string AssistPrompt(const std::string& hint) { return "Try to " + hint + "."; }

std::string SkippedPrompt() { return "That's all right, that one is not easy. Let's go on."; }

Result<std::unique_ptr<OfflineSession>> OfflineSession::Open(const std::string& player_path,
                                                             const std::string& expert_path,
                                                             const std::string& routine_id) {
  std::optional<Take> player;
  if (!player_path.empty()) {
    Result<Take> t = ReadTakeFile(player_path);
    if (!t.ok()) return t.status().WithContext("player take");
    if (t->frames.empty())
      return Status::InvalidArgument("player take " + player_path + " has no frames");
    player = std::move(t).value();
  }
  std::optional<Take> expert;
  if (!expert_path.empty()) {
    Result<Take> t = ReadTakeFile(expert_path);
    if (!t.ok()) return t.status().WithContext("expert take");
    if (t->frames.empty())
      return Status::InvalidArgument("expert take " + expert_path + " has no frames");
    expert = std::move(t).value();
  }
  std::string id = routine_id;
  if (id.empty() && player) id = player->info.routine;
  if (id.empty() && expert) id = expert->info.routine;
  if (id.empty()) id = "sun-salutation";
  Result<Routine> routine = BuiltinRoutine(id);
  if (!routine.ok()) return routine.status().WithContext("routine '" + id + "'");
  if (!expert) {
    auto builtin = BuiltinExpertTake(id);
    if (!builtin.ok()) return builtin.status().WithContext("routine '" + id + "'");
    expert = std::move(*builtin);
  }
  std::string source =
      "offline: " + (player_path.empty() ? std::string("expert ") + routine->id : player_path);
  return FromTakes(std::move(routine).value(), std::move(*expert), std::move(player), source);
}

Result<std::unique_ptr<OfflineSession>> OfflineSession::FromTakes(
    Routine routine, Take expert, std::optional<Take> player, std::string source,
    std::optional<Result<Feedback>> server_feedback) {
  std::unique_ptr<OfflineSession> s(new OfflineSession());
  s->server_feedback_ = std::move(server_feedback);
  s->routine_ = std::move(routine);
  s->expert_ = std::move(expert);
  s->player_ = std::move(player);
  s->source_ = std::move(source);
  const Status prepared = s->Prepare();
  if (!prepared.ok()) return prepared;
  return s;
}

Status OfflineSession::Prepare() {
  if (expert_.frames.empty()) return Status::InvalidArgument("the expert take has no frames");
  Result<std::vector<std::size_t>> marks = MilestoneFrames(expert_);
  if (!marks.ok()) return marks.status().WithContext("expert take");
  if (marks->size() != routine_.milestones.size()) {
    return Status::InvalidArgument("the expert take has " + std::to_string(marks->size()) +
                                   " milestones, routine " + routine_.id + " has " +
                                   std::to_string(routine_.milestones.size()));
  }
  expert_marks_ = MilestoneTimes(expert_);
  if (player_) {
    if (player_->frames.empty()) return Status::InvalidArgument("the player take has no frames");
    player_marks_ = MilestoneTimes(*player_);
  }
  return Status::Ok();
}

double OfflineSession::Duration(Mode mode) const {
  switch (mode) {
    case Mode::kExpert:
      return expert_.frames.back().time_s;
    case Mode::kCalibrate:
    case Mode::kLive:
    case Mode::kPlayback:
      return player_ ? player_->frames.back().time_s : expert_.frames.back().time_s;
    case Mode::kResults:
      return 0;
  }
  return 0;
}

double OfflineSession::TypicalTime(Mode mode) const {
  const std::vector<double>& marks =
      (mode == Mode::kExpert || !player_) ? expert_marks_ : player_marks_;
  const double first = marks.empty() ? 0.0 : marks.front();
  const double hold = routine_.milestones.empty() ? 0.0 : routine_.milestones.front().hold_s;
  switch (mode) {
    case Mode::kExpert:
    case Mode::kPlayback:
      return marks.size() > 2 ? marks[2] : first;
    case Mode::kLive:
      return first + 0.5 * hold;  // the player is holding the first pose
    case Mode::kCalibrate:
    case Mode::kResults:
      return 0;
  }
  return 0;
}

void OfflineSession::FillMilestone(ViewState& v, std::uint32_t k) const {
  v.milestone = k;
  if (k >= 1 && k <= routine_.milestones.size()) {
    const Milestone& m = routine_.milestones[k - 1];
    v.milestone_title = m.title;
    v.instruction = m.instruction;
    v.tolerance_deg = m.gate.tolerance_deg;
    v.milestone_tolerance_deg = m.gate.tolerance_deg;
    v.hold_s = m.gate.hold_s;
  }
}

double OfflineSession::ExpertCueTimeS(std::uint32_t k) const {
  if (k <= 1) return expert_.frames.front().time_s;
  if (k > expert_marks_.size()) return expert_.frames.back().time_s;
  return expert_marks_[k - 2] + routine_.milestones[k - 2].hold_s;
}

ViewState OfflineSession::View(Mode mode, double t, std::vector<Prompt>* prompts) {
  ViewState v;
  v.mode = mode;
  v.title = routine_.title;
  v.source = source_;
  v.duration_s = Duration(mode);
  v.time_s = std::clamp(t, 0.0, std::max(v.duration_s, 0.0));
  v.milestone_count = static_cast<std::uint32_t>(routine_.milestones.size());
  if (player_ && mode != Mode::kExpert) v.player_worn = player_->info.worn;
  switch (mode) {
    case Mode::kCalibrate:
      v.player = player_ ? PoseAt(*player_, v.time_s) : IdentityPose();
      v.status = "offline: the reset buttons need a live session (--server, --session)";
      break;
    case Mode::kExpert:
      FillExpert(v, v.time_s, prompts);
      break;
    case Mode::kLive:
      if (!player_) {
        v.status = "live mode offline needs a player take (--take)";
        FillExpert(v, v.time_s, prompts);
        break;
      }
      FillLive(v, v.time_s, prompts);
      break;
    case Mode::kPlayback:
      if (!player_) {
        v.status = "no player take: showing the expert (--take FILE)";
        FillExpert(v, v.time_s, prompts);
        break;
      }
      v.player = PoseAt(*player_, v.time_s);
      // The expert at the same point of the routine, not the same clock time.
      v.expert = PoseAt(
          expert_,
          TimeAtProgress(expert_marks_, expert_.frames.front().time_s,
                         ProgressAt(player_marks_, player_->frames.front().time_s, v.time_s)));
      FillMilestone(v, static_cast<std::uint32_t>(std::min<std::size_t>(
                           player_marks_.size(),
                           std::lower_bound(player_marks_.begin(), player_marks_.end(), v.time_s) -
                               player_marks_.begin() + 1)));
      break;
    case Mode::kResults:
      FillResults(v);
      if (player_) v.player = player_->frames.back().pose;
      v.expert = expert_.frames.back().pose;
      break;
  }
  return v;
}

void OfflineSession::FillExpert(ViewState& v, double t, std::vector<Prompt>* prompts) {
  v.expert = PoseAt(expert_, t);
  // Milestone k is current from its cue (the end of hold k-1) to the end of its own hold: the
  // player hears what comes while the expert moves into it.
  const auto n = static_cast<std::uint32_t>(expert_marks_.size());
  std::uint32_t k = n == 0 ? 0 : 1;
  while (k < n && ExpertCueTimeS(k + 1) <= t) ++k;
  FillMilestone(v, k);
  v.finished = t >= expert_.frames.back().time_s;
  if (prompts && t > expert_prompt_t_) {
    for (std::uint32_t i = 1; i <= n; ++i) {
      const double cue = ExpertCueTimeS(i);
      if (cue > expert_prompt_t_ && cue <= t) {
        prompts->push_back({cue, ReachedPrompt(routine_.milestones[i - 1])});
      }
    }
  }
  expert_prompt_t_ = t;
}

void OfflineSession::FillLive(ViewState& v, double t, std::vector<Prompt>* prompts) {
  const bool restart = !live_ || t < live_t_;
  if (restart) {
    Result<GatedPlayback> playback = GatedPlayback::Create(expert_, routine_, player_->info.worn);
    if (!playback.ok()) {
      v.status = "cannot replay live: " + playback.status().message();
      return;
    }
    const bool was_running = live_ != nullptr;
    live_ = std::make_unique<GatedPlayback>(std::move(playback).value());
    live_frame_ = 0;
    live_step_ = PlaybackStep{};
    live_skipped_.clear();
    if (was_running) prompts = nullptr;  // replaying what was already heard
  }
  live_t_ = t;
  const std::vector<Frame>& frames = player_->frames;
  while (live_frame_ < frames.size() && frames[live_frame_].time_s <= t) {
    PlaybackStep step = live_->Advance(frames[live_frame_].time_s, frames[live_frame_].pose);
    for (const CoachEvent& e : step.events) {
      if (e.kind == CoachEvent::Kind::kMilestoneCompleted && e.skipped)
        live_skipped_.push_back(e.milestone);
      if (!prompts) continue;
      if (std::string text = EventPrompt(e, routine_); !text.empty()) {
        prompts->push_back({e.time_s, std::move(text)});
      }
    }
    live_step_ = std::move(step);
    ++live_frame_;
  }
  v.player = PoseAt(*player_, t);
  v.expert = expert_.frames[std::min(live_step_.expert_frame, expert_.frames.size() - 1)].pose;
  v.completed = live_->completed();
  v.finished = live_->finished();
  v.waiting = live_step_.waiting;
  const auto n = static_cast<std::uint32_t>(routine_.milestones.size());
  FillMilestone(v, live_step_.gate ? live_step_.gate->milestone : std::min(v.completed + 1, n));
  if (live_step_.gate) {
    const GateState& g = *live_step_.gate;
    v.errors = g.segments;
    v.held_s = g.held_s;
    v.hold_progress = g.hold_progress;
    v.tolerance_deg = g.tolerance_deg;
    v.tried_s = g.tried_s;
    v.hint = g.hint;
  } else if (v.milestone >= 1 && !v.finished) {
    v.errors = DirectErrors(*v.player, *v.expert,
                            WornOnly(routine_.milestones[v.milestone - 1].gate, v.player_worn));
  }
  if (v.errors) v.worst = WorstSegmentSentences(*v.errors, 3);
  v.skipped = live_skipped_;
}

void OfflineSession::FillResults(ViewState& v) {
  if (!results_) {
    ResultsView r;
    for (const Milestone& m : routine_.milestones) r.milestone_titles.push_back(m.title);
    r.expert_curves = JointAngleCurves(expert_);
    if (player_) {
      r.player_curves = JointAngleCurves(*player_);
      // A session on a server: its stored feedback, or why there is none. A take on disk: rated as
      // the server rates a session's take, with what its gate did (feedback_options.h).
      Result<Feedback> f =
          server_feedback_ ? *server_feedback_
                           : ComputeFeedback(expert_, *player_, FeedbackOptionsFor(player_->info));
      if (f.ok()) {
        r.feedback = std::move(f).value();
      } else {
        r.feedback_error = f.status().message();
      }
    } else {
      r.feedback_error = "no player take to score (--take FILE)";
    }
    results_ = std::move(r);
  }
  v.results = *results_;
}

}  // namespace emotion::render

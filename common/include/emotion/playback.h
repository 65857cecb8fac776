// Gated expert playback: the expert's clock advances with elapsed time and stops at each milestone
// frame until the gate reports the player in that pose (docs/coach.md).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "emotion/gate.h"

namespace emotion {

struct CoachEvent {
  // kAssist: the player has tried for a while (GateConfig::assist_after_s); `hint` says what to
  // change, to be shown and spoken.
  enum class Kind { kMilestoneReached, kMilestoneCompleted, kFinished, kAssist };
  Kind kind;
  std::uint32_t milestone = 0;  // 0 for kFinished
  double time_s = 0;            // session time (the caller's clock) of the event
  double waited_s = 0;          // kMilestoneCompleted: how long the expert waited for the player
  bool skipped = false;         // kMilestoneCompleted: not held; the policy let the player go on
  double hold_start_s = 0;      // kMilestoneCompleted, held: when the hold that completed began
  std::string hint;             // kAssist
};

struct PlaybackStep {
  std::size_t expert_frame = 0;    // index into the expert take
  bool waiting = false;            // the expert is stopped at a milestone
  std::optional<GateState> gate;   // set while waiting, and on the step that completes it
  std::vector<CoachEvent> events;  // what happened during this step, in order
};

// The index of the last frame whose time is at or before `time_s` (0 before the first frame, the
// last frame after the end). The take's times must not decrease; an empty take gives 0.
std::size_t FrameAtTime(const Take& take, double time_s);

// Deterministic: time comes only from Advance()'s argument. Not thread-safe.
//
// The first Advance() starts the expert at its first frame. Each later one moves the expert's
// clock on by the session time elapsed since the previous call, until it reaches the frame of
// the next milestone: there the expert stops (event kMilestoneReached, stamped with the session
// time at which the expert got there) and a MilestoneGate for that milestone (the expert
// frame's pose as target, the routine milestone's GateConfig) is fed the player's pose on every
// call. When the gate completes, kMilestoneCompleted carries the time waited since the expert
// stopped (or `skipped` when the gate's policy let the player go on), and the clock runs again
// from that call on. A gate update with a hint due adds kAssist. After the last milestone the
// expert plays to its last frame, then kFinished. A step's elapsed time spent reaching a milestone
// is not carried past it: the rest of the step is waiting.
class GatedPlayback {
 public:
  // `expert` must carry milestone markers 1..N matching `routine.milestones`. Both must outlive
  // the playback: it keeps references to them. The gates weigh only segments both the expert and
  // the player wore (`player_worn`; WornOnly, gate.h); a milestone that weighs none of them is
  // refused ("milestone 3 (raised-arms) weighs only segments not worn: ...").
  static Result<GatedPlayback> Create(const Take& expert, const Routine& routine,
                                      SegmentSet player_worn = SegmentSet::All());

  // Advances to session time `now_s` (non-decreasing) with the player's current relative pose.
  PlaybackStep Advance(double now_s, const Pose& player_relative);
  bool finished() const { return finished_; }
  // Where the expert is on its own timeline (seconds, the take's time base).
  double expert_time_s() const { return expert_time_s_; }
  // The milestone the expert is stopped at, 0 while its clock runs.
  std::uint32_t waiting_for() const { return waiting_for_; }
  // Milestones the player has completed so far.
  std::uint32_t completed() const { return completed_; }

 private:
  GatedPlayback() = default;
  const Take* expert_ = nullptr;
  const Routine* routine_ = nullptr;
  std::vector<std::size_t> milestone_frames_;
  double expert_time_s_ = 0;  // position on the expert's own timeline
  double last_now_s_ = 0;
  bool started_ = false;
  std::optional<MilestoneGate> gate_;
  std::uint32_t waiting_for_ = 0;  // milestone being waited for, 0 when the clock runs
  double wait_start_s_ = 0;
  std::uint32_t completed_ = 0;
  bool finished_ = false;
  SegmentSet worn_ = SegmentSet::All();  // worn by both the expert and the player
};

}  // namespace emotion

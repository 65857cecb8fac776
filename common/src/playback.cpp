#include "emotion/playback.h"

#include <algorithm>
#include <string>

namespace emotion {
namespace {

CoachEvent Event(CoachEvent::Kind kind, std::uint32_t milestone, double time_s) {
  CoachEvent e{};
  e.kind = kind;
  e.milestone = milestone;
  e.time_s = time_s;
  return e;
}

}  // namespace

std::size_t FrameAtTime(const Take& take, double time_s) {
  const auto& f = take.frames;
  if (f.empty()) return 0;
  const auto after = std::upper_bound(f.begin(), f.end(), time_s,
                                      [](double t, const Frame& fr) { return t < fr.time_s; });
  if (after == f.begin()) return 0;
  return static_cast<std::size_t>(after - f.begin()) - 1;
}

Result<GatedPlayback> GatedPlayback::Create(const Take& expert, const Routine& routine,
                                            SegmentSet player_worn) {
  if (expert.frames.empty()) return Status::InvalidArgument("the expert take has no frames");
  auto frames = MilestoneFrames(expert);
  if (!frames.ok()) return frames.status().WithContext("expert take");
  if (frames->size() != routine.milestones.size()) {
    return Status::InvalidArgument("the expert take has " + std::to_string(frames->size()) +
                                   " milestones, routine '" + routine.id + "' has " +
                                   std::to_string(routine.milestones.size()));
  }
  const SegmentSet worn =
      SegmentSet::FromBits(expert.info.worn.bits() & player_worn.bits()).value();
  for (const Milestone& m : routine.milestones) {
    if (!WeighsAny(m.gate, worn)) {
      return Status::InvalidArgument(
          "milestone " + std::to_string(m.number) + " (" + m.id +
          ") weighs only segments not worn: the expert and the player both "
          "wear only " +
          SegmentSetNames(worn));
    }
  }
  GatedPlayback p;
  p.worn_ = worn;
  p.expert_ = &expert;
  p.routine_ = &routine;
  p.milestone_frames_ = std::move(frames.value());
  p.expert_time_s_ = expert.frames.front().time_s;
  return p;
}

PlaybackStep GatedPlayback::Advance(double now_s, const Pose& player_relative) {
  PlaybackStep step;
  const auto& frames = expert_->frames;
  if (!started_) {
    started_ = true;
    last_now_s_ = now_s;
  }
  const double elapsed = now_s > last_now_s_ ? now_s - last_now_s_ : 0.0;  // NaN-safe
  if (now_s > last_now_s_) last_now_s_ = now_s;
  const double now = last_now_s_;

  if (finished_) {
    step.expert_frame = frames.size() - 1;
    return step;
  }

  if (waiting_for_ == 0) {
    const std::uint32_t next = completed_ + 1;
    const double target = expert_time_s_ + elapsed;
    if (next <= milestone_frames_.size()) {
      const double milestone_t = frames[milestone_frames_[next - 1]].time_s;
      if (target >= milestone_t) {
        // The expert got to the milestone part-way through this step.
        const double at = now - (target - milestone_t);
        expert_time_s_ = milestone_t;
        waiting_for_ = next;
        wait_start_s_ = at;
        const Milestone& m = routine_->milestones[next - 1];
        gate_.emplace(next, OnWornSegments(frames[milestone_frames_[next - 1]].pose, worn_),
                      WornOnly(m.gate, worn_));
        step.events.push_back(Event(CoachEvent::Kind::kMilestoneReached, next, at));
      } else {
        expert_time_s_ = target;
      }
    } else {
      expert_time_s_ = std::min(target, frames.back().time_s);
    }
  }

  if (waiting_for_ != 0) {
    step.gate = gate_->Update(now, OnWornSegments(player_relative, worn_));
    if (step.gate->hint_due) {
      CoachEvent assist = Event(CoachEvent::Kind::kAssist, waiting_for_, now);
      assist.hint = step.gate->hint;
      step.events.push_back(std::move(assist));
    }
    if (step.gate->complete) {
      CoachEvent done = Event(CoachEvent::Kind::kMilestoneCompleted, waiting_for_, now);
      done.waited_s = now - wait_start_s_;
      done.skipped = step.gate->skipped;
      done.hold_start_s = step.gate->skipped ? now : now - step.gate->held_s;
      step.events.push_back(std::move(done));
      completed_ = waiting_for_;
      waiting_for_ = 0;
      gate_.reset();
    }
  }

  if (waiting_for_ == 0 && completed_ == milestone_frames_.size() &&
      expert_time_s_ >= frames.back().time_s) {
    finished_ = true;
    step.events.push_back(Event(CoachEvent::Kind::kFinished, 0, now));
  }

  step.waiting = waiting_for_ != 0;
  step.expert_frame =
      step.waiting ? milestone_frames_[waiting_for_ - 1] : FrameAtTime(*expert_, expert_time_s_);
  return step;
}

}  // namespace emotion

#include "server/live/live_session.h"

#include <algorithm>
#include <cmath>

#include "emotion/feedback_options.h"
#include "emotion/programme.h"
#include "emotion/take_file.h"

namespace emotion::server {

ApiResult<ParsedRoutine> ParseStoredRoutine(const RoutineRecord& record) {
  auto routine = ParseRoutine(record.source_text, record.id + ".routine");
  if (!routine.ok())
    return ApiStatus::Internal("stored routine " + record.id + ": " + routine.status().message());
  auto expert = DecodeTake(record.expert_take);
  if (!expert.ok())
    return ApiStatus::Internal("stored expert take of " + record.id + ": " +
                               expert.status().message());
  return ParsedRoutine{std::move(*routine), std::make_shared<const Take>(std::move(*expert))};
}

ApiResult<FeedbackRecord> ComputeFinalFeedback(const Take& expert, const Take& player) {
  // The waits, the required holds and the tolerances from the take's own gate records, as
  // everyone else who rates the exported take does (feedback_options.h).
  auto feedback = ComputeFeedback(expert, player, FeedbackOptionsFor(player.info));
  if (!feedback.ok()) {
    return ApiStatus::FailedPrecondition("feedback: " + feedback.status().message());
  }
  FeedbackRecord r;
  r.gate = player.info.gate;
  r.json = FeedbackToJson(*feedback);
  r.table = FeedbackTable(*feedback);
  r.score = feedback->overall.score;
  r.pose_score = feedback->overall.pose_score;
  r.timing_score = feedback->overall.timing_score;
  r.smoothness_score = feedback->overall.smoothness_score;
  return r;
}

ApiResult<std::unique_ptr<LiveSession>> LiveSession::Create(const SessionRecord& record,
                                                            const Routine& routine,
                                                            std::shared_ptr<const Take> expert) {
  std::unique_ptr<LiveSession> s(new LiveSession());
  s->record_ = record;
  s->routine_ = std::make_unique<Routine>(routine);
  // The gate the patient's prescription sets for this session (docs/programme.md).
  ApplyPrescribedGate(*s->routine_, record.gate.tolerance_deg, record.gate.hold_s);
  s->expert_ = std::move(expert);
  s->info_.routine = routine.id;
  s->info_.rate_hz = routine.rate_hz;
  s->info_.player = (record.kind == SessionKind::kExpertRecording ? "expert-" : "patient-") +
                    std::to_string(record.patient_id);
  s->info_.recorded_at = UtcNowIso8601();
  s->info_.source = "session:" + std::to_string(record.id);
  s->info_.worn = record.worn;
  if (record.mode == SessionMode::kLive) {
    auto marks = MilestoneFrames(*s->expert_);
    if (!marks.ok())
      return ApiStatus::Internal("routine " + routine.id + ": " + marks.status().message());
    s->expert_milestone_frames_ = std::move(*marks);
    auto playback = GatedPlayback::Create(*s->expert_, *s->routine_, record.worn);
    if (!playback.ok()) {
      return ApiStatus::Internal("routine " + routine.id + ": " + playback.status().message());
    }
    s->playback_.emplace(std::move(*playback));
  }
  return s;
}

ApiStatus LiveSession::Replay(std::span<const StoredFrame> stored) {
  for (const StoredFrame& f : stored) {
    auto step = Step(f.sequence, f.frame);
    if (!step.ok()) return step.status().WithContext("replaying stored frames");
  }
  stream_sequence_ = last_sequence_;
  return ApiStatus::Ok();
}

void LiveSession::BeginStream() { stream_sequence_ = 0; }

ApiStatus LiveSession::SetWorn(SegmentSet worn) {
  if (worn == record_.worn) return ApiStatus::Ok();
  if (any_frame_) {
    return ApiStatus::FailedPrecondition("session " + std::to_string(record_.id) +
                                         " was recorded wearing " + SegmentSetNames(record_.worn) +
                                         "; this agent wears " + SegmentSetNames(worn) +
                                         ": start a new session for these sensors");
  }
  if (playback_) {
    auto playback = GatedPlayback::Create(*expert_, *routine_, worn);
    if (!playback.ok()) {
      return ApiStatus::FailedPrecondition("routine " + routine_->id + ": " +
                                           playback.status().message());
    }
    playback_.emplace(std::move(*playback));
  }
  record_.worn = worn;
  info_.worn = worn;
  return ApiStatus::Ok();
}

ApiResult<LiveStep> LiveSession::Accept(std::uint64_t sequence, Frame frame) {
  if (sequence == 0) return ApiStatus::InvalidArgument("frame sequence 0: sequences start at 1");
  if (sequence > kMaxSequence) {
    return ApiStatus::InvalidArgument("frame sequence " + std::to_string(sequence) +
                                      " is above the largest the storage holds, " +
                                      std::to_string(kMaxSequence));
  }
  if (stream_sequence_ != 0 && sequence <= stream_sequence_) {
    return ApiStatus::InvalidArgument("frame sequence " + std::to_string(sequence) + " follows " +
                                      std::to_string(stream_sequence_) +
                                      ": sequences must increase");
  }
  stream_sequence_ = sequence;
  if (sequence <= last_sequence_) {
    LiveStep dup;
    dup.duplicate = true;
    return dup;
  }
  if (any_frame_ && frame.time_s < last_time_s_) {
    return ApiStatus::InvalidArgument("frame " + std::to_string(sequence) + ": sensor time " +
                                      std::to_string(frame.time_s) + " s is before the previous " +
                                      std::to_string(last_time_s_) + " s");
  }
  auto step = Step(sequence, frame);
  if (step.ok()) ++record_.frame_count;  // not in Step: replayed frames are counted already
  return step;
}

ApiResult<LiveStep> LiveSession::Step(std::uint64_t sequence, Frame frame) {
  LiveStep out;
  frame.milestone = 0;
  KeepWorn(record_.worn, frame.pose);  // whatever the agent sent for a segment nobody wears
  if (playback_ && !finished_) {
    PlaybackStep step = playback_->Advance(frame.time_s, frame.pose);
    // A waiting expert stands still: send its frame only when it moves.
    out.has_expert = !last_expert_frame_ || *last_expert_frame_ != step.expert_frame;
    last_expert_frame_ = step.expert_frame;
    out.expert_frame = step.expert_frame;
    out.gate = step.gate;
    if (step.gate) {
      const std::pair<std::uint32_t, bool> key{step.gate->milestone, step.gate->all_within};
      out.gate_changed = !last_gate_ || *last_gate_ != key;
      last_gate_ = key;
      out.gate_due = out.gate_changed || frame.time_s - last_gate_time_s_ >= kGateInterval ||
                     step.gate->complete;
      if (out.gate_due) last_gate_time_s_ = frame.time_s;
    }
    if (!drift_) drift_.emplace(frame.time_s);
    for (const CoachEvent& e : step.events) {
      if (e.kind == CoachEvent::Kind::kMilestoneCompleted) {
        out.milestone_marker = e.milestone;
        completed_ = e.milestone;
        if (e.milestone >= 1 && e.milestone <= routine_->milestones.size()) {
          AddGateRecord(info_, GateRecordOf(e, step));
          if (!e.skipped) {
            out.heading_correction = EstimateDrift(e, frame);
            if (out.heading_correction) out.correction_milestone = e.milestone;
          }
        }
      }
      if (e.kind == CoachEvent::Kind::kFinished) {
        finished_ = true;
        out.finished = true;
      }
    }
    out.events = std::move(step.events);
  }
  frame.milestone = out.milestone_marker;
  last_sequence_ = sequence;
  last_time_s_ = frame.time_s;
  any_frame_ = true;
  recent_.push_back(frame);
  while (recent_.size() > kMaxRecentFrames ||
         recent_.front().time_s < last_time_s_ - kRecentSeconds) {
    recent_.pop_front();
  }
  return out;
}

std::optional<HeadingCorrection> LiveSession::EstimateDrift(const CoachEvent& completed,
                                                            const Frame& frame) {
  // The frames of the hold that completed, this one included: of a hold longer than
  // kRecentSeconds, its last part.
  std::vector<Pose> held;
  for (auto f = recent_.rbegin(); f != recent_.rend() && f->time_s >= completed.hold_start_s; ++f) {
    held.push_back(f->pose);
  }
  held.push_back(frame.pose);
  const std::size_t k = completed.milestone;
  const HeadingCorrection c =
      drift_->Update(held, expert_->frames[expert_milestone_frames_[k - 1]].pose,
                     WornOnly(routine_->milestones[k - 1].gate, record_.worn), frame.time_s);
  for (double d : c) {
    if (std::abs(d) >= kLeastCorrectionDeg) return c;
  }
  return std::nullopt;
}

GateRecord LiveSession::GateRecordOf(const CoachEvent& completed, const PlaybackStep& step) const {
  const GateConfig& config = routine_->milestones[completed.milestone - 1].gate;
  GateRecord r;
  r.milestone = completed.milestone;
  // A wait beyond the bound a take holds is recorded as the bound: the feedback uses no more of
  // it (its band covers at most that long a hold), and the take stays valid.
  r.waited_s = std::clamp(completed.waited_s, 0.0, kMaxGateSeconds);
  r.required_hold_s = std::clamp(config.hold_s, 0.0, kMaxGateSeconds);
  // The step that completes a gate carries its state (docs/coach.md §3); the milestone's own
  // tolerance should it not.
  r.tolerance_deg = step.gate ? step.gate->tolerance_deg : config.tolerance_deg;
  r.skipped = completed.skipped;
  return r;
}

}  // namespace emotion::server

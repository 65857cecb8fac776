#include "server/rpc/proto_convert.h"

#include <cmath>
#include <string>

namespace emotion::server {

void ToProto(const Account& a, v1::Account* out) {
  out->set_id(a.id);
  out->set_name(a.name);
  out->set_role(static_cast<v1::Role>(static_cast<int>(a.role)));
  out->set_display_name(a.display_name);
  out->set_created_unix(a.created_unix);
}

void ToProto(const SessionRecord& s, v1::Session* out) {
  out->set_id(s.id);
  out->set_patient_id(s.patient_id);
  out->set_routine_id(s.routine_id);
  out->set_mode(static_cast<v1::SessionMode>(static_cast<int>(s.mode)));
  out->set_state(static_cast<v1::SessionState>(static_cast<int>(s.state)));
  out->set_started_unix(s.started_unix);
  out->set_ended_unix(s.ended_unix);
  out->set_durable_sequence(s.durable_sequence);
  out->set_milestones_completed(s.milestones_completed);
  out->set_score(s.score);
  out->set_frame_count(s.frame_count);
  out->set_source_session_id(s.source_session_id);
  out->set_worn_segments(s.worn.bits());
  out->set_kind(static_cast<v1::SessionKind>(static_cast<int>(s.kind)));
}

void ToProto(std::uint64_t sequence, const Frame& frame, v1::PoseFrame* out) {
  out->set_sequence(sequence);
  out->set_sensor_time_s(frame.time_s);
  auto* segments = out->mutable_segments();
  segments->Reserve(static_cast<int>(kSegmentCount));
  for (const Quat& q : frame.pose) {
    v1::Quaternion* p = segments->Add();
    p->set_w(static_cast<float>(q.w));
    p->set_x(static_cast<float>(q.x));
    p->set_y(static_cast<float>(q.y));
    p->set_z(static_cast<float>(q.z));
  }
}

void ToProto(const GateState& gate, v1::GateState* out) {
  out->set_milestone(gate.milestone);
  for (const SegmentError& e : gate.segments) {
    v1::SegmentError* p = out->add_segments();
    p->set_error_deg(static_cast<float>(e.error_deg));
    p->set_within(e.within);
    p->set_weighed(e.weighed);
  }
  out->set_all_within(gate.all_within);
  out->set_held_s(static_cast<float>(gate.held_s));
  out->set_hold_progress(static_cast<float>(gate.hold_progress));
  out->set_tolerance_deg(static_cast<float>(gate.tolerance_deg));
  out->set_tried_s(static_cast<float>(gate.tried_s));
  out->set_hint(gate.hint);
}

void ToProto(const CoachEvent& e, v1::MilestoneEvent* out) {
  switch (e.kind) {
    case CoachEvent::Kind::kMilestoneReached: out->set_kind(v1::MilestoneEvent::KIND_REACHED); break;
    case CoachEvent::Kind::kMilestoneCompleted:
      out->set_kind(v1::MilestoneEvent::KIND_COMPLETED);
      out->set_skipped(e.skipped);
      break;
    case CoachEvent::Kind::kFinished: out->set_kind(v1::MilestoneEvent::KIND_FINISHED); break;
    case CoachEvent::Kind::kAssist:
      out->set_kind(v1::MilestoneEvent::KIND_ASSIST);
      out->set_hint(e.hint);
      break;
  }
  out->set_number(e.milestone);
  out->set_session_time_s(e.time_s);
  out->set_waited_s(e.waited_s);
}

void ToProto(const HeadingCorrection& c, std::uint32_t milestone, v1::HeadingCorrection* out) {
  for (double d : c) out->add_segment_deg(static_cast<float>(d));
  out->set_milestone(milestone);
}

void ToProto(const Routine& routine, const Take& expert, v1::Routine* out) {
  out->set_id(routine.id);
  out->set_title(routine.title);
  out->set_rate_hz(routine.rate_hz);
  auto frames = MilestoneFrames(expert);
  for (std::size_t i = 0; i < routine.milestones.size(); ++i) {
    const Milestone& m = routine.milestones[i];
    v1::Milestone* p = out->add_milestones();
    p->set_number(m.number);
    p->set_id(m.id);
    p->set_title(m.title);
    p->set_instruction(m.instruction);
    p->set_encouragement(m.encouragement);
    p->set_tolerance_deg(m.gate.tolerance_deg);
    p->set_hold_s(m.gate.hold_s);
    for (double w : m.gate.weights) p->add_weights(w);
    if (frames.ok() && i < frames->size()) {
      p->set_expert_time_s(expert.frames[(*frames)[i]].time_s - expert.frames.front().time_s);
    }
  }
}

ApiResult<Frame> FrameFromProto(const v1::PoseFrame& p) {
  const std::string where = "frame " + std::to_string(p.sequence());
  if (p.segments_size() != static_cast<int>(kSegmentCount)) {
    return ApiStatus::InvalidArgument(where + ": has " + std::to_string(p.segments_size()) +
                                      " segments; a frame has exactly 10");
  }
  if (!std::isfinite(p.sensor_time_s()) || p.sensor_time_s() < 0 ||
      p.sensor_time_s() > kMaxFrameTimeS) {
    return ApiStatus::InvalidArgument(where + ": sensor time " + std::to_string(p.sensor_time_s()) +
                                      " is not a number of seconds from 0 to 1000000");
  }
  Frame f;
  f.time_s = p.sensor_time_s();
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    const v1::Quaternion& q = p.segments(static_cast<int>(i));
    auto unit = CheckedUnit(Quat(q.w(), q.x(), q.y(), q.z()));
    if (!unit.ok()) {
      return ApiStatus::InvalidArgument(where + ": segment " +
                                        std::string(SegmentName(kAllSegments[i])) + ": " +
                                        unit.status().message());
    }
    f.pose[i] = *unit;
  }
  return f;
}

}  // namespace emotion::server

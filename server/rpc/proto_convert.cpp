#include "server/rpc/proto_convert.h"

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

}  // namespace emotion::server

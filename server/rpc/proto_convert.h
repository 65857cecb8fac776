// Between the wire (emotion.v1 messages) and the server's records and the motion domain. The
// From* functions check untrusted input and say what was wrong.
#pragma once

#include "emotion/drift.h"
#include "emotion/gate.h"
#include "emotion/playback.h"
#include "emotion/routine.h"
#include "emotion/take.h"
#include "emotion/v1/accounts.pb.h"
#include "emotion/v1/routines.pb.h"
#include "emotion/v1/sessions.pb.h"
#include "server/model/api_status.h"
#include "server/model/model.h"

namespace emotion::server {

void ToProto(const Account& account, v1::Account* out);
void ToProto(const SessionRecord& session, v1::Session* out);
void ToProto(std::uint64_t sequence, const Frame& frame, v1::PoseFrame* out);
void ToProto(const GateState& gate, v1::GateState* out);
void ToProto(const CoachEvent& event, v1::MilestoneEvent* out);
void ToProto(const HeadingCorrection& correction, std::uint32_t milestone, v1::HeadingCorrection* out);
// The routine's milestones; expert_take and source_text are left to the caller.
void ToProto(const Routine& routine, const Take& expert, v1::Routine* out);

// A frame from an agent: exactly ten segments, every quaternion finite, non-zero and unit
// (renormalised within 1e-3), sensor time finite and >= 0. Sequence order is the session's
// business (LiveSession::Accept).
ApiResult<Frame> FrameFromProto(const v1::PoseFrame& frame);

}  // namespace emotion::server

// Between the wire (emotion.v1 messages) and the server's own records: accounts, sessions, the
// routine as the Routines service sends it. The motion domain's values (frames, gate states,
// coach events, heading corrections) are the wire library's (emotion/v1/codec.h).
#pragma once

#include "emotion/routine.h"
#include "emotion/take.h"
#include "emotion/v1/accounts.pb.h"
#include "emotion/v1/routines.pb.h"
#include "emotion/v1/sessions.pb.h"
#include "server/model/model.h"

namespace emotion::server {

void ToProto(const Account& account, v1::Account* out);
void ToProto(const SessionRecord& session, v1::Session* out);
// The routine's milestones; expert_take and source_text are left to the caller.
void ToProto(const Routine& routine, const Take& expert, v1::Routine* out);

}  // namespace emotion::server

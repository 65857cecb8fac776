// Who may do what (docs/server.md, the permission matrix): a player sees only their own data, a
// therapist only their assigned patients, an admin everything. Each function returns ok or the
// status to refuse with.
#pragma once

#include <grpcpp/server_context.h>

#include <string>
#include <string_view>

#include "server/model/api_status.h"
#include "server/model/model.h"
#include "server/store/store.h"

namespace emotion::server {

// The caller behind `authorization: Bearer <token>`; UNAUTHENTICATED without one or with an
// unknown or expired one.
ApiResult<Caller> Authenticate(Store& store, const grpc::ServerContextBase& context);

// patient_id 0 means the caller. PERMISSION_DENIED for a player asking for someone else and for
// a therapist asking for a patient not assigned to them; NOT_FOUND (admin) for an unknown id or
// an account that is not a player.
ApiResult<std::int64_t> PatientFor(Store& store, const Caller& caller, std::int64_t patient_id);

// The session, if the caller may see its patient's data.
ApiResult<SessionRecord> SessionFor(Store& store, const Caller& caller, std::int64_t session_id);

// Who records an expert take (docs/server.md, "Expert recordings"): the caller, a therapist or
// an admin (patient_id 0 or their own id). A player records no expert takes, and no one records
// one for someone else: PERMISSION_DENIED.
ApiResult<std::int64_t> RecorderFor(const Caller& caller, std::int64_t patient_id);
// Whose sessions ListSessions lists: PatientFor's patient, or, for a therapist or admin asking
// for their own (0 or their id), their own expert recordings.
ApiResult<std::int64_t> SessionOwnerFor(Store& store, const Caller& caller,
                                        std::int64_t patient_id);

// Who a call comes from, for the limits per source (the password checks' share): the peer's
// address without its port ("ipv4:10.0.0.7:5312" → "10.0.0.7", "ipv6:[::1]:80" → "::1"), or the
// peer string itself when it is not an address (a Unix socket).
std::string PeerSource(std::string_view peer);

ApiStatus RequireRole(const Caller& caller, std::initializer_list<Role> roles, const char* what);

}  // namespace emotion::server

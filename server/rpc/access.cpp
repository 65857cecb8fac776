#include "server/rpc/access.h"

#include <string>

#include "emotion/v1/metadata.h"

namespace emotion::server {

ApiResult<Caller> Authenticate(Store& store, const grpc::ServerContextBase& context) {
  Result<std::string> token = v1::BearerToken(context.client_metadata());
  if (!token.ok()) return ApiStatus::Unauthenticated(token.status().message());
  return store.accounts().Authenticate(*token);
}

ApiResult<std::int64_t> PatientFor(Store& store, const Caller& caller, std::int64_t patient_id) {
  if (patient_id < 0) return ApiStatus::InvalidArgument("patient_id must not be negative");
  if (patient_id == 0 || patient_id == caller.id()) {
    if (caller.role() != Role::kPlayer) {
      return ApiStatus::InvalidArgument("patient_id is needed: a " +
                                        std::string(RoleName(caller.role())) + " is no patient");
    }
    return caller.id();
  }
  switch (caller.role()) {
    case Role::kPlayer:
      return ApiStatus::PermissionDenied("a player may see only their own data");
    case Role::kTherapist: {
      auto assigned = store.accounts().IsAssigned(caller.id(), patient_id);
      if (!assigned.ok()) return assigned.status();
      if (!*assigned) {
        return ApiStatus::PermissionDenied("patient " + std::to_string(patient_id) +
                                           " is not assigned to you");
      }
      return patient_id;
    }
    case Role::kAdmin: {
      auto account = store.accounts().GetAccount(patient_id);
      if (!account.ok()) return account.status();
      if (account->role != Role::kPlayer) {
        return ApiStatus::NotFound("account " + std::to_string(patient_id) + " is not a patient");
      }
      return patient_id;
    }
  }
  return ApiStatus::PermissionDenied("unknown role");
}

ApiResult<SessionRecord> SessionFor(Store& store, const Caller& caller, std::int64_t session_id) {
  if (session_id <= 0) return ApiStatus::InvalidArgument("session_id must be positive");
  // A session the caller may not see is answered as one that does not exist, so that session ids
  // tell nobody which sessions there are.
  const ApiStatus hidden = ApiStatus::NotFound("there is no session " + std::to_string(session_id) +
                                               " that you may see");
  auto session = store.sessions().GetSession(session_id);
  if (!session.ok())
    return session.status().code() == ApiCode::kNotFound ? hidden : session.status();
  if (session->kind == SessionKind::kExpertRecording) {
    // The author's own, and an admin's to see.
    if (session->patient_id == caller.id() || caller.role() == Role::kAdmin) return session;
    return hidden;
  }
  auto patient = PatientFor(store, caller, session->patient_id);
  if (!patient.ok()) {
    return patient.status().code() == ApiCode::kPermissionDenied ? hidden : patient.status();
  }
  return session;
}

ApiResult<std::int64_t> RecorderFor(const Caller& caller, std::int64_t patient_id) {
  if (caller.role() == Role::kPlayer) {
    return ApiStatus::PermissionDenied(
        "a player records no expert takes; a therapist or an admin does");
  }
  if (patient_id != 0 && patient_id != caller.id()) {
    return ApiStatus::PermissionDenied("an expert recording is of the caller: leave patient_id 0");
  }
  return caller.id();
}

ApiResult<std::int64_t> SessionOwnerFor(Store& store, const Caller& caller,
                                        std::int64_t patient_id) {
  if (caller.role() != Role::kPlayer && (patient_id == 0 || patient_id == caller.id()))
    return caller.id();
  return PatientFor(store, caller, patient_id);
}

ApiStatus RequireRole(const Caller& caller, std::initializer_list<Role> roles, const char* what) {
  for (Role r : roles) {
    if (caller.role() == r) return ApiStatus::Ok();
  }
  return ApiStatus::PermissionDenied(std::string("a ") + RoleName(caller.role()) + " may not " +
                                     what);
}

std::string PeerSource(std::string_view peer) {
  for (std::string_view scheme : {"ipv4:", "ipv6:"}) {
    if (!peer.starts_with(scheme)) continue;
    std::string_view address = peer.substr(scheme.size());
    if (address.starts_with('[')) {
      const auto close = address.find(']');
      if (close != std::string_view::npos) return std::string(address.substr(1, close - 1));
    }
    const auto colon = address.rfind(':');
    return std::string(colon == std::string_view::npos ? address : address.substr(0, colon));
  }
  return std::string(peer);
}

}  // namespace emotion::server

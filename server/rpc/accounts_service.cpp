#include "emotion/v1/metadata.h"
#include "server/rpc/access.h"
#include "server/rpc/grpc_status.h"
#include "server/rpc/proto_convert.h"
#include "server/rpc/services.h"

namespace emotion::server {

namespace {

// How a log-in's answer counts (docs/operations.md, "Metrics").
ServerMetrics::SignIn SignInOutcomeOf(ApiCode code) {
  switch (code) {
    case ApiCode::kOk:
      return ServerMetrics::SignIn::kOk;
    case ApiCode::kUnauthenticated:
    case ApiCode::kInvalidArgument:
      return ServerMetrics::SignIn::kRefused;
    case ApiCode::kResourceExhausted:
      return ServerMetrics::SignIn::kThrottled;
    default:
      return ServerMetrics::SignIn::kFailed;
  }
}

ApiResult<Role> RoleFromProto(v1::Role role) {
  auto r = RoleFrom(static_cast<std::int64_t>(role));
  if (!r) return ApiStatus::InvalidArgument("role must be player, therapist or admin");
  return *r;
}

ApiStatus Register(Store& store, const ServiceOptions& options, const grpc::ServerContext& ctx,
                   const v1::RegisterRequest& req, v1::Account* out) {
  const bool has_token = ctx.client_metadata().count(v1::kAuthorizationMetadata) > 0;
  std::optional<Caller> caller;
  if (has_token || !options.allow_self_registration) {
    auto c = Authenticate(store, ctx);
    if (!c.ok()) return c.status();
    caller = *c;
  }
  Role role = Role::kPlayer;
  if (req.role() != v1::ROLE_UNSPECIFIED || (caller && caller->role() == Role::kAdmin)) {
    auto r = RoleFromProto(req.role());
    if (!r.ok()) return r.status();
    role = *r;
  }
  if (!caller) {
    if (role != Role::kPlayer) {
      return ApiStatus::PermissionDenied("self-registration creates player accounts only");
    }
  } else if (caller->role() == Role::kTherapist) {
    if (role != Role::kPlayer) {
      return ApiStatus::PermissionDenied("a therapist may create player accounts only");
    }
  } else if (caller->role() != Role::kAdmin) {
    return ApiStatus::PermissionDenied("a player may not create accounts");
  }
  auto account = store.accounts().CreateAccount(req.name(), req.password(), role,
                                                req.display_name(), PeerSource(ctx.peer()));
  if (!caller) {
    // Someone unknown registering: the answer is the same whether the name was free or taken,
    // so that it tells nobody which names exist (docs/server.md, "Security"). It carries no id;
    // logging in tells whether the account is theirs.
    if (!account.ok() && account.status().code() != ApiCode::kAlreadyExists)
      return account.status();
    out->set_name(req.name());
    out->set_role(v1::ROLE_PLAYER);
    return ApiStatus::Ok();
  }
  if (!account.ok()) return account.status();
  if (caller && caller->role() == Role::kTherapist) {
    if (ApiStatus s = store.accounts().SetAssignment(caller->id(), account->id, true); !s.ok())
      return s;
  }
  ToProto(*account, out);
  return ApiStatus::Ok();
}

ApiStatus ListAccounts(Store& store, const Caller& caller, const v1::ListAccountsRequest& req,
                       v1::ListAccountsResponse* out) {
  std::optional<Role> role;
  if (req.role() != v1::ROLE_UNSPECIFIED) {
    auto r = RoleFromProto(req.role());
    if (!r.ok()) return r.status();
    role = *r;
  }
  if (req.name().size() > 64)
    return ApiStatus::InvalidArgument("name is longer than 64 characters");
  std::optional<std::int64_t> therapist;
  switch (caller.role()) {
    case Role::kPlayer:
      return ApiStatus::PermissionDenied("a player may not list accounts");
    case Role::kTherapist:
      therapist = caller.id();
      break;
    case Role::kAdmin:
      break;
  }
  auto accounts = store.accounts().ListAccounts(role, req.name(), therapist);
  if (!accounts.ok()) return accounts.status();
  for (const Account& a : *accounts) ToProto(a, out->add_accounts());
  return ApiStatus::Ok();
}

ApiStatus Assign(Store& store, const Caller& caller, const v1::AssignPatientRequest& req,
                 bool assigned) {
  if (ApiStatus s = RequireRole(caller, {Role::kAdmin}, "assign patients"); !s.ok()) return s;
  if (req.therapist_id() <= 0 || req.patient_id() <= 0) {
    return ApiStatus::InvalidArgument("therapist_id and patient_id must be positive");
  }
  return store.accounts().SetAssignment(req.therapist_id(), req.patient_id(), assigned);
}

}  // namespace

grpc::Status AccountsService::Register(grpc::ServerContext* ctx, const v1::RegisterRequest* req,
                                       v1::Account* out) {
  return ToGrpcStatus(server::Register(store_, options_, *ctx, *req, out));
}

grpc::Status AccountsService::Login(grpc::ServerContext* ctx, const v1::LoginRequest* req,
                                    v1::LoginResponse* out) {
  auto login = store_.accounts().LogIn(req->name(), req->password(), PeerSource(ctx->peer()));
  if (metrics_) metrics_->SignInOutcome(SignInOutcomeOf(login.status().code()));
  if (!login.ok()) return ToGrpcStatus(login.status());
  out->set_token(login->token);
  out->set_expires_unix(login->expires_unix);
  ToProto(login->account, out->mutable_account());
  return grpc::Status::OK;
}

grpc::Status AccountsService::Logout(grpc::ServerContext* ctx, const v1::LogoutRequest*,
                                     v1::LogoutResponse*) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(store_.accounts().LogOut(*caller));
}

grpc::Status AccountsService::ChangePassword(grpc::ServerContext* ctx,
                                             const v1::ChangePasswordRequest* req,
                                             v1::ChangePasswordResponse*) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(store_.accounts().ChangePassword(
      *caller, req->old_password(), req->new_password(), PeerSource(ctx->peer())));
}

grpc::Status AccountsService::WhoAmI(grpc::ServerContext* ctx, const v1::WhoAmIRequest*,
                                     v1::Account* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  ToProto(caller->account, out);
  return grpc::Status::OK;
}

grpc::Status AccountsService::ListAccounts(grpc::ServerContext* ctx,
                                           const v1::ListAccountsRequest* req,
                                           v1::ListAccountsResponse* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(server::ListAccounts(store_, *caller, *req, out));
}

grpc::Status AccountsService::AssignPatient(grpc::ServerContext* ctx,
                                            const v1::AssignPatientRequest* req,
                                            v1::AssignPatientResponse*) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(Assign(store_, *caller, *req, true));
}

grpc::Status AccountsService::UnassignPatient(grpc::ServerContext* ctx,
                                              const v1::AssignPatientRequest* req,
                                              v1::AssignPatientResponse*) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(Assign(store_, *caller, *req, false));
}

}  // namespace emotion::server

// The gRPC services. Each handler reads the request, calls a plain function that returns an
// ApiStatus, and replies; ToGrpcStatus (grpc_status.h) makes the gRPC status.
#pragma once

#include <atomic>

#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/history.grpc.pb.h"
#include "emotion/v1/routines.grpc.pb.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "session_hub.h"
#include "store.h"

namespace emotion::server {

struct ServiceOptions {
  bool allow_self_registration = false;
  std::size_t max_routine_file_bytes = 1 << 20;
  std::size_t max_expert_take_bytes = 8 << 20;
};

class AccountsService final : public v1::Accounts::Service {
 public:
  AccountsService(Store& store, const ServiceOptions& options) : store_(store), options_(options) {}
  grpc::Status Register(grpc::ServerContext*, const v1::RegisterRequest*, v1::Account*) override;
  grpc::Status Login(grpc::ServerContext*, const v1::LoginRequest*, v1::LoginResponse*) override;
  grpc::Status Logout(grpc::ServerContext*, const v1::LogoutRequest*, v1::LogoutResponse*) override;
  grpc::Status ChangePassword(grpc::ServerContext*, const v1::ChangePasswordRequest*,
                              v1::ChangePasswordResponse*) override;
  grpc::Status WhoAmI(grpc::ServerContext*, const v1::WhoAmIRequest*, v1::Account*) override;
  grpc::Status ListAccounts(grpc::ServerContext*, const v1::ListAccountsRequest*,
                            v1::ListAccountsResponse*) override;
  grpc::Status AssignPatient(grpc::ServerContext*, const v1::AssignPatientRequest*,
                             v1::AssignPatientResponse*) override;
  grpc::Status UnassignPatient(grpc::ServerContext*, const v1::AssignPatientRequest*,
                               v1::AssignPatientResponse*) override;

 private:
  Store& store_;
  ServiceOptions options_;
};

class RoutinesService final : public v1::Routines::Service {
 public:
  RoutinesService(Store& store, const ServiceOptions& options) : store_(store), options_(options) {}
  grpc::Status ListRoutines(grpc::ServerContext*, const v1::ListRoutinesRequest*,
                            v1::ListRoutinesResponse*) override;
  grpc::Status GetRoutine(grpc::ServerContext*, const v1::GetRoutineRequest*,
                          v1::Routine*) override;
  grpc::Status UploadRoutine(grpc::ServerContext*, const v1::UploadRoutineRequest*,
                             v1::Routine*) override;
  grpc::Status AssignRoutine(grpc::ServerContext*, const v1::AssignRoutineRequest*,
                             v1::AssignRoutineResponse*) override;

 private:
  Store& store_;
  ServiceOptions options_;
};

class SessionsService final : public v1::Sessions::Service {
 public:
  SessionsService(Store& store, SessionHub& hub) : store_(store), hub_(hub) {}
  grpc::Status StartSession(grpc::ServerContext*, const v1::StartSessionRequest*,
                            v1::Session*) override;
  grpc::Status GetCurrentSession(grpc::ServerContext*, const v1::GetCurrentSessionRequest*,
                                 v1::Session*) override;
  grpc::Status EndSession(grpc::ServerContext*, const v1::EndSessionRequest*,
                          v1::Session*) override;
  grpc::Status Ingest(grpc::ServerContext*,
                      grpc::ServerReaderWriter<v1::IngestReply, v1::IngestMessage>*) override;
  grpc::Status Watch(grpc::ServerContext*, const v1::WatchRequest*,
                     grpc::ServerWriter<v1::WatchEvent>*) override;
  grpc::Status RequestCalibration(grpc::ServerContext*, const v1::CalibrationRequest*,
                                  v1::CalibrationResponse*) override;
  // Wakes Watch handlers of playback sessions so they end (shutdown).
  void Stop() { stopping_ = true; }

 private:
  grpc::Status WatchPlayback(grpc::ServerContext*, const SessionRecord&,
                             grpc::ServerWriter<v1::WatchEvent>*);
  Store& store_;
  SessionHub& hub_;
  std::atomic<bool> stopping_{false};
};

class HistoryService final : public v1::History::Service {
 public:
  explicit HistoryService(Store& store) : store_(store) {}
  grpc::Status ListSessions(grpc::ServerContext*, const v1::ListSessionsRequest*,
                            v1::ListSessionsResponse*) override;
  grpc::Status GetSession(grpc::ServerContext*, const v1::GetSessionRequest*,
                          v1::Session*) override;
  grpc::Status GetTake(grpc::ServerContext*, const v1::GetTakeRequest*,
                       v1::GetTakeResponse*) override;
  grpc::Status GetFeedback(grpc::ServerContext*, const v1::GetSessionRequest*,
                           v1::FeedbackResponse*) override;
  grpc::Status GetProgress(grpc::ServerContext*, const v1::GetProgressRequest*,
                           v1::GetProgressResponse*) override;
  grpc::Status ExportTake(grpc::ServerContext*, const v1::ExportTakeRequest*,
                          v1::ExportTakeResponse*) override;

 private:
  Store& store_;
};

}  // namespace emotion::server

// The gRPC services. Each handler reads the request, calls a plain function that returns an
// ApiStatus, and replies; ToGrpcStatus (grpc_status.h) makes the gRPC status.
#pragma once

#include <atomic>
#include <map>
#include <set>

#include "emotion/mutex.h"
#include "emotion/routine.h"
#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/history.grpc.pb.h"
#include "emotion/v1/programme.grpc.pb.h"
#include "emotion/v1/routines.grpc.pb.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "server/live/playback_takes.h"
#include "server/live/session_hub.h"
#include "server/metrics/server_metrics.h"
#include "server/rpc/export_calls.h"
#include "server/rpc/peers.h"
#include "server/rpc/stream_guard.h"
#include "server/store/store.h"

namespace emotion::server {

struct ServiceOptions {
  bool allow_self_registration = false;
  std::size_t max_routine_file_bytes = kMaxRoutineFileBytes;
  std::size_t max_expert_take_bytes = 8 << 20;
  // Per-patient quotas (docs/server.md, "Limits"), so one account cannot fill the disk by starting
  // sessions in a loop: sessions started in any 24 hours, and frames stored over all sessions
  // (calibrate and live sessions store frames; playbacks stay allowed past it).
  std::int64_t max_sessions_per_patient_per_day = 200;
  std::int64_t max_stored_frames_per_patient = 3600000;  // ten hours at 100 Hz, about 1.3 GB
};

class AccountsService final : public v1::Accounts::Service {
 public:
  // `metrics`, when set, counts the log-ins by outcome; it outlives the service.
  AccountsService(Store& store, const ServiceOptions& options, ServerMetrics* metrics = nullptr)
      : store_(store), options_(options), metrics_(metrics) {}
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
  ServerMetrics* const metrics_;
};

class RoutinesService final : public v1::Routines::Service {
 public:
  RoutinesService(Store& store, RoutineCache& routines, const ServiceOptions& options)
      : store_(store), routines_(routines), options_(options) {}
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
  RoutineCache& routines_;
  ServiceOptions options_;
};

// Ingest and Watch use gRPC's callback API (sessions_service.cpp): no thread per stream, and a
// watcher's write starts on whichever thread produced the event. The unary calls stay on the
// synchronous API.
using SessionsBase = v1::Sessions::WithCallbackMethod_Ingest<
    v1::Sessions::WithCallbackMethod_Watch<v1::Sessions::Service>>;

class SessionsService final : public SessionsBase {
 public:
  // `watch_limits`: the watchers one playback session may have at once, in all and of one
  // account (the hub's max_watchers_per_session and max_watchers_per_account).
  // `peers`: with leases, where a calibration request for a session another replica runs is
  // forwarded (none: not forwarded). `metrics`, when set, counts the quota refusals.
  SessionsService(Store& store, SessionHub& hub, RoutineCache& routines, StreamGuard& guard,
                  const ServiceOptions& options, const SessionHub::Options& watch_limits,
                  Peers* peers = nullptr, ServerMetrics* metrics = nullptr)
      : store_(store),
        hub_(hub),
        guard_(guard),
        options_(options),
        peers_(peers),
        metrics_(metrics),
        playbacks_(watch_limits.max_watchers_per_session, watch_limits.max_watchers_per_account),
        takes_(store, routines) {}
  grpc::Status StartSession(grpc::ServerContext*, const v1::StartSessionRequest*,
                            v1::Session*) override;
  grpc::Status GetCurrentSession(grpc::ServerContext*, const v1::GetCurrentSessionRequest*,
                                 v1::Session*) override;
  grpc::Status EndSession(grpc::ServerContext*, const v1::EndSessionRequest*,
                          v1::Session*) override;
  grpc::Status RequestCalibration(grpc::ServerContext*, const v1::CalibrationRequest*,
                                  v1::CalibrationResponse*) override;
  grpc::ServerBidiReactor<v1::IngestMessage, v1::IngestReply>* Ingest(
      grpc::CallbackServerContext*) override;
  grpc::ServerWriteReactor<v1::WatchEvent>* Watch(grpc::CallbackServerContext*,
                                                  const v1::WatchRequest*) override;
  // Ends the playback streams (shutdown) and refuses new ones; live streams are the hub's.
  void Stop();

  // The playback streams that run, so Stop() can cancel them, and how many watch each session.
  class PlaybackRegistry {
   public:
    PlaybackRegistry(std::size_t max_per_session, std::size_t max_per_account)
        : max_per_session_(max_per_session), max_per_account_(max_per_account) {}
    // UNAVAILABLE once stopped, RESOURCE_EXHAUSTED when the session has max_per_session watchers
    // or `account_id` has max_per_account of them.
    ApiStatus Add(grpc::CallbackServerContext* context, std::int64_t session_id,
                  std::int64_t account_id) ABSL_LOCKS_EXCLUDED(mu_);
    void Remove(grpc::CallbackServerContext* context) ABSL_LOCKS_EXCLUDED(mu_);
    void Stop() ABSL_LOCKS_EXCLUDED(mu_);

   private:
    struct Played {
      std::int64_t session_id;
      std::int64_t account_id;
    };
    const std::size_t max_per_session_;
    const std::size_t max_per_account_;
    Mutex mu_;
    // The session each plays, and for whom.
    std::map<grpc::CallbackServerContext*, Played> running_ ABSL_GUARDED_BY(mu_);
    bool stopped_ ABSL_GUARDED_BY(mu_) = false;
  };

 private:
  Store& store_;
  SessionHub& hub_;
  StreamGuard& guard_;
  const ServiceOptions options_;
  Peers* peers_;
  ServerMetrics* const metrics_;
  PlaybackRegistry playbacks_;
  PlaybackTakes takes_;
  Mutex start_mu_;  // StartSession
};

class HistoryService final : public v1::History::Service {
 public:
  HistoryService(Store& store, StreamGuard& guard, ExportCalls::Options exports = {})
      : store_(store), exports_(exports, guard) {}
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
  grpc::Status ExportTakeStream(grpc::ServerContext*, const v1::ExportTakeRequest*,
                                grpc::ServerWriter<v1::ExportTakeChunk>*) override;

 private:
  Store& store_;
  ExportCalls exports_;  // both kinds of export
};

class ProgrammesService final : public v1::Programmes::Service {
 public:
  explicit ProgrammesService(Store& store) : store_(store) {}
  grpc::Status Prescribe(grpc::ServerContext*, const v1::PrescribeRequest*,
                         v1::PrescriptionVersion*) override;
  grpc::Status GetProgramme(grpc::ServerContext*, const v1::GetProgrammeRequest*,
                            v1::Programme*) override;
  grpc::Status ListPrescriptions(grpc::ServerContext*, const v1::ListPrescriptionsRequest*,
                                 v1::ListPrescriptionsResponse*) override;
  grpc::Status RateSession(grpc::ServerContext*, const v1::RateSessionRequest*,
                           v1::RateSessionResponse*) override;
  grpc::Status ListPatientOverviews(grpc::ServerContext*, const v1::ListPatientOverviewsRequest*,
                                    v1::ListPatientOverviewsResponse*) override;

 private:
  Store& store_;
};

}  // namespace emotion::server

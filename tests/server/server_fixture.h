// A real session server for a test: in-process on port 0 with a SQLite file in a temporary folder,
// an admin account, and helpers to make real gRPC clients and log them in.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "emotion/take.h"
#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/history.grpc.pb.h"
#include "emotion/v1/programme.grpc.pb.h"
#include "emotion/v1/routines.grpc.pb.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "server/server.h"
#include "temp_dir.h"
#include "test_database.h"

namespace emotion::testing {

// A routine short enough for tests that run whole sessions ("reach"): two poses that move every
// limb, held briefly; a pose that does not come is let go after a second, with no widening, so a
// patient who does not move scores low.
inline constexpr const char* kReachRoutine = R"(routine reach
title Reach and bend
rate_hz 100
start_hold_s 0.3
tolerance_deg 15
gate_hold_s 0.3
assist_after_s 0
skip_after_s 1
hold_s 0.3
move_s 0.5
milestone up
  shoulder_l elevation 150
  shoulder_r elevation 150
  hip_l flexion 30
  hip_r flexion 30
milestone bend
  shoulder_l elevation 80
  shoulder_r elevation 80
  hip_l flexion 70
  hip_r flexion 70
  knee_l flexion 60
  knee_r flexion 60
)";

inline constexpr const char* kAdminName = "admin";
inline constexpr const char* kPassword = "correct horse battery";

// A clock the test moves by hand (Unix seconds).
struct ManualClock {
  std::atomic<std::int64_t> now{1'800'000'000};
};

class TestServer {
 public:
  // `tweak` may change the options before the server starts.
  explicit TestServer(const std::function<void(server::ServerOptions&)>& tweak = {});
  ~TestServer();

  // Stops the server and starts another on the same database (a restart), with the options
  // changed by `tweak` if given.
  void Restart(const std::function<void(server::ServerOptions&)>& tweak = {});

  std::shared_ptr<grpc::Channel> channel() const { return channel_; }
  int port() const { return server_->port(); }
  // The database: an SQLite file, or a PostgreSQL URL in the run against PostgreSQL.
  std::string db_path() const { return db_.target(); }
  ManualClock& clock() { return clock_; }
  server::Server& server() { return *server_; }

  std::unique_ptr<v1::Accounts::Stub> accounts() const { return v1::Accounts::NewStub(channel_); }
  std::unique_ptr<v1::Routines::Stub> routines() const { return v1::Routines::NewStub(channel_); }
  std::unique_ptr<v1::Sessions::Stub> sessions() const { return v1::Sessions::NewStub(channel_); }
  std::unique_ptr<v1::History::Stub> history() const { return v1::History::NewStub(channel_); }
  std::unique_ptr<v1::Programmes::Stub> programmes() const {
    return v1::Programmes::NewStub(channel_);
  }

  // Logs in and returns the token; REQUIREs success.
  std::string Login(const std::string& name, const std::string& password = kPassword) const;
  // Creates an account with `creator_token` (default: the admin's) and returns its id.
  std::int64_t CreateAccount(const std::string& name, v1::Role role,
                             const std::string& creator_token = "") const;
  void Assign(std::int64_t therapist, std::int64_t patient) const;
  // Uploads a routine file (Routines.UploadRoutine) as the holder of `token`; REQUIREs success.
  // Returns the expert take made of it, as the server makes it (MakeExpertTake).
  Take UploadRoutine(const std::string& token, const std::string& routine_file) const;
  // Starts a session of the sun salutation for the caller of `token`; REQUIREs success.
  v1::Session StartSession(const std::string& token, v1::SessionMode mode,
                           std::int64_t source_session_id = 0) const;
  const std::string& admin_token() const { return admin_token_; }
  // History.GetSession as the holder of `token`; REQUIREs success.
  v1::Session GetSession(const std::string& token, std::int64_t id) const;
  // The sequences of every frame stored for the session, in order (History.GetTake, all pages).
  std::vector<std::uint64_t> StoredSequences(const std::string& token, std::int64_t id) const;

 private:
  void Start();
  TempDir dir_;
  TestDatabase db_{dir_};
  ManualClock clock_;
  server::ServerOptions options_;
  std::unique_ptr<server::Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::string admin_token_;
};

// A client context carrying `authorization: Bearer <token>` (none when token is empty), with a
// deadline so a broken test fails instead of hanging.
std::unique_ptr<grpc::ClientContext> Ctx(const std::string& token, int deadline_s = 30);

// A domain frame on the wire.
v1::PoseFrame WireFrame(std::uint64_t sequence, const Frame& frame);

// A PoseFrame of identity orientations.
v1::PoseFrame IdentityFrame(std::uint64_t sequence, double time_s);

}  // namespace emotion::testing

// How the upload answers a server that refuses something for good, against the real server (the
// emotion-server program, a real SQLite file): a frame refused as invalid is skipped and the
// stream goes on; a log-in the server no longer takes stops the upload (until the token file has
// a new one, when the agent has a token file) and the spool keeps everything for the next run.
// (Transient failures, the server away, are in spool_server_test.)
#include <signal.h>

#include <catch2/catch.hpp>

#include "capture-agent/upload/uploader.h"
#include "emotion/client/token_file.h"
#include "emotion/take_file.h"
#include "emotion/v1/refusal.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "fresh_server.h"
#include "server_fixture.h"
#include "shell.h"
#include "temp_dir.h"
#include "test_spool.h"

namespace emotion::agent {
namespace {

namespace v1 = emotion::v1;
using namespace testing;
using Clock = std::chrono::steady_clock;

// Frames told apart by the pelvis's turn.
Frame FrameAt(double time_s, double pelvis_deg) {
  Frame f;
  f.time_s = time_s;
  f.pose[Index(Segment::kPelvis)] = RotZDeg(pelvis_deg);
  return f;
}

struct Notices {
  std::mutex mu;
  std::vector<std::string> texts;
  Uploader::Callbacks Callbacks() {
    Uploader::Callbacks c;
    c.notice = [this](const std::string& text) {
      std::lock_guard lock(mu);
      texts.push_back(text);
    };
    return c;
  }
  bool Any(const std::string& part) {
    std::lock_guard lock(mu);
    for (const std::string& t : texts) {
      if (t.find(part) != std::string::npos) return true;
    }
    return false;
  }
  std::string All() {
    std::lock_guard lock(mu);
    std::string all;
    for (const std::string& t : texts) all += t + "\n";
    return all;
  }
};

TEST_CASE("Upload: the refused frame is the status's detail, or for an older server its message's",
          "[upload]") {
  const grpc::Status bad(grpc::StatusCode::INVALID_ARGUMENT,
                         "frame 6: sensor time 0.5 s is before 10.4 s");
  // A 0.5 server's detail is what counts, whatever the message says.
  CHECK(RefusedFrameOf(v1::WithRefusedFrame(bad, 9)) == 9u);
  CHECK(RefusedFrameOf(
            v1::WithRefusedFrame({grpc::StatusCode::INVALID_ARGUMENT, "reworded"}, 12)) == 12u);
  // An older server's status has no detail: its message names the frame.
  CHECK(RefusedFrameOf(bad) == 6u);
  // Details that are not ours, or garbage, name nothing; nor does any other code.
  CHECK_FALSE(RefusedFrameOf({grpc::StatusCode::INVALID_ARGUMENT, bad.error_message(),
                              std::string("\x0a\x03", 2) + "abc"}));
  CHECK_FALSE(
      RefusedFrameOf({grpc::StatusCode::INVALID_ARGUMENT, bad.error_message(), "\xff\xff\xff"}));
  CHECK_FALSE(RefusedFrameOf(
      {grpc::StatusCode::INVALID_ARGUMENT, bad.error_message(), std::string(5000, 'x')}));
  CHECK_FALSE(RefusedFrameOf(v1::WithRefusedFrame(bad, 0)));
  CHECK_FALSE(
      RefusedFrameOf(v1::WithRefusedFrame({grpc::StatusCode::UNAVAILABLE, "frame 6: busy"}, 6)));
}

TEST_CASE("Upload: the refused frame named in an older server's message is found", "[upload]") {
  CHECK(RefusedFrameSequence("frame 6: sensor time 0.5 s is before the previous 10.4 s") == 6u);
  CHECK(RefusedFrameSequence("frame 17: segment chest: norm 0.93 is not unit") == 17u);
  CHECK(RefusedFrameSequence("frame sequence 9 follows 12: sequences must increase") == 9u);
  CHECK_FALSE(RefusedFrameSequence("frame sequence 0: sequences start at 1"));
  CHECK_FALSE(RefusedFrameSequence("a sensor report lists at most 64 sensors"));
  CHECK_FALSE(RefusedFrameSequence("frames come only from the patient's own agent"));
  CHECK_FALSE(RefusedFrameSequence("frame 12x: nonsense"));
  CHECK_FALSE(RefusedFrameSequence("frame 99999999999999999999999: too long"));
  CHECK_FALSE(RefusedFrameSequence(""));
}

TEST_CASE(
    "Upload: frames the server refuses as invalid are skipped with its message and the stream goes "
    "on",
    "[upload][server]") {
  FreshServer fresh;
  emotion::testing::TempDir& dir = fresh.dir;
  ServerProcess& server = *fresh.server;
  const Player player = MakePlayerWithSession(server.address());

  // A first spool uploads frames 1..5 at 10.0..10.4 s.
  {
    auto spool = OpenTestSpool(dir.file("first.take"));
    for (int k = 0; k < 5; ++k) REQUIRE(spool->Append(FrameAt(10 + 0.1 * k, k)).ok());
    Uploader up(FastUploadOptions(server.address(), player.token), *spool, {});
    up.Start();
    REQUIRE(Eventually([&] { return spool->state().acked == 5; }));
    up.Stop();
  }
  // A replaced spool: its frames 6 and 7 are earlier than the server's newest frame, which the
  // server refuses for good; 8..12 are after it.
  auto spool = OpenTestSpool(dir.file("second.take"));
  for (int k = 0; k < 7; ++k) REQUIRE(spool->Append(FrameAt(0.1 * k, 50 + k)).ok());
  for (int k = 0; k < 5; ++k) REQUIRE(spool->Append(FrameAt(11 + 0.1 * k, 60 + k)).ok());
  Notices notices;
  Uploader up(FastUploadOptions(server.address(), player.token), *spool, notices.Callbacks());
  up.Start();
  const bool drained = Eventually([&] { return spool->unacknowledged() == 0; });
  INFO(notices.All());
  REQUIRE(drained);
  CHECK(spool->state().acked == 12);
  CHECK(up.refused_frames() == 2);
  CHECK(up.state() == LinkState::kStreaming);
  up.Stop();
  CHECK(notices.Any("refused frame 6 for good (frame 6: sensor time 0.5"));
  CHECK(notices.Any("is before the previous 10.4"));
  CHECK(notices.Any("refused frame 7 for good"));

  // Stored: the first spool's 1..5, then 8..12 of the second, each once, as the spool has them.
  const std::vector<v1::TakeFrame> stored = StoredTake(server.address(), player);
  Result<Take> spooled = ReadTakeFile(dir.file("second.take"));
  REQUIRE(spooled.ok());
  std::vector<std::uint64_t> sequences;
  for (const v1::TakeFrame& f : stored) sequences.push_back(f.frame().sequence());
  CHECK(sequences == std::vector<std::uint64_t>{1, 2, 3, 4, 5, 8, 9, 10, 11, 12});
  for (std::size_t i = 5; i < stored.size(); ++i) {
    const v1::PoseFrame& f = stored[i].frame();
    const Frame& s = spooled->frames[f.sequence() - 1];
    CHECK(f.sensor_time_s() == Approx(s.time_s).margin(1e-9));
    const v1::Quaternion& q = f.segments(0);
    CHECK(GeodesicAngleDeg(Quat(q.w(), q.x(), q.y(), q.z()), s.pose[0]) < 0.01);
  }
}

TEST_CASE(
    "Upload: a log-in the server no longer takes stops the upload and the spool keeps every frame",
    "[upload][server]") {
  FreshServer fresh;
  emotion::testing::TempDir& dir = fresh.dir;
  const std::string& db = fresh.db;
  std::unique_ptr<ServerProcess>& server = fresh.server;
  const int port = server->port();
  const std::string address = server->address();
  Player player = MakePlayerWithSession(address);
  const std::string spool_path = dir.file("spool.take");

  std::vector<std::string> notices;
  std::mutex mu;
  auto agent = MakeAgent(spool_path, address, player.token, &notices, &mu);
  REQUIRE(agent->Start().ok());
  REQUIRE(Eventually([&] { return agent->spool().state().acked >= 30; }));

  // The token ends (logged out elsewhere); the agent finds out when it next connects.
  {
    auto accounts = v1::Accounts::NewStub(Channel(address));
    grpc::ClientContext ctx;
    Authorize(ctx, player.token);
    v1::LogoutResponse resp;
    REQUIRE(accounts->Logout(&ctx, v1::LogoutRequest(), &resp).ok());
  }
  server->Stop(SIGKILL);
  server = std::make_unique<ServerProcess>(db, dir.path().string(), port);
  REQUIRE(Eventually([&] {
    return agent->StatusLine().find("log-in refused, upload stopped") != std::string::npos;
  }));
  {
    std::lock_guard lock(mu);
    bool said = false;
    for (const auto& n : notices) {
      said |=
          n.find(
              "the server refused this log-in (unknown token; log in again): the upload stops") !=
              std::string::npos &&
          n.find("emotionctl login") != std::string::npos;
    }
    CHECK(said);
  }
  // Recording goes on; nothing more is uploaded, and draining does not wait for what cannot come.
  const std::uint64_t acked = agent->spool().state().acked;
  const std::uint64_t at_refusal = agent->spool().last_sequence();
  REQUIRE(Eventually([&] { return agent->spool().last_sequence() >= at_refusal + 50; }));
  CHECK(agent->spool().state().acked == acked);
  const auto drain_start = Clock::now();
  CHECK_FALSE(agent->Drain(std::chrono::seconds(10)));
  CHECK(Clock::now() - drain_start < std::chrono::seconds(5));
  agent->Stop();
  agent.reset();

  // Logged in again, the next run uploads everything the spool kept.
  auto accounts = v1::Accounts::NewStub(Channel(address));
  player.token = LoginAs(*accounts, "player1", "player1-password-1");
  agent = MakeAgent(spool_path, address, player.token, &notices, &mu);
  REQUIRE(agent->Start().ok());
  REQUIRE(agent->Drain(std::chrono::seconds(20)));
  agent->Stop();
  CheckCompleteAndEqualToSpool(StoredTake(address, player), spool_path);
}

TEST_CASE(
    "Upload: after a refused log-in the upload waits for a new one in the token file and goes on",
    "[upload][server]") {
  FreshServer fresh;
  emotion::testing::TempDir& dir = fresh.dir;
  const std::string address = fresh.server->address();
  const Player player = MakePlayerWithSession(address);
  auto accounts = v1::Accounts::NewStub(Channel(address));
  {
    grpc::ClientContext ctx;
    Authorize(ctx, player.token);
    v1::LogoutResponse resp;
    REQUIRE(accounts->Logout(&ctx, v1::LogoutRequest(), &resp).ok());
  }
  // The file still has the token that was logged out, as after a log-out on another PC.
  const std::string token_file = dir.file("token");
  REQUIRE(client::WriteTokenFile(token_file, {address, player.token}).ok());

  auto spool = OpenTestSpool(dir.file("spool.take"));
  for (int k = 0; k < 20; ++k) REQUIRE(spool->Append(FrameAt(0.01 * k, k)).ok());
  UploaderOptions options = FastUploadOptions(address, player.token);
  options.token_file = token_file;
  options.token_file_poll = std::chrono::milliseconds(50);
  Notices notices;
  Uploader up(options, *spool, notices.Callbacks());
  up.Start();
  REQUIRE(Eventually([&] { return up.state() == LinkState::kAwaitingLogIn; }));
  CHECK(notices.Any("the upload waits"));
  CHECK(notices.Any("emotionctl login"));
  CHECK(spool->unacknowledged() == 20);

  // The file rewritten with the same token is no new log-in: still waiting.
  REQUIRE(client::WriteTokenFile(token_file, {address, player.token}).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // four polls of the file
  CHECK(up.state() == LinkState::kAwaitingLogIn);

  // `emotionctl login` as the player: the upload goes on by itself and stores every frame.
  const std::string fresh_token = LoginAs(*accounts, "player1", "player1-password-1");
  REQUIRE(client::WriteTokenFile(token_file, {address, fresh_token}).ok());
  REQUIRE(Eventually([&] { return spool->unacknowledged() == 0; }));
  INFO(notices.All());
  CHECK(notices.Any("a new log-in in " + token_file + ": uploading again"));
  CHECK(up.state() == LinkState::kStreaming);
  up.Stop();
  CHECK(StoredTake(address, Player{fresh_token, player.session_id}).size() == 20);
}

TEST_CASE("Upload: a therapist's agent waits for their expert recording, then streams to it",
          "[upload][server]") {
  FreshServer fresh;
  emotion::testing::TempDir& dir = fresh.dir;
  ServerProcess& server = *fresh.server;
  Register(server.address(), "coach1", v1::ROLE_THERAPIST);
  auto accounts = v1::Accounts::NewStub(Channel(server.address()));
  const std::string token = LoginAs(*accounts, "coach1", "coach1-password-1");

  auto spool = OpenTestSpool(dir.file("spool.take"));
  REQUIRE(spool->Append(FrameAt(0, 0)).ok());
  Notices notices;
  Uploader up(FastUploadOptions(server.address(), token), *spool, notices.Callbacks());
  up.Start();
  // A therapist has no session until they start a recording: the agent waits, keeping the frame.
  REQUIRE(Eventually([&] { return up.state() == LinkState::kNoSession; }));
  CHECK(spool->unacknowledged() == 1);

  auto sessions = v1::Sessions::NewStub(Channel(server.address()));
  grpc::ClientContext ctx;
  Authorize(ctx, token);
  v1::StartSessionRequest req;
  req.set_routine_id("sun-salutation");
  req.set_kind(v1::SESSION_KIND_EXPERT_RECORDING);
  v1::Session recording;
  REQUIRE(sessions->StartSession(&ctx, req, &recording).ok());
  REQUIRE(Eventually(
      [&] { return up.state() == LinkState::kStreaming && spool->unacknowledged() == 0; }));
  CHECK(up.session_id() == recording.id());
  up.Stop();
}

TEST_CASE("Upload: over TLS the agent streams when it trusts the server's CA, and not without it",
          "[upload][tls]") {
  emotion::testing::TempDir dir;
  const emotion::testing::ShellRun cert = emotion::testing::RunShell(
      std::string(EMOTION_SOURCE_DIR) + "/deploy/clinic/make-trial-cert.sh " + dir.file("tls") +
      " clinic.test 2>&1");
  INFO(cert.out);
  REQUIRE(cert.exit_code == 0);
  const std::string db = dir.file("x.db");
  ServerProcess::CreateAdmin(db, "admin", "admin-password-1");
  ServerProcess server(
      db, dir.path().string(), 0,
      {"--tls-cert", dir.file("tls/server.crt"), "--tls-key", dir.file("tls/server.key")});
  const std::string ca = emotion::testing::ReadFileText(dir.file("tls/ca.crt"));
  REQUIRE_FALSE(ca.empty());
  TrustCa(ca);
  const Player player = MakePlayerWithSession(server.address());

  {
    // Plain text to a TLS server: nothing gets through, the agent keeps recording and says why.
    Notices notices;
    auto spool = OpenTestSpool(dir.file("plain.take"));
    for (int k = 0; k < 10; ++k) REQUIRE(spool->Append(FrameAt(0.01 * k, 0)).ok());
    Uploader up(FastUploadOptions(server.address(), player.token), *spool, notices.Callbacks());
    up.Start();
    CHECK(Eventually([&] { return notices.Any("cannot reach"); }));
    up.Stop();
    CHECK(spool->state().acked == 0);
  }
  UploaderOptions tls = FastUploadOptions(server.address(), player.token);
  tls.ca_pem = ca;
  Notices notices;
  auto spool = OpenTestSpool(dir.file("tls.take"));
  for (int k = 0; k < 30; ++k) REQUIRE(spool->Append(FrameAt(0.01 * k, 0)).ok());
  Uploader up(tls, *spool, notices.Callbacks());
  up.Start();
  const bool acked = Eventually([&] { return spool->state().acked >= 30; });
  INFO(notices.All());
  REQUIRE(acked);
  up.Stop();
  CHECK(StoredTake(server.address(), player).size() == 30);
  TrustCa("");
}

}  // namespace
}  // namespace emotion::agent

namespace emotion::agent {
namespace {

TEST_CASE(
    "Upload: frames go in one message every batch interval, or one a message with batching off",
    "[upload][server]") {
  FreshServer fresh;
  const Player player = MakePlayerWithSession(fresh.server->address());
  auto spool = OpenTestSpool(fresh.dir.file("batches.take"));
  for (const int batch_ms : {40, 0}) {
    INFO("batch interval " << batch_ms << " ms");
    UploaderOptions options = FastUploadOptions(fresh.server->address(), player.token);
    options.batch_interval = std::chrono::milliseconds(batch_ms);
    Uploader up(options, *spool, {});
    up.Start();
    // 100 Hz for a second and a half, as a recorder appends them.
    const double t0 = batch_ms == 40 ? 0.0 : 10.0;
    for (int k = 0; k < 150; ++k) {
      REQUIRE(spool->Append(FrameAt(t0 + 0.01 * k, k % 90)).ok());
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    REQUIRE(Eventually([&] { return spool->unacknowledged() == 0; }));
    if (batch_ms > 0) {
      // About one message per 40 ms (four frames; fewer and larger when the stream opens late,
      // as under a sanitizer), not one a frame.
      CHECK(up.frame_messages() < 150 / 2);
    } else {
      CHECK(up.frame_messages() == 150);
    }
    up.Stop();
  }
  // Stored once each, in order, whichever way they came.
  const std::vector<v1::TakeFrame> stored = StoredTake(fresh.server->address(), player);
  REQUIRE(stored.size() == 300);
  for (std::size_t i = 0; i < stored.size(); ++i) CHECK(stored[i].frame().sequence() == i + 1);
}

}  // namespace
}  // namespace emotion::agent

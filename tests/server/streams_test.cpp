// The life of the Ingest and Watch streams against a real server: who ends them and with what
// status (a second agent, EndSession, a shutdown, the frame limit), one open session per patient,
// sessions leaving memory once nothing uses them and coming back on resume, player playback, and
// the server over TLS.
#include <catch2/catch.hpp>
#include <chrono>
#include <future>

#include "server_fixture.h"
#include "shell.h"
#include "test_agent.h"
#include "test_watcher.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;

// A server of its own (`tweak`: as TestServer's) with one player logged in.
struct Patient {
  explicit Patient(const std::function<void(server::ServerOptions&)>& tweak = {}) : server(tweak) {}
  TestServer server;
  std::int64_t id = server.CreateAccount("pat", v1::ROLE_PLAYER);
  std::string token = server.Login("pat");
};

// How many of the patient's sessions are open (active or interrupted); REQUIREs `total` in all.
int OpenSessions(Patient& p, int total) {
  v1::ListSessionsResponse list;
  auto ctx = Ctx(p.token);
  REQUIRE(p.server.history()->ListSessions(ctx.get(), v1::ListSessionsRequest(), &list).ok());
  REQUIRE(list.sessions_size() == total);
  int open = 0;
  for (const v1::Session& s : list.sessions()) {
    open += s.state() == v1::SESSION_STATE_ACTIVE || s.state() == v1::SESSION_STATE_INTERRUPTED;
  }
  return open;
}

// Sends frames first..last at 100 Hz sensor time and waits for the ack of the last.
void SendFrames(TestAgent& agent, std::uint64_t first, std::uint64_t last) {
  for (std::uint64_t seq = first; seq <= last; ++seq) {
    REQUIRE(agent.Send(IdentityFrame(seq, static_cast<double>(seq) / 100.0)));
  }
  REQUIRE(agent.WaitForAck(last, 10s));
}

// A live session with a watcher and an agent that has sent three frames.
struct Watched {
  Patient p;
  v1::Session session = p.server.StartSession(p.token, v1::SESSION_MODE_LIVE);
  std::unique_ptr<v1::Sessions::Stub> stub = p.server.sessions();
  TestWatcher watcher{*stub, p.token, session.id()};
  std::unique_ptr<TestAgent> agent;
  Watched() {
    REQUIRE(watcher.WaitForEvents(1, 10s));
    agent = std::make_unique<TestAgent>(*stub, p.token, session.id());
    REQUIRE(agent->ready());
    SendFrames(*agent, 1, 3);
  }
};

bool HasState(const std::vector<v1::WatchEvent>& events, v1::SessionState state) {
  return std::any_of(events.begin(), events.end(), [&](const v1::WatchEvent& e) {
    return e.has_session() && e.session().state() == state;
  });
}

TEST_CASE("streams: a second agent takes the session over and the first is told why") {
  Patient p;
  const v1::Session session = p.server.StartSession(p.token, v1::SESSION_MODE_LIVE);
  auto stub = p.server.sessions();
  TestAgent first(*stub, p.token, session.id());
  REQUIRE(first.ready());
  SendFrames(first, 1, 5);

  TestAgent second(*stub, p.token, session.id());
  REQUIRE(second.ready());
  CHECK(second.ready_message().durable_sequence() == 5);
  const grpc::Status ended = first.WaitForEnd(10s);
  CHECK(ended.error_code() == grpc::StatusCode::FAILED_PRECONDITION);
  CHECK(ended.error_message().find("another agent has taken this session over") !=
        std::string::npos);
  // The new agent carries on where the first stopped.
  SendFrames(second, 6, 10);
  CHECK(second.Finish().ok());
}

TEST_CASE("streams: ending a session ends its agent's stream with the reason and its watchers'") {
  Watched w;
  v1::EndSessionRequest req;
  req.set_session_id(w.session.id());
  v1::Session out;
  auto ctx = Ctx(w.p.token);
  REQUIRE(w.stub->EndSession(ctx.get(), req, &out).ok());
  CHECK(out.state() == v1::SESSION_STATE_ENDED);
  const grpc::Status agent_end = w.agent->WaitForEnd(10s);
  CHECK(agent_end.error_code() == grpc::StatusCode::FAILED_PRECONDITION);
  CHECK(agent_end.error_message().find("was ended") != std::string::npos);
  CHECK(w.watcher.WaitForEnd(10s).ok());
  CHECK(HasState(w.watcher.events(), v1::SESSION_STATE_ENDED));
}

TEST_CASE(
    "streams: a session that reaches its frame limit is ended, with every frame before it kept") {
  Patient p([](server::ServerOptions& o) { o.hub.max_session_frames = 50; });
  TestServer& server = p.server;
  const std::string& token = p.token;
  const v1::Session session = server.StartSession(token, v1::SESSION_MODE_LIVE);
  auto stub = server.sessions();
  TestWatcher watcher(*stub, token, session.id());
  REQUIRE(watcher.WaitForEvents(1, 10s));
  {
    TestAgent agent(*stub, token, session.id());
    REQUIRE(agent.ready());
    SendFrames(agent, 1, 50);
    REQUIRE(agent.Send(IdentityFrame(51, 0.51)));
    const grpc::Status end = agent.WaitForEnd(10s);
    CHECK(end.error_code() == grpc::StatusCode::FAILED_PRECONDITION);
    CHECK(end.error_message() ==
          "session " + std::to_string(session.id()) +
              " reached its limit of 50 frames and was ended; start a new one");
  }
  CHECK(watcher.WaitForEnd(10s).ok());
  CHECK(HasState(watcher.events(), v1::SESSION_STATE_ENDED));
  // An agent that comes back finds it over.
  TestAgent again(*stub, token, session.id());
  CHECK_FALSE(again.ready());
  CHECK(again.Finish().error_code() == grpc::StatusCode::FAILED_PRECONDITION);
  v1::GetSessionRequest get;
  get.set_session_id(session.id());
  v1::Session stored;
  auto ctx = Ctx(token);
  REQUIRE(server.history()->GetSession(ctx.get(), get, &stored).ok());
  CHECK(stored.state() == v1::SESSION_STATE_ENDED);
  CHECK(stored.durable_sequence() == 50);
}

TEST_CASE(
    "streams: a session resumed after a restart counts its stored frames once toward its limit") {
  // 30 frames before the restart are replayed when the session is loaded again; they count,
  // once: 20 more reach the limit of 50, the 51st ends the session.
  const auto limit = [](server::ServerOptions& o) { o.hub.max_session_frames = 50; };
  Patient p(limit);
  const v1::Session session = p.server.StartSession(p.token, v1::SESSION_MODE_LIVE);
  {
    auto stub = p.server.sessions();
    TestAgent agent(*stub, p.token, session.id());
    REQUIRE(agent.ready());
    SendFrames(agent, 1, 30);
  }
  p.server.Restart(limit);
  auto stub = p.server.sessions();
  TestAgent agent(*stub, p.token, session.id());
  REQUIRE(agent.ready());
  CHECK(agent.ready_message().durable_sequence() == 30);
  SendFrames(agent, 31, 50);
  REQUIRE(agent.Send(IdentityFrame(51, 0.51)));
  const grpc::Status end = agent.WaitForEnd(10s);
  CHECK(end.error_code() == grpc::StatusCode::FAILED_PRECONDITION);
  CHECK(end.error_message().find("reached its limit of 50 frames") != std::string::npos);
}

TEST_CASE("streams: sessions started at once for one patient leave exactly one open") {
  Patient p;
  std::vector<std::future<grpc::Status>> starts;
  for (int i = 0; i < 8; ++i) {
    starts.push_back(std::async(std::launch::async, [&p] {
      v1::StartSessionRequest req;
      req.set_routine_id("sun-salutation");
      req.set_mode(v1::SESSION_MODE_LIVE);
      v1::Session out;
      auto ctx = Ctx(p.token);
      return p.server.sessions()->StartSession(ctx.get(), req, &out);
    }));
  }
  for (auto& s : starts) CHECK(s.get().ok());
  CHECK(OpenSessions(p, 8) == 1);
}

TEST_CASE("streams: two servers on one database, starts at once for one patient leave one open") {
  Patient p;
  // A second server on the same database, as a second replica would be.
  server::ServerOptions options;
  options.listen = "127.0.0.1:0";
  options.db_path = p.server.db_path();
  options.accounts.password_limits = server::PasswordLimits::Minimum();
  auto second = server::Server::Start(options);
  REQUIRE(second.status().message() == "");
  auto other = grpc::CreateChannel("127.0.0.1:" + std::to_string((*second)->port()),
                                   grpc::InsecureChannelCredentials());
  std::vector<std::future<grpc::Status>> starts;
  for (int i = 0; i < 8; ++i) {
    auto channel = i % 2 == 0 ? p.server.channel() : other;
    starts.push_back(std::async(std::launch::async, [&p, channel] {
      v1::StartSessionRequest req;
      req.set_routine_id("sun-salutation");
      req.set_mode(v1::SESSION_MODE_CALIBRATE);
      v1::Session out;
      auto ctx = Ctx(p.token);
      return v1::Sessions::NewStub(channel)->StartSession(ctx.get(), req, &out);
    }));
  }
  for (auto& s : starts) {
    const grpc::Status status = s.get();
    CHECK(status.error_message() == "");
  }
  CHECK(OpenSessions(p, 8) == 1);
  (*second)->Shutdown();
}

TEST_CASE("streams: a session leaves memory when nothing uses it and resumes from storage") {
  Patient p;
  const v1::Session session = p.server.StartSession(p.token, v1::SESSION_MODE_LIVE);
  auto stub = p.server.sessions();
  CHECK(p.server.server().live_sessions() == 0);  // started, but nobody streams yet
  {
    TestAgent agent(*stub, p.token, session.id());
    REQUIRE(agent.ready());
    CHECK(p.server.server().live_sessions() == 1);
    SendFrames(agent, 1, 40);
    REQUIRE(agent.Finish().ok());
  }
  // Interrupted, every frame durable, no agent, no watcher: nothing is kept.
  CHECK(p.server.server().live_sessions() == 0);

  TestWatcher watcher(*stub, p.token, session.id());
  REQUIRE(watcher.WaitForEvents(1, 10s));
  CHECK(watcher.events()[0].session().state() == v1::SESSION_STATE_INTERRUPTED);
  CHECK(p.server.server().live_sessions() == 1);
  TestAgent again(*stub, p.token, session.id());
  REQUIRE(again.ready());
  CHECK(again.ready_message().durable_sequence() == 40);
  CHECK(again.ready_message().last_sensor_time_s() == Approx(0.40));
  SendFrames(again, 41, 60);
  REQUIRE(watcher.WaitFor(
      [](const auto& events) {
        return std::any_of(events.begin(), events.end(), [](const v1::WatchEvent& e) {
          return e.has_player() && e.player().sequence() == 60;
        });
      },
      10s));
  REQUIRE(again.Finish().ok());
  watcher.Cancel();
  (void)watcher.WaitForEnd(10s);

  // The stored take has each frame once.
  v1::GetTakeRequest take_req;
  take_req.set_session_id(session.id());
  v1::GetTakeResponse take;
  auto ctx = Ctx(p.token);
  REQUIRE(p.server.history()->GetTake(ctx.get(), take_req, &take).ok());
  REQUIRE(take.frames_size() == 60);
  for (int i = 0; i < take.frames_size(); ++i) {
    CHECK(take.frames(i).frame().sequence() == static_cast<std::uint64_t>(i + 1));
  }
}

TEST_CASE("streams: player playback plays the stored take at its own pace, then ends") {
  Patient p;
  const v1::Session calibrate = p.server.StartSession(p.token, v1::SESSION_MODE_CALIBRATE);
  auto stub = p.server.sessions();
  {
    TestAgent agent(*stub, p.token, calibrate.id());
    REQUIRE(agent.ready());
    SendFrames(agent, 1, 80);
    REQUIRE(agent.Finish().ok());
  }
  const v1::Session playback =
      p.server.StartSession(p.token, v1::SESSION_MODE_PLAYER_PLAYBACK, calibrate.id());
  const auto start = std::chrono::steady_clock::now();
  TestWatcher watcher(*stub, p.token, playback.id());
  REQUIRE(watcher.WaitForEnd(20s).ok());
  const double took =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto events = watcher.events();
  REQUIRE(events.size() == 82);  // the session, 80 frames, the session again
  CHECK(events.front().has_session());
  for (std::size_t i = 1; i <= 80; ++i) {
    REQUIRE(events[i].has_player());
    CHECK(events[i].player().sequence() == i);
    CHECK(events[i].session_time_s() == Approx(static_cast<double>(i - 1) / 100.0).margin(1e-6));
  }
  CHECK(events.back().session().state() == v1::SESSION_STATE_ENDED);
  // 80 frames 10 ms apart: paced, not sent at once.
  CHECK(took >= 0.75);
}

TEST_CASE("streams: a shutdown ends agent streams with UNAVAILABLE and tells watchers") {
  Watched w;
  w.p.server.server().Shutdown();
  CHECK(w.agent->WaitForEnd(10s).error_code() == grpc::StatusCode::UNAVAILABLE);
  (void)w.watcher.WaitForEnd(10s);
  CHECK(HasState(w.watcher.events(), v1::SESSION_STATE_INTERRUPTED));
}

TEST_CASE("streams: over TLS the server serves clients that trust its CA and no others") {
  TempDir dir;
  const ShellRun cert =
      RunShell(std::string(EMOTION_SOURCE_DIR) + "/deploy/clinic/make-trial-cert.sh " +
               dir.file("tls") + " clinic.test 2>&1");
  INFO(cert.out);
  REQUIRE(cert.exit_code == 0);
  server::ServerOptions options;
  options.listen = "127.0.0.1:0";
  const TestDatabase database(dir);
  options.db_path = database.target();
  options.tls_cert_file = dir.file("tls/server.crt");
  options.tls_key_file = dir.file("tls/server.key");
  options.accounts.password_limits = server::PasswordLimits::Minimum();
  REQUIRE(
      server::CreateAdmin(options.db_path, kAdminName, kPassword, options.accounts.password_limits)
          .ok());
  auto server = server::Server::Start(options);
  REQUIRE(server.ok());
  const std::string target = "127.0.0.1:" + std::to_string((*server)->port());

  auto login = [&](std::shared_ptr<grpc::ChannelCredentials> credentials) {
    auto accounts = v1::Accounts::NewStub(grpc::CreateChannel(target, credentials));
    v1::LoginRequest req;
    req.set_name(kAdminName);
    req.set_password(kPassword);
    v1::LoginResponse resp;
    auto ctx = Ctx("", 5);
    return accounts->Login(ctx.get(), req, &resp);
  };
  grpc::SslCredentialsOptions trusting;
  trusting.pem_root_certs = ReadFileText(dir.file("tls/ca.crt"));
  REQUIRE_FALSE(trusting.pem_root_certs.empty());
  const grpc::Status ok = login(grpc::SslCredentials(trusting));
  INFO(ok.error_message());
  CHECK(ok.ok());
  // Plain text, or TLS without our CA (the system's roots): no log-in.
  CHECK(login(grpc::InsecureChannelCredentials()).error_code() == grpc::StatusCode::UNAVAILABLE);
  CHECK(login(grpc::SslCredentials(grpc::SslCredentialsOptions())).error_code() ==
        grpc::StatusCode::UNAVAILABLE);

  // emotionctl with --ca.
  const ShellRun ctl = RunShell("printf '%s\\n' '" + std::string(kPassword) +
                                "' | XDG_CONFIG_HOME=" + dir.file("config") + " " +
                                EMOTIONCTL_PATH + " --server " + target + " --ca " +
                                dir.file("tls/ca.crt") + " login --user " + kAdminName + " 2>&1");
  INFO(ctl.out);
  CHECK(ctl.exit_code == 0);
  CHECK(ctl.out.find("as admin (admin)") != std::string::npos);
}

}  // namespace
}  // namespace emotion::testing

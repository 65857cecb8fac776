// The spool against the real session server (the emotion-server program, a real SQLite file):
// the server stopped mid-take and started again, the agent itself restarted, the server not up
// when the agent starts. Each time the stored take must be complete: sequences 1..N, no gap, no
// duplicate, the same poses as the spool.
#include <grpcpp/grpcpp.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <thread>

#include "agent.h"
#include "emotion/take_file.h"
#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/history.grpc.pb.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "server_process.h"
#include "sim_source.h"
#include "temp_dir.h"

namespace emotion::agent {
namespace {

namespace v1 = emotion::v1;
using testing::ServerProcess;
using Clock = std::chrono::steady_clock;

struct Player {
  std::string token;
  std::int64_t session_id = 0;
};

std::shared_ptr<grpc::Channel> Channel(const std::string& address) {
  return grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
}

void Authorize(grpc::ClientContext& ctx, const std::string& token) { ctx.AddMetadata("authorization", "Bearer " + token); }

std::string LoginAs(v1::Accounts::Stub& accounts, const std::string& name, const std::string& password) {
  grpc::ClientContext ctx;
  v1::LoginRequest req;
  req.set_name(name);
  req.set_password(password);
  v1::LoginResponse resp;
  const grpc::Status st = accounts.Login(&ctx, req, &resp);
  INFO(st.error_message());
  REQUIRE(st.ok());
  return resp.token();
}

// An admin creates a player, who logs in and starts a live session of the sun salutation.
Player MakePlayerWithSession(const std::string& address, bool start_session = true) {
  auto accounts = v1::Accounts::NewStub(Channel(address));
  const std::string admin = LoginAs(*accounts, "admin", "admin-password-1");
  {
    grpc::ClientContext ctx;
    Authorize(ctx, admin);
    v1::RegisterRequest req;
    req.set_name("player1");
    req.set_password("player-password-1");
    req.set_role(v1::ROLE_PLAYER);
    req.set_display_name("Player One");
    v1::Account account;
    const grpc::Status st = accounts->Register(&ctx, req, &account);
    INFO(st.error_message());
    REQUIRE(st.ok());
  }
  Player p;
  p.token = LoginAs(*accounts, "player1", "player-password-1");
  if (start_session) {
    auto sessions = v1::Sessions::NewStub(Channel(address));
    grpc::ClientContext ctx;
    Authorize(ctx, p.token);
    v1::StartSessionRequest req;
    req.set_routine_id("sun-salutation");
    req.set_mode(v1::SESSION_MODE_LIVE);
    v1::Session session;
    const grpc::Status st = sessions->StartSession(&ctx, req, &session);
    INFO(st.error_message());
    REQUIRE(st.ok());
    p.session_id = session.id();
  }
  return p;
}

std::vector<v1::TakeFrame> StoredTake(const std::string& address, const Player& p) {
  auto history = v1::History::NewStub(Channel(address));
  std::vector<v1::TakeFrame> out;
  std::uint64_t after = 0;
  for (;;) {
    grpc::ClientContext ctx;
    Authorize(ctx, p.token);
    v1::GetTakeRequest req;
    req.set_session_id(p.session_id);
    req.set_after_sequence(after);
    req.set_max_frames(10000);
    v1::GetTakeResponse resp;
    const grpc::Status st = history->GetTake(&ctx, req, &resp);
    INFO(st.error_message());
    REQUIRE(st.ok());
    out.insert(out.end(), resp.frames().begin(), resp.frames().end());
    if (resp.next_after_sequence() == 0) return out;
    after = resp.next_after_sequence();
  }
}

// The stored take holds sequences 1..N, each once, with the spool's poses and times.
void CheckCompleteAndEqualToSpool(const std::vector<v1::TakeFrame>& stored, const std::string& spool_path) {
  Result<Take> spooled = ReadTakeFile(spool_path);
  REQUIRE(spooled.ok());
  REQUIRE(stored.size() == spooled->frames.size());
  for (std::size_t i = 0; i < stored.size(); ++i) {
    const v1::PoseFrame& f = stored[i].frame();
    INFO("frame " << i);
    REQUIRE(f.sequence() == i + 1);
    const Frame& s = spooled->frames[i];
    REQUIRE(f.sensor_time_s() == Approx(s.time_s).margin(1e-9));
    REQUIRE(f.segments_size() == 10);
    for (int k = 0; k < 10; ++k) {
      const Quat q(f.segments(k).w(), f.segments(k).x(), f.segments(k).y(), f.segments(k).z());
      REQUIRE(GeodesicAngleDeg(q, s.pose[static_cast<std::size_t>(k)]) < 0.01);
    }
  }
}

std::unique_ptr<Agent> MakeAgent(const std::string& spool, const std::string& address, const std::string& token,
                                 std::vector<std::string>* notices, std::mutex* mu, double tempo = 1.0) {
  SimOptions sim;
  sim.noise_deg = 0.2;  // every frame different, so a misplaced frame would show
  sim.tempo = tempo;
  sim.reaction_s = tempo < 1 ? 0.1 : sim.reaction_s;
  auto source = SimSource::Create(sim);
  REQUIRE(source.ok());
  AgentOptions o;
  o.spool_path = spool;
  UploaderOptions up;
  up.server = address;
  up.token = token;
  up.agent_id = "agent-test";
  up.min_backoff = std::chrono::milliseconds(50);
  up.max_backoff = std::chrono::milliseconds(200);
  up.no_session_poll = std::chrono::milliseconds(100);
  o.upload = up;
  o.notice = [notices, mu](const std::string& text) {
    std::lock_guard lock(*mu);
    notices->push_back(text);
  };
  auto agent = Agent::Create(std::move(o), std::move(*source), SensorMap{});
  REQUIRE(agent.ok());
  return std::move(*agent);
}

// Polls a real condition with a deadline (acks come from another process).
bool Eventually(const std::function<bool()>& done, std::chrono::seconds timeout = std::chrono::seconds(20)) {
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return done();
}

TEST_CASE("Spool: the server stopped mid-take then started again leaves no gap and no duplicate", "[spool][server]") {
  emotion::testing::TempDir dir;
  const std::string db = dir.file("x.db");
  ServerProcess::CreateAdmin(db, "admin", "admin-password-1");
  auto server = std::make_unique<ServerProcess>(db, dir.path().string());
  const int port = server->port();
  const std::string address = server->address();
  const Player player = MakePlayerWithSession(address);

  std::vector<std::string> notices;
  std::mutex mu;
  auto agent = MakeAgent(dir.file("spool.take"), address, player.token, &notices, &mu);
  REQUIRE(agent->Start().ok());
  Spool& spool = agent->spool();
  REQUIRE(Eventually([&] { return spool.state().acked >= 50; }));

  server->Stop(SIGKILL);
  const std::uint64_t at_stop = spool.last_sequence();
  // The agent records on while the server is away.
  REQUIRE(Eventually([&] { return spool.last_sequence() >= at_stop + 100; }));
  CHECK(spool.state().acked <= at_stop);
  CHECK(spool.unacknowledged() >= 100);

  server = std::make_unique<ServerProcess>(db, dir.path().string(), port);
  const std::uint64_t at_restart = spool.last_sequence();
  REQUIRE(Eventually([&] { return spool.state().acked >= at_restart + 20; }));
  REQUIRE(agent->Drain(std::chrono::seconds(20)));
  agent->Stop();

  CheckCompleteAndEqualToSpool(StoredTake(address, player), dir.file("spool.take"));
  bool reconnected = false;
  for (const auto& n : notices) reconnected |= n.find("streaming to session") != std::string::npos;
  CHECK(reconnected);
}

TEST_CASE("Spool: the agent restarted resumes after what the server has", "[spool][server]") {
  emotion::testing::TempDir dir;
  const std::string db = dir.file("x.db");
  ServerProcess::CreateAdmin(db, "admin", "admin-password-1");
  ServerProcess server(db, dir.path().string());
  const Player player = MakePlayerWithSession(server.address());
  std::vector<std::string> notices;
  std::mutex mu;
  std::uint64_t first_run = 0;
  {
    auto agent = MakeAgent(dir.file("spool.take"), server.address(), player.token, &notices, &mu);
    REQUIRE(agent->Start().ok());
    REQUIRE(Eventually([&] { return agent->spool().state().acked >= 80; }));
    // Stopped without draining: some frames are recorded but not acknowledged.
    agent->Stop();
    first_run = agent->spool().last_sequence();
  }
  REQUIRE(ReadSpoolState(dir.file("spool.take.state"))->session_id == player.session_id);
  {
    auto agent = MakeAgent(dir.file("spool.take"), server.address(), player.token, &notices, &mu);
    REQUIRE(agent->Start().ok());
    REQUIRE(Eventually([&] { return agent->spool().state().acked >= first_run + 50; }));
    REQUIRE(agent->Drain(std::chrono::seconds(20)));
    agent->Stop();
  }
  CheckCompleteAndEqualToSpool(StoredTake(server.address(), player), dir.file("spool.take"));
}

TEST_CASE("Agent: a calibration request from the client and milestone events reach the simulated player", "[agent][server]") {
  emotion::testing::TempDir dir;
  const std::string db = dir.file("x.db");
  ServerProcess::CreateAdmin(db, "admin", "admin-password-1");
  ServerProcess server(db, dir.path().string());
  const Player player = MakePlayerWithSession(server.address());
  std::vector<std::string> notices;
  std::mutex mu;
  // A quick player, so the test does not wait on human tempo.
  auto agent = MakeAgent(dir.file("spool.take"), server.address(), player.token, &notices, &mu, 0.3);
  REQUIRE(agent->Start().ok());
  REQUIRE(Eventually([&] { return agent->spool().state().acked >= 10; }));

  auto sessions = v1::Sessions::NewStub(Channel(server.address()));
  {
    grpc::ClientContext ctx;
    Authorize(ctx, player.token);
    v1::CalibrationRequest req;
    req.set_session_id(player.session_id);
    req.set_kind(v1::CALIBRATION_KIND_FULL_RESET);
    req.set_countdown_s(1.0f);
    v1::CalibrationResponse resp;
    const grpc::Status st = sessions->RequestCalibration(&ctx, req, &resp);
    INFO(st.error_message());
    REQUIRE(st.ok());
    CHECK(resp.delivered());
  }
  REQUIRE(Eventually([&] { return agent->calibrations_done() == 1; }));
  // The expert reaches milestone 1 and waits; the sim follows and holds it, so the gate opens.
  auto history = v1::History::NewStub(Channel(server.address()));
  REQUIRE(Eventually(
      [&] {
        grpc::ClientContext ctx;
        Authorize(ctx, player.token);
        v1::GetSessionRequest req;
        req.set_session_id(player.session_id);
        v1::Session s;
        return history->GetSession(&ctx, req, &s).ok() && s.milestones_completed() >= 1;
      },
      std::chrono::seconds(30)));
  agent->Stop();
}

int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

TEST_CASE("Spool: recording starts before the server is up and everything is uploaded later", "[spool][server]") {
  emotion::testing::TempDir dir;
  const std::string db = dir.file("x.db");
  ServerProcess::CreateAdmin(db, "admin", "admin-password-1");
  // Make the player and session first, then take the server away before the agent starts.
  Player player;
  int port = 0;
  {
    ServerProcess server(db, dir.path().string(), FreePort());
    port = server.port();
    player = MakePlayerWithSession(server.address());
    server.Stop(SIGTERM);
  }
  const std::string address = "127.0.0.1:" + std::to_string(port);
  std::vector<std::string> notices;
  std::mutex mu;
  auto agent = MakeAgent(dir.file("spool.take"), address, player.token, &notices, &mu);
  REQUIRE(agent->Start().ok());
  REQUIRE(Eventually([&] { return agent->spool().last_sequence() >= 100; }));
  CHECK(agent->spool().state().session_id == 0);
  ServerProcess server(db, dir.path().string(), port);
  REQUIRE(Eventually([&] { return agent->spool().state().acked >= 150; }));
  REQUIRE(agent->Drain(std::chrono::seconds(20)));
  agent->Stop();
  CheckCompleteAndEqualToSpool(StoredTake(address, player), dir.file("spool.take"));
}

}  // namespace
}  // namespace emotion::agent

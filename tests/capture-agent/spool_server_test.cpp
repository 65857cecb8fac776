// The spool against the real session server (the emotion-server program, a real SQLite file):
// the server stopped mid-take and started again, the agent itself restarted, the server not up
// when the agent starts. Each time the stored take must be complete: sequences 1..N, no gap, no
// duplicate, the same poses as the spool.
#include <signal.h>

#include <catch2/catch.hpp>

#include "emotion/v1/sessions.grpc.pb.h"
#include "fresh_server.h"
#include "server_fixture.h"
#include "temp_dir.h"

namespace emotion::agent {
namespace {

namespace v1 = emotion::v1;
using namespace testing;

TEST_CASE("Spool: the server stopped mid-take then started again leaves no gap and no duplicate",
          "[spool][server]") {
  FreshServer fresh;
  emotion::testing::TempDir& dir = fresh.dir;
  const std::string& db = fresh.db;
  std::unique_ptr<ServerProcess>& server = fresh.server;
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
  FreshServer fresh;
  emotion::testing::TempDir& dir = fresh.dir;
  ServerProcess& server = *fresh.server;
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

TEST_CASE(
    "Agent: a calibration request from the client and milestone events reach the simulated player",
    "[agent][server]") {
  FreshServer fresh;
  emotion::testing::TempDir& dir = fresh.dir;
  ServerProcess& server = *fresh.server;
  const Player player = MakePlayerWithSession(server.address());
  std::vector<std::string> notices;
  std::mutex mu;
  // A quick player, so the test does not wait on human tempo.
  auto agent =
      MakeAgent(dir.file("spool.take"), server.address(), player.token, &notices, &mu, 0.3);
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
      std::chrono::seconds(60)));  // a few seconds normally; the sanitizer builds are slower
  agent->Stop();
}

TEST_CASE("Spool: recording starts before the server is up and everything is uploaded later",
          "[spool][server]") {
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

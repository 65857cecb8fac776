// The agent's local pose stream (docs/capture-agent.md, "Local pose stream"): the real agent on
// the simulated player, uploading to the real server, serves its newest frames over gRPC on
// loopback to a caller with its token, at the caller's rate, as the frames the server gets.
#include <catch2/catch.hpp>

#include <algorithm>
#include <limits>
#include <thread>

#include "emotion/client/local_pose.h"
#include "emotion/v1/agent.grpc.pb.h"
#include "fresh_server.h"
#include "local_pose.h"
#include "server_fixture.h"
#include "sim_source.h"

namespace emotion::agent {
namespace {

namespace v1 = emotion::v1;
using namespace testing;
using namespace std::chrono_literals;

struct LocalAgent {
  FreshServer fresh;
  Player player = MakePlayerWithSession(fresh.address());
  std::unique_ptr<Agent> agent;

  explicit LocalAgent(int max_streams = 4) {
    SimOptions sim;
    sim.noise_deg = 0.2;
    auto source = SimSource::Create(sim);
    REQUIRE(source.ok());
    AgentOptions o;
    o.spool_path = fresh.dir.file("spool.take");
    o.upload = FastUploadOptions(fresh.address(), player.token);
    LocalPoseOptions local;
    local.listen = "127.0.0.1:0";
    local.authorize = AuthorizeLogIn([token = player.token]() -> std::optional<std::string> { return token; });
    local.max_streams = max_streams;
    o.local_pose = local;
    auto created = Agent::Create(std::move(o), std::move(*source), SensorMap{});
    REQUIRE(created.ok());
    agent = std::move(created).value();
    REQUIRE(agent->Start().ok());
    REQUIRE(agent->local_pose_port() > 0);
  }
  std::unique_ptr<v1::CaptureAgent::Stub> Stub() const {
    return v1::CaptureAgent::NewStub(Channel("127.0.0.1:" + std::to_string(agent->local_pose_port())));
  }
};

// The bearer a client beside the agent sends: the client's key of the log-in token.
std::string ClientKey(const std::string& token) {
  return client::LocalPoseKeyFor(token, client::LocalPoseKey::kClient);
}

struct PoseReader {
  grpc::ClientContext ctx;
  std::unique_ptr<grpc::ClientReader<v1::PoseUpdate>> reader;
  PoseReader(v1::CaptureAgent::Stub& stub, const std::string& bearer, float rate_hz) {
    if (!bearer.empty()) Authorize(ctx, bearer);
    v1::PoseWatchRequest req;
    req.set_max_rate_hz(rate_hz);
    reader = stub.WatchPose(&ctx, req);
  }
};

TEST_CASE("Local pose: the player's newest frames, as the server gets them, at the caller's rate", "[agent][local]") {
  LocalAgent a;
  // Once the upload is attached, each update names the session.
  REQUIRE(Eventually([&] { return a.agent->spool().state().session_id != 0; }));
  auto stub = a.Stub();
  PoseReader r(*stub, ClientKey(a.player.token), 20);
  // Read for two seconds: the sim records at 100 Hz, the caller asked for 20.
  std::vector<v1::PoseUpdate> updates;
  const auto start = std::chrono::steady_clock::now();
  v1::PoseUpdate u;
  while (std::chrono::steady_clock::now() - start < 2s && r.reader->Read(&u)) updates.push_back(u);
  // The agent proves it holds the log-in too: the client checks this before it draws a frame.
  const auto proof = r.ctx.GetServerInitialMetadata().find(client::kAgentProofHeader);
  REQUIRE(proof != r.ctx.GetServerInitialMetadata().end());
  CHECK(std::string(proof->second.data(), proof->second.size()) ==
        client::LocalPoseKeyFor(a.player.token, client::LocalPoseKey::kAgent));
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.ctx.TryCancel();
  (void)r.reader->Finish();
  REQUIRE(updates.size() >= 10);
  CHECK(static_cast<double>(updates.size()) <= 20 * elapsed + 3);
  // Newer each time, skipping what came between: the newest, not every frame.
  for (std::size_t i = 1; i < updates.size(); ++i) {
    CHECK(updates[i].frame().sequence() > updates[i - 1].frame().sequence());
  }
  CHECK(updates.back().frame().sequence() - updates.front().frame().sequence() > updates.size());
  // The player's session, and the same frames as stored there.
  CHECK(updates.back().session_id() == a.player.session_id);
  const v1::PoseFrame& seen = updates.back().frame();
  REQUIRE(Eventually([&] { return a.agent->spool().state().acked >= seen.sequence(); }));
  const std::vector<v1::TakeFrame> stored = StoredTake(a.fresh.address(), a.player);
  const auto it = std::find_if(stored.begin(), stored.end(),
                               [&](const v1::TakeFrame& f) { return f.frame().sequence() == seen.sequence(); });
  REQUIRE(it != stored.end());
  CHECK(it->frame().sensor_time_s() == Approx(seen.sensor_time_s()));
  REQUIRE(seen.segments_size() == 10);
  for (int s = 0; s < 10; ++s) {
    CHECK(it->frame().segments(s).w() == Approx(seen.segments(s).w()).margin(1e-6));
    CHECK(it->frame().segments(s).z() == Approx(seen.segments(s).z()).margin(1e-6));
  }
}

TEST_CASE("Local pose: every frame at rate 0, and the stream ends when the agent stops", "[agent][local]") {
  // Every frame: a tap the test publishes into, each frame once the one before was read.
  PoseTap tap;
  LocalPoseOptions o;
  o.listen = "127.0.0.1:0";
  o.authorize = AuthorizeLogIn([]() -> std::optional<std::string> { return "t0ken"; });
  auto server = LocalPoseServer::Start(o, tap);
  REQUIRE(server.ok());
  auto stub = v1::CaptureAgent::NewStub(Channel("127.0.0.1:" + std::to_string((*server)->port())));
  {
    PoseReader r(*stub, ClientKey("t0ken"), 0);
    Frame f;
    v1::PoseUpdate u;
    for (std::uint64_t seq = 1; seq <= 50; ++seq) {
      f.time_s = 0.01 * static_cast<double>(seq);
      tap.Publish(seq, f);
      REQUIRE(r.reader->Read(&u));
      CHECK(u.frame().sequence() == seq);
    }
    r.ctx.TryCancel();
    (void)r.reader->Finish();
  }
  // The real agent: stopping it ends the stream with UNAVAILABLE.
  LocalAgent a;
  auto agent_stub = a.Stub();
  PoseReader r(*agent_stub, ClientKey(a.player.token), 0);
  v1::PoseUpdate u;
  REQUIRE(r.reader->Read(&u));
  a.agent->Stop();
  while (r.reader->Read(&u)) {
  }
  const grpc::Status end = r.reader->Finish();
  CHECK(end.error_code() == grpc::StatusCode::UNAVAILABLE);
  CHECK(end.error_message().find("stopped") != std::string::npos);
}

TEST_CASE("Local pose: a caller without the agent's token, with a bad rate, or one stream too many is refused",
          "[agent][local]") {
  LocalAgent a(/*max_streams=*/2);
  auto stub = a.Stub();
  auto ends_with = [](PoseReader& r) {
    v1::PoseUpdate u;
    while (r.reader->Read(&u)) {
    }
    return r.reader->Finish();
  };
  {
    PoseReader none(*stub, "", 30);
    const grpc::Status s = ends_with(none);
    CHECK(s.error_code() == grpc::StatusCode::UNAUTHENTICATED);
    CHECK(s.error_message().find("token") != std::string::npos);
  }
  {
    std::string wrong = a.player.token;
    wrong.back() = wrong.back() == 'a' ? 'b' : 'a';
    PoseReader other(*stub, ClientKey(wrong), 30);
    CHECK(ends_with(other).error_code() == grpc::StatusCode::UNAUTHENTICATED);
  }
  {
    // The log-in token itself is not the key: a client never sends it to a loopback port.
    PoseReader raw(*stub, a.player.token, 30);
    CHECK(ends_with(raw).error_code() == grpc::StatusCode::UNAUTHENTICATED);
  }
  for (float rate : {-1.0f, 0.5f, 5000.0f, std::numeric_limits<float>::quiet_NaN()}) {
    PoseReader bad(*stub, ClientKey(a.player.token), rate);
    const grpc::Status s = ends_with(bad);
    CHECK(s.error_code() == grpc::StatusCode::INVALID_ARGUMENT);
    CHECK(s.error_message().find("max_rate_hz") != std::string::npos);
  }
  PoseReader first(*stub, ClientKey(a.player.token), 30), second(*stub, ClientKey(a.player.token), 30);
  v1::PoseUpdate u;
  REQUIRE(first.reader->Read(&u));
  REQUIRE(second.reader->Read(&u));
  PoseReader third(*stub, ClientKey(a.player.token), 30);
  const grpc::Status s = ends_with(third);
  CHECK(s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED);
  // One goes away: there is room again.
  first.ctx.TryCancel();
  (void)ends_with(first);
  REQUIRE(Eventually([&] {
    PoseReader again(*stub, ClientKey(a.player.token), 30);
    v1::PoseUpdate got;
    const bool ok = again.reader->Read(&got);
    again.ctx.TryCancel();
    (void)ends_with(again);
    return ok;
  }, std::chrono::seconds(5)));
  second.ctx.TryCancel();
  (void)ends_with(second);
}

TEST_CASE("Local pose: it listens on loopback only, and says when the port is taken", "[agent][local]") {
  PoseTap tap;
  for (const char* address : {"0.0.0.0:0", "192.168.1.5:50052", "example.org:50052", "127.0.0.1", "127.0.0.1:99999"}) {
    LocalPoseOptions o;
    o.listen = address;
    auto s = LocalPoseServer::Start(o, tap);
    INFO(address);
    REQUIRE_FALSE(s.ok());
    CHECK(s.status().message().find(address) != std::string::npos);
  }
  LocalPoseOptions o;
  o.listen = "127.0.0.1:0";
  auto first = LocalPoseServer::Start(o, tap);
  REQUIRE(first.ok());
  o.listen = "127.0.0.1:" + std::to_string((*first)->port());
  auto second = LocalPoseServer::Start(o, tap);
  REQUIRE_FALSE(second.ok());
  CHECK(second.status().message().find("cannot listen") != std::string::npos);
}

}  // namespace
}  // namespace emotion::agent

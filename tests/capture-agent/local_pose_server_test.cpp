// The agent's local pose stream (docs/capture-agent.md, "Local pose stream"): the real agent on
// the simulated player, uploading to the real server, serves its newest frames over gRPC on
// loopback to a caller with its token, at the caller's rate, as the frames the server gets.
#include <algorithm>
#include <catch2/catch.hpp>
#include <limits>
#include <set>
#include <thread>

#include "capture-agent/local/local_pose.h"
#include "capture-agent/sources/sim/sim_source.h"
#include "emotion/client/local_pose.h"
#include "emotion/v1/agent.grpc.pb.h"
#include "fresh_server.h"
#include "server_fixture.h"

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
    local.token = [token = player.token]() -> std::optional<std::string> { return token; };
    local.max_streams = max_streams;
    o.local_pose = local;
    auto created = Agent::Create(std::move(o), std::move(*source), SensorMap{});
    REQUIRE(created.ok());
    agent = std::move(created).value();
    REQUIRE(agent->Start().ok());
    REQUIRE(agent->local_pose_port() > 0);
  }
  std::unique_ptr<v1::CaptureAgent::Stub> Stub() const {
    return v1::CaptureAgent::NewStub(
        Channel("127.0.0.1:" + std::to_string(agent->local_pose_port())));
  }
};

// What a client beside the agent sends with a call: its proof of `token` as its bearer, over the
// agent's nonce and its own.
struct Call {
  std::string bearer, agent_nonce, client_nonce;
};

// A fresh challenge from the agent, answered for `token` as the client does.
Call Answered(v1::CaptureAgent::Stub& stub, const std::string& token) {
  grpc::ClientContext ctx;
  v1::PoseChallenge challenge;
  REQUIRE(stub.Challenge(&ctx, v1::PoseChallengeRequest(), &challenge).ok());
  REQUIRE(client::IsLocalPoseNonce(challenge.agent_nonce()));
  Call call{"", challenge.agent_nonce(), client::NewLocalPoseNonce()};
  call.bearer = client::LocalPoseProof(token, client::LocalPoseKey::kClient, call.agent_nonce,
                                       call.client_nonce);
  return call;
}

struct PoseReader {
  grpc::ClientContext ctx;
  std::unique_ptr<grpc::ClientReader<v1::PoseUpdate>> reader;
  PoseReader(v1::CaptureAgent::Stub& stub, const Call& call, float rate_hz) {
    if (!call.bearer.empty()) Authorize(ctx, call.bearer);
    v1::PoseWatchRequest req;
    req.set_max_rate_hz(rate_hz);
    req.set_agent_nonce(call.agent_nonce);
    req.set_client_nonce(call.client_nonce);
    reader = stub.WatchPose(&ctx, req);
  }
};

// A local pose server on a tap the test publishes into, with the log-in `token` gives.
struct TapServer {
  PoseTap tap;
  std::unique_ptr<LocalPoseServer> server;
  std::unique_ptr<v1::CaptureAgent::Stub> stub;
  explicit TapServer(std::function<std::optional<std::string>()> token) {
    LocalPoseOptions o;
    o.listen = "127.0.0.1:0";
    o.token = std::move(token);
    auto started = LocalPoseServer::Start(o, tap);
    REQUIRE(started.ok());
    server = std::move(*started);
    stub = v1::CaptureAgent::NewStub(Channel("127.0.0.1:" + std::to_string(server->port())));
  }
};

grpc::Status EndOf(PoseReader& r) {
  v1::PoseUpdate u;
  while (r.reader->Read(&u)) {
  }
  return r.reader->Finish();
}

TEST_CASE("Local pose: the player's newest frames, as the server gets them, at the caller's rate",
          "[agent][local]") {
  LocalAgent a;
  // Once the upload is attached, each update names the session.
  REQUIRE(Eventually([&] { return a.agent->spool().state().session_id != 0; }));
  auto stub = a.Stub();
  const Call call = Answered(*stub, a.player.token);
  PoseReader r(*stub, call, 20);
  // Read for two seconds: the sim records at 100 Hz, the caller asked for 20.
  std::vector<v1::PoseUpdate> updates;
  const auto start = std::chrono::steady_clock::now();
  v1::PoseUpdate u;
  while (std::chrono::steady_clock::now() - start < 2s && r.reader->Read(&u)) updates.push_back(u);
  // The agent proves it holds the log-in too, over this call's nonces: the client checks this
  // before it draws a frame.
  const auto proof = r.ctx.GetServerInitialMetadata().find(client::kAgentProofHeader);
  REQUIRE(proof != r.ctx.GetServerInitialMetadata().end());
  CHECK(std::string(proof->second.data(), proof->second.size()) ==
        client::LocalPoseProof(a.player.token, client::LocalPoseKey::kAgent, call.agent_nonce,
                               call.client_nonce));
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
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
  const auto it = std::find_if(stored.begin(), stored.end(), [&](const v1::TakeFrame& f) {
    return f.frame().sequence() == seen.sequence();
  });
  REQUIRE(it != stored.end());
  CHECK(it->frame().sensor_time_s() == Approx(seen.sensor_time_s()));
  REQUIRE(seen.segments_size() == 10);
  for (int s = 0; s < 10; ++s) {
    CHECK(it->frame().segments(s).w() == Approx(seen.segments(s).w()).margin(1e-6));
    CHECK(it->frame().segments(s).z() == Approx(seen.segments(s).z()).margin(1e-6));
  }
}

TEST_CASE("Local pose: every frame at rate 0, and the stream ends when the agent stops",
          "[agent][local]") {
  // Every frame: a tap the test publishes into, each frame once the one before was read.
  TapServer t([]() -> std::optional<std::string> { return "t0ken"; });
  PoseTap& tap = t.tap;
  auto& stub = t.stub;
  {
    PoseReader r(*stub, Answered(*stub, "t0ken"), 0);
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
  PoseReader r(*agent_stub, Answered(*agent_stub, a.player.token), 0);
  v1::PoseUpdate u;
  REQUIRE(r.reader->Read(&u));
  a.agent->Stop();
  while (r.reader->Read(&u)) {
  }
  const grpc::Status end = r.reader->Finish();
  CHECK(end.error_code() == grpc::StatusCode::UNAVAILABLE);
  CHECK(end.error_message().find("stopped") != std::string::npos);
}

TEST_CASE(
    "Local pose: a caller without the agent's token, with a bad rate, or one stream too many is "
    "refused",
    "[agent][local]") {
  LocalAgent a(/*max_streams=*/2);
  auto stub = a.Stub();
  auto ends_with = [](PoseReader& r) { return EndOf(r); };
  {
    PoseReader none(*stub, Call{"", "", ""}, 30);
    const grpc::Status s = ends_with(none);
    CHECK(s.error_code() == grpc::StatusCode::UNAUTHENTICATED);
    CHECK(s.error_message().find("proof") != std::string::npos);
  }
  {
    std::string wrong = a.player.token;
    wrong.back() = wrong.back() == 'a' ? 'b' : 'a';
    PoseReader other(*stub, Answered(*stub, wrong), 30);
    CHECK(ends_with(other).error_code() == grpc::StatusCode::UNAUTHENTICATED);
  }
  {
    // Neither the log-in token itself nor a key that holds for every call: a client never sends
    // the token to a loopback port, and an overheard key must open nothing later.
    for (const std::string& bearer :
         {a.player.token, client::LocalPoseKeyFor(a.player.token, client::LocalPoseKey::kClient)}) {
      Call call = Answered(*stub, a.player.token);
      call.bearer = bearer;
      PoseReader raw(*stub, call, 30);
      CHECK(ends_with(raw).error_code() == grpc::StatusCode::UNAUTHENTICATED);
    }
  }
  for (float rate : {-1.0f, 0.5f, 5000.0f, std::numeric_limits<float>::quiet_NaN()}) {
    PoseReader bad(*stub, Answered(*stub, a.player.token), rate);
    const grpc::Status s = ends_with(bad);
    CHECK(s.error_code() == grpc::StatusCode::INVALID_ARGUMENT);
    CHECK(s.error_message().find("max_rate_hz") != std::string::npos);
  }
  PoseReader first(*stub, Answered(*stub, a.player.token), 30),
      second(*stub, Answered(*stub, a.player.token), 30);
  v1::PoseUpdate u;
  REQUIRE(first.reader->Read(&u));
  REQUIRE(second.reader->Read(&u));
  PoseReader third(*stub, Answered(*stub, a.player.token), 30);
  const grpc::Status s = ends_with(third);
  CHECK(s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED);
  // One goes away: there is room again.
  first.ctx.TryCancel();
  (void)ends_with(first);
  REQUIRE(Eventually(
      [&] {
        PoseReader again(*stub, Answered(*stub, a.player.token), 30);
        v1::PoseUpdate got;
        const bool ok = again.reader->Read(&got);
        again.ctx.TryCancel();
        (void)ends_with(again);
        return ok;
      },
      std::chrono::seconds(5)));
  second.ctx.TryCancel();
  (void)ends_with(second);
}

TEST_CASE(
    "Local pose: a call overheard and sent again, or with a nonce the agent never gave, is refused",
    "[agent][local]") {
  LocalAgent a;
  auto stub = a.Stub();
  auto ends_with = [](PoseReader& r) { return EndOf(r); };
  // A call overheard whole (bearer and nonces) and sent again: the agent's nonce is used up.
  const Call heard = Answered(*stub, a.player.token);
  {
    PoseReader first(*stub, heard, 30);
    v1::PoseUpdate u;
    REQUIRE(first.reader->Read(&u));
    first.ctx.TryCancel();
    (void)ends_with(first);
  }
  PoseReader replayed(*stub, heard, 30);
  CHECK(ends_with(replayed).error_code() == grpc::StatusCode::UNAUTHENTICATED);
  // A nonce the agent never gave, with a proof made for it, is no better.
  Call made_up = heard;
  made_up.agent_nonce = client::NewLocalPoseNonce();
  made_up.bearer = client::LocalPoseProof(a.player.token, client::LocalPoseKey::kClient,
                                          made_up.agent_nonce, made_up.client_nonce);
  PoseReader invented(*stub, made_up, 30);
  CHECK(ends_with(invented).error_code() == grpc::StatusCode::UNAUTHENTICATED);
}

TEST_CASE("Local pose: a logout ends the open streams within a second or two", "[agent][local]") {
  Mutex mu;
  std::optional<std::string> token = "t0ken";
  TapServer t([&]() -> std::optional<std::string> {
    MutexLock lock(mu);
    return token;
  });
  PoseTap& tap = t.tap;
  auto& stub = t.stub;
  PoseReader r(*stub, Answered(*stub, "t0ken"), 0);
  Frame f;
  std::uint64_t seq = 0;
  v1::PoseUpdate u;
  tap.Publish(++seq, f);
  REQUIRE(r.reader->Read(&u));
  const auto at = std::chrono::steady_clock::now();
  {
    MutexLock lock(mu);
    token.reset();  // the token file is gone: `emotionctl logout`
  }
  // Frames keep coming; the stream must end anyway.
  std::thread feed([&] {
    for (int i = 0; i < 300 && !tap.closed(); ++i) {
      tap.Publish(++seq, f);
      std::this_thread::sleep_for(10ms);
    }
  });
  const grpc::Status end = EndOf(r);
  const double after_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - at).count();
  tap.Close();
  feed.join();
  CHECK(end.error_code() == grpc::StatusCode::UNAUTHENTICATED);
  CHECK(end.error_message().find("log-in") != std::string::npos);
  CHECK(after_s < 2.5);
  // And no new one opens with that log-in.
  PoseReader after(*stub, Answered(*stub, "t0ken"), 0);
  CHECK(EndOf(after).error_code() == grpc::StatusCode::UNAUTHENTICATED);
}

TEST_CASE("Local pose: challenges are bounded, and each is taken once", "[agent][local]") {
  TapServer t([]() -> std::optional<std::string> { return "t0ken"; });
  auto& stub = t.stub;
  std::set<std::string> nonces;
  grpc::Status last;
  for (int i = 0; i < 65; ++i) {
    grpc::ClientContext ctx;
    v1::PoseChallenge c;
    last = stub->Challenge(&ctx, v1::PoseChallengeRequest(), &c);
    if (last.ok()) nonces.insert(c.agent_nonce());
  }
  CHECK(nonces.size() == 64);  // all different
  CHECK(last.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED);
  // Using one (even in a refused call) makes room for another.
  Call call{"not a proof", *nonces.begin(), client::NewLocalPoseNonce()};
  PoseReader refused(*stub, call, 30);
  CHECK(EndOf(refused).error_code() == grpc::StatusCode::UNAUTHENTICATED);
  grpc::ClientContext ctx;
  v1::PoseChallenge c;
  CHECK(stub->Challenge(&ctx, v1::PoseChallengeRequest(), &c).ok());
}

TEST_CASE("Local pose: it listens on loopback only, and says when the port is taken",
          "[agent][local]") {
  PoseTap tap;
  for (const char* address :
       {"0.0.0.0:0", "192.168.1.5:50052", "example.org:50052", "127.0.0.1", "127.0.0.1:99999"}) {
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

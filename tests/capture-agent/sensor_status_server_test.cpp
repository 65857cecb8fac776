// The link to each SlimeVR tracker, end to end (issue 14): the agent pings the tracker, and the
// round trip and the share of pings lost reach a watcher of the session through the real server
// (the emotion-server program), in the sensor status the client shows.
#include <catch2/catch.hpp>

#include "capture-agent/sources/slimevr/slimevr_source.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "fake_slimevr_tracker.h"
#include "fresh_server.h"
#include "server_fixture.h"

namespace emotion::agent {
namespace {

namespace v1 = emotion::v1;
using namespace testing;

TEST_CASE("Agent: each tracker's latency and packet loss reach the session's watchers",
          "[agent][server][slimevr]") {
  FreshServer fresh;
  const Player player = MakePlayerWithSession(fresh.address());
  SlimeVrOptions so;
  so.address = "127.0.0.1";
  so.port = 0;
  so.ping_ms = 20;
  so.heartbeat_ms = 50;
  so.timeout_ms = 300;
  auto source = std::make_unique<SlimeVrSource>(so);
  SlimeVrSource& slimevr = *source;
  AgentOptions o;
  o.spool_path = fresh.dir.file("spool.take");
  o.upload = FastUploadOptions(fresh.address(), player.token);
  auto agent = Agent::Create(std::move(o), std::move(source), SensorMap{});
  REQUIRE(agent.ok());
  REQUIRE((*agent)->Start().ok());

  // Two boards: one answers every ping, one every fourth.
  FakeTracker good(slimevr.bound_port(), 1);
  FakeTracker poor(slimevr.bound_port(), 2, Mac::kNone);
  REQUIRE(good.Handshake());
  REQUIRE(poor.Handshake());
  good.Send(good.RotationPacket(0, 0, good.next_number()));
  poor.Send(poor.RotationPacket(0, 10, poor.next_number()));
  PingAnswerer every(good, [](int) { return true; });
  PingAnswerer some(poor, [](int n) { return n % 4 == 0; });

  auto watch = v1::Sessions::NewStub(Channel(fresh.address()));
  grpc::ClientContext ctx;
  Authorize(ctx, player.token);
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  v1::WatchRequest req;
  req.set_session_id(player.session_id);
  auto events = watch->Watch(&ctx, req);
  // Reports come once a second; the loss settles once a window of pings has (the lost after the
  // 300 ms time-out).
  std::optional<v1::SensorStatus> seen_good, seen_poor;
  v1::WatchEvent e;
  while ((!seen_good || !seen_poor) && events->Read(&e)) {
    if (!e.has_sensors()) continue;
    for (const v1::SensorStatus& s : e.sensors().sensors()) {
      if (s.sensor() == good.key(0) && s.latency_ms() > 0) seen_good = s;
      if (s.sensor() == poor.key(0) && s.packet_loss() > 0.6) seen_poor = s;
    }
  }
  ctx.TryCancel();
  (*agent)->Stop();
  REQUIRE(seen_good);
  REQUIRE(seen_poor);
  CHECK(seen_good->latency_ms() < 200);  // loopback
  CHECK(seen_good->packet_loss() == 0);
  CHECK(seen_poor->sensor() == "slimevr:" + poor.address() + "/0");
  CHECK(seen_poor->packet_loss() <= 0.85f);  // three in four lost, give or take the window's edge
  CHECK(seen_poor->latency_ms() > 0);
}

}  // namespace
}  // namespace emotion::agent

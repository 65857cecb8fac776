// Watchers are independent: a slow one loses frames (and is told how many) but never the
// session's state changes, and neither the agent nor a fast watcher is held up by it.
#include <catch2/catch.hpp>
#include <thread>

#include "server_fixture.h"
#include "test_agent.h"
#include "test_watcher.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;

TEST_CASE("watchers: a slow watcher loses frames but not events and slows nobody") {
  TestServer server([](server::ServerOptions& o) { o.hub.watcher_frame_capacity = 64; });
  server.CreateAccount("pat", v1::ROLE_PLAYER);
  const std::string token = server.Login("pat");
  v1::StartSessionRequest start;
  start.set_routine_id("sun-salutation");
  start.set_mode(v1::SESSION_MODE_CALIBRATE);
  v1::Session session;
  auto ctx = Ctx(token);
  REQUIRE(server.sessions()->StartSession(ctx.get(), start, &session).ok());

  auto stub = server.sessions();
  // The slow one has its own connection with a small receive window, as over a slow network,
  // so gRPC does not buffer megabytes for it.
  grpc::ChannelArguments slow_args;
  slow_args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  slow_args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 16 * 1024);
  auto slow_stub = v1::Sessions::NewStub(grpc::CreateCustomChannel(
      "127.0.0.1:" + std::to_string(server.port()), grpc::InsecureChannelCredentials(), slow_args));
  // The slow one takes 5 ms over every event: a client on a bad network.
  TestWatcher slow(*slow_stub, token, session.id(),
                   [](const v1::WatchEvent&) { std::this_thread::sleep_for(5ms); });
  TestWatcher fast(*stub, token, session.id());
  REQUIRE(slow.WaitForEvents(1, 10s));
  REQUIRE(fast.WaitForEvents(1, 10s));

  constexpr std::uint64_t kFrames = 3000;
  TestAgent agent(*stub, token, session.id());
  REQUIRE(agent.ready());
  const auto begin = std::chrono::steady_clock::now();
  for (std::uint64_t seq = 1; seq <= kFrames; ++seq) {
    REQUIRE(agent.Send(IdentityFrame(seq, 0.01 * static_cast<double>(seq))));
    if (seq % 50 == 0) REQUIRE(agent.WaitForAck(seq, 10s));
  }
  // The slow watcher would need 15 s for every frame; the agent is done long before.
  CHECK(std::chrono::steady_clock::now() - begin < 10s);
  auto saw_all = [&](const std::vector<v1::WatchEvent>& events) {
    return std::count_if(events.begin(), events.end(), [](const auto& e) {
             return e.has_player();
           }) == static_cast<long>(kFrames);
  };
  REQUIRE(fast.WaitFor(saw_all, 10s));
  CHECK(fast.events().back().frames_dropped() == 0);

  v1::EndSessionRequest end;
  end.set_session_id(session.id());
  ctx = Ctx(token);
  REQUIRE(stub->EndSession(ctx.get(), end, &session).ok());
  REQUIRE(agent.Finish().ok() == false);  // the session was ended under it
  // It still gets the end: what gRPC had buffered for it, its last frames, then the state.
  REQUIRE(slow.WaitForEnd(30s).ok());
  const auto events = slow.events();
  const auto players =
      std::count_if(events.begin(), events.end(), [](const auto& e) { return e.has_player(); });
  CHECK(players < static_cast<long>(kFrames));
  CHECK(events.back().frames_dropped() + static_cast<std::uint64_t>(players) == kFrames);
  CHECK(events.back().has_session());
  CHECK(events.back().session().state() == v1::SESSION_STATE_ENDED);
}

}  // namespace
}  // namespace emotion::testing

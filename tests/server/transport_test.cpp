// The server's HTTP/2 limits (issue 13; docs/server.md, "Limits"): connections that age out, a
// cap on concurrent streams per connection, and a ping policy the clients' keepalives
// (emotion/v1/channel.h) must match. And the call's bearer token as both ends of the wire read it
// (emotion/v1/metadata.h).
#include <catch2/catch.hpp>
#include <future>
#include <map>
#include <memory>

#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/channel.h"
#include "emotion/v1/metadata.h"
#include "server_fixture.h"
#include "test_watcher.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;

std::shared_ptr<grpc::Channel> Channel(const TestServer& server,
                                       std::chrono::milliseconds keepalive = 30000ms) {
  v1::ChannelOptions options;
  options.server = "127.0.0.1:" + std::to_string(server.port());
  options.keepalive_time = keepalive;
  options.keepalive_timeout = 2000ms;
  return v1::OpenChannel(options);
}

bool WhoAmI(grpc::Channel& channel, const std::string& token) {
  auto stub = v1::Accounts::NewStub(std::shared_ptr<grpc::Channel>(&channel, [](auto*) {}));
  grpc::ClientContext ctx;
  v1::Authorize(ctx, token);
  ctx.set_deadline(std::chrono::system_clock::now() + 5s);
  v1::Account out;
  return stub->WhoAmI(&ctx, v1::WhoAmIRequest(), &out).ok();
}

struct Player {
  explicit Player(const std::function<void(server::ServerOptions&)>& tweak) : server(tweak) {
    server.CreateAccount("pat", v1::ROLE_PLAYER);
    token = server.Login("pat");
    session = server.StartSession(token, v1::SESSION_MODE_LIVE).id();
  }
  TestServer server;
  std::string token;
  std::int64_t session = 0;
};

}  // namespace

TEST_CASE("transport: a connection past its age is closed, its streams after the grace time") {
  Player p([](server::ServerOptions& o) {
    o.transport.max_connection_age = 1000ms;
    o.transport.max_connection_age_grace = 1000ms;
  });
  auto channel = Channel(p.server);
  auto stub = v1::Sessions::NewStub(channel);
  TestWatcher watcher(*stub, p.token, p.session);  // quiet: no agent sends anything
  REQUIRE(watcher.WaitForEvents(1, 5s));
  const grpc::Status ended = watcher.WaitForEnd(10s);
  CHECK(ended.error_code() == grpc::StatusCode::UNAVAILABLE);
  // The channel connects again by itself.
  CHECK(WhoAmI(*channel, p.token));
}

TEST_CASE("transport: more streams than a connection may carry wait for their turn") {
  Player p([](server::ServerOptions& o) { o.transport.max_concurrent_streams = 2; });
  auto channel = Channel(p.server);
  auto stub = v1::Sessions::NewStub(channel);
  TestWatcher one(*stub, p.token, p.session);
  TestWatcher two(*stub, p.token, p.session);
  REQUIRE(one.WaitForEvents(1, 5s));
  REQUIRE(two.WaitForEvents(1, 5s));
  // A synchronous Watch returns once its stream is open: a third one waits, queued by HTTP/2
  // rather than refused, until a stream ends.
  auto three = std::async(std::launch::async,
                          [&] { return std::make_unique<TestWatcher>(*stub, p.token, p.session); });
  CHECK(three.wait_for(1s) == std::future_status::timeout);
  one.Cancel();
  REQUIRE(three.wait_for(5s) == std::future_status::ready);
  CHECK(three.get()->WaitForEvents(1, 5s));
}

TEST_CASE("transport: a quiet stream with our keepalive stays open on a strict server") {
  // The server tolerates pings every 400 ms at most; the client pings a quiet connection every
  // 500 ms (ChannelOptions sets gRPC's own floor between pings to the keepalive time).
  Player p([](server::ServerOptions& o) { o.transport.min_ping_interval = 400ms; });
  auto channel = Channel(p.server, 500ms);
  auto stub = v1::Sessions::NewStub(channel);
  TestWatcher watcher(*stub, p.token, p.session);
  REQUIRE(watcher.WaitForEvents(1, 5s));
  CHECK(watcher.WaitForEnd(4s).error_code() == grpc::StatusCode::DEADLINE_EXCEEDED);  // still open
  CHECK(WhoAmI(*channel, p.token));
}

TEST_CASE("transport: the defaults agree with each other") {
  // Clients ping well above the server's minimum...
  CHECK(v1::ChannelOptions{}.keepalive_time >= 2 * server::TransportOptions{}.min_ping_interval);
  // ...and the longest session (its frame limit at 100 Hz) fits in an aged connection's grace.
  const auto longest =
      std::chrono::milliseconds(server::SessionHub::Options{}.max_session_frames * 10);
  CHECK(server::TransportOptions{}.max_connection_age_grace >= longest);
}

TEST_CASE(
    "wire: the bearer token of a call: missing, malformed, too long, or as Authorize sends it") {
  using Metadata = std::multimap<grpc::string_ref, grpc::string_ref>;
  const auto token_of = [](const std::string& value) {
    const Metadata metadata{{v1::kAuthorizationMetadata, value}};
    return v1::BearerToken(metadata);
  };
  CHECK(v1::BearerToken(Metadata{}).status().code() == ErrorCode::kNotFound);
  CHECK(v1::BearerToken(Metadata{{"emotion-forwarded", "1"}}).status().code() ==
        ErrorCode::kNotFound);
  CHECK(token_of("Basic abc").status().code() == ErrorCode::kInvalidArgument);
  CHECK(token_of("Bearer ").status().code() == ErrorCode::kInvalidArgument);
  CHECK(token_of("bearer abc").status().code() == ErrorCode::kInvalidArgument);
  REQUIRE(token_of("Bearer abc").ok());
  CHECK(*token_of("Bearer abc") == "abc");
  const std::string longest = "Bearer " + std::string(v1::kMaxBearerTokenBytes - 7, 'x');
  CHECK(token_of(longest).ok());
  const Result<std::string> too_long = token_of(longest + "x");
  CHECK(too_long.status().code() == ErrorCode::kInvalidArgument);
  CHECK_THAT(too_long.status().message(), Catch::Contains("longer than 4096 bytes"));

  // What a client sends with Authorize is what the real server reads: a valid token signs in, a
  // token too long is refused before the accounts are asked, with the reason.
  TestServer server;
  server.CreateAccount("pat", v1::ROLE_PLAYER);
  auto channel = Channel(server);
  CHECK(WhoAmI(*channel, server.Login("pat")));
  auto stub = v1::Accounts::NewStub(channel);
  grpc::ClientContext ctx;
  v1::Authorize(ctx, std::string(v1::kMaxBearerTokenBytes, 'x'));
  v1::Account out;
  const grpc::Status refused = stub->WhoAmI(&ctx, v1::WhoAmIRequest(), &out);
  CHECK(refused.error_code() == grpc::StatusCode::UNAUTHENTICATED);
  CHECK_THAT(refused.error_message(), Catch::Contains("longer than 4096 bytes"));
}

}  // namespace emotion::testing

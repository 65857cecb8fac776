// Plain text only on loopback (docs/server.md, "Security"): whether a listen address keeps to
// this machine is decided by what its host resolves to, not by how it is spelt.
#include "emotion/v1/listen_address.h"

#include <catch2/catch.hpp>

#include "server/server.h"
#include "server_fixture.h"

namespace emotion::testing {
namespace {

TEST_CASE("listen: loopback is what the host resolves to, not its spelling") {
  using v1::ListensOnLoopbackOnly;
  CHECK(ListensOnLoopbackOnly("127.0.0.1:50051"));
  CHECK(ListensOnLoopbackOnly("127.8.9.10:0"));
  CHECK(ListensOnLoopbackOnly("[::1]:8080"));
  CHECK(ListensOnLoopbackOnly("[::ffff:127.0.0.1]:8080"));
  CHECK(ListensOnLoopbackOnly("localhost:8080"));
  // Starts with "127." but is a name, and one that resolves nowhere (RFC 6761's .invalid).
  CHECK_FALSE(ListensOnLoopbackOnly("127.0.0.1.example.invalid:80"));
  CHECK_FALSE(ListensOnLoopbackOnly("0.0.0.0:80"));
  CHECK_FALSE(ListensOnLoopbackOnly("[::]:80"));
  CHECK_FALSE(ListensOnLoopbackOnly("10.1.2.3:80"));
  CHECK_FALSE(ListensOnLoopbackOnly(":80"));
  CHECK_FALSE(ListensOnLoopbackOnly("127.0.0.1"));  // no port: no host either
  CHECK(v1::HostOfListen("[::1]:80") == "::1");

  // The server refuses such a name without TLS, and takes a loopback one.
  server::ServerOptions o;
  o.listen = "127.0.0.1.example.invalid:0";
  TempDir dir;
  o.db_path = dir.file("emotion.db");
  o.accounts.password_limits = server::PasswordLimits::Minimum();
  auto refused = server::Server::Start(o);
  REQUIRE_FALSE(refused.ok());
  CHECK_THAT(refused.status().message(),
             Catch::Contains("refusing to listen on 127.0.0.1.example.invalid:0 without TLS"));
  o.listen = "localhost:0";
  auto started = server::Server::Start(o);
  REQUIRE(started.status().message() == "");
  (*started)->Shutdown();
}

}  // namespace
}  // namespace emotion::testing

// The clients' library (client/lib): where the server is and who the caller is, from the
// command line and the log-in file, with errors that name what was wrong.
#include "emotion/client/connection.h"

#include <catch2/catch.hpp>
#include <cstdlib>
#include <fstream>

#include "emotion/client/token_file.h"
#include "temp_dir.h"

namespace emotion::client {
namespace {

using emotion::testing::TempDir;

TEST_CASE(
    "connection: the log-in file gives server and token, the command line overrides the server") {
  TempDir dir;
  const std::string file = dir.file("token");
  REQUIRE(WriteTokenFile(file, {"clinic.example:7000", "abc123"}).ok());
  ConnectOptions o;
  o.token_file = file;
  Result<Connection> c = Connect(o);
  REQUIRE(c.ok());
  CHECK(c->server == "clinic.example:7000");
  CHECK(c->token == "abc123");
  CHECK(c->token_file == file);
  CHECK(c->channel != nullptr);
  o.server = "127.0.0.1:9";
  c = Connect(o);
  REQUIRE(c.ok());
  CHECK(c->server == "127.0.0.1:9");
  CHECK(c->token == "abc123");
  // Logging in reads no file: the token is empty, the server the default.
  o.server.clear();
  o.read_token = false;
  c = Connect(o);
  REQUIRE(c.ok());
  CHECK(c->token.empty());
  CHECK(c->server == kDefaultServer);
}

TEST_CASE(
    "connection: a named log-in file must be there and every file must read, the default may be "
    "missing") {
  TempDir dir;
  ConnectOptions o;
  o.token_file = dir.file("missing");
  Result<Connection> c = Connect(o);
  REQUIRE_FALSE(c.ok());
  CHECK(c.status().message().find("--token-file") != std::string::npos);
  CHECK(c.status().message().find(dir.file("missing")) != std::string::npos);

  std::ofstream(dir.file("bad")) << "only a server\n";
  o.token_file = dir.file("bad");
  c = Connect(o);
  REQUIRE_FALSE(c.ok());
  CHECK(c.status().message().find(dir.file("bad")) != std::string::npos);

  // No file at the default place: not logged in, not an error.
  setenv("XDG_CONFIG_HOME", dir.file("empty-config").c_str(), 1);
  o.token_file.clear();
  c = Connect(o);
  REQUIRE(c.ok());
  CHECK(c->token.empty());
  CHECK(c->token_file == dir.file("empty-config") + "/emotion/token");
}

TEST_CASE("connection: a CA file that is missing, too big or not PEM is refused, naming --ca") {
  TempDir dir;
  ConnectOptions o;
  o.read_token = false;
  o.ca_file = dir.file("nope.crt");
  Result<Connection> c = Connect(o);
  REQUIRE_FALSE(c.ok());
  CHECK(c.status().message().find("--ca") != std::string::npos);
  std::ofstream(dir.file("text.crt")) << "not a certificate\n";
  o.ca_file = dir.file("text.crt");
  c = Connect(o);
  REQUIRE_FALSE(c.ok());
  CHECK(c.status().message().find("no PEM certificate") != std::string::npos);
  {
    std::ofstream big(dir.file("big.crt"));
    big << "-----BEGIN CERTIFICATE-----\n" << std::string(1 << 20, 'A');
  }
  o.ca_file = dir.file("big.crt");
  c = Connect(o);
  REQUIRE_FALSE(c.ok());
  CHECK(c.status().message().find("larger than 1 MiB") != std::string::npos);
}

}  // namespace
}  // namespace emotion::client

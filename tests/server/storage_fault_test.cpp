// Storage that really fails (issue 13), not a trigger that refuses: a database at its size cap
// (SQLITE_FULL), a filesystem that fills up, a database that cannot be written at all. Storage
// errors are errors, never aborts: the server keeps serving reads, refuses new frames with
// UNAVAILABLE (the agent keeps them in its spool and sends them again), carries on by itself once
// there is room, and loses nothing it acked. Tagged [sqlite]: the size cap and the filesystem are
// the server's own only with SQLite; with PostgreSQL the disk is the database server's, and
// postgres_test.cpp makes its connections fail instead.
#include <sys/stat.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <thread>

#include "server_fixture.h"
#include "small_filesystem.h"
#include "test_agent.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;

// A player with a live session, on a server whose options `tweak` sets; few frames wait in memory
// while storage fails, so a refusal comes soon.
struct Streaming {
  explicit Streaming(const std::function<void(server::ServerOptions&)>& tweak = {})
      : server([&](server::ServerOptions& o) {
          o.max_unstored_frames = 100;
          o.commit_interval = std::chrono::milliseconds(5);
          if (tweak) tweak(o);
        }) {
    server.CreateAccount("pat", v1::ROLE_PLAYER);
    token = server.Login("pat");
    session = server.StartSession(token, v1::SESSION_MODE_LIVE).id();
  }
  TestServer server;
  std::string token;
  std::int64_t session = 0;
};

// Sends frames from `first` on until the server ends the stream or `last` is sent; returns the
// status the stream ended with (OK when it did not end).
// Every 50 frames it waits (up to a second) for those before them to be acked, as an agent's
// spool would fill while storage holds up, so only failing storage fills the server's memory.
grpc::Status SendUntilRefused(TestAgent& agent, std::uint64_t first, std::uint64_t last) {
  for (std::uint64_t seq = first; seq <= last; ++seq) {
    if (!agent.Send(IdentityFrame(seq, 0.01 * static_cast<double>(seq))))
      return agent.WaitForEnd(10s);
    if (seq % 50 == 0 && seq - first >= 50) agent.WaitForAck(seq - 50, 1s);
  }
  return grpc::Status::OK;
}

// The stored frames are 1..n for some n, each once: nothing lost before the last, nothing twice.
std::uint64_t CheckStoredPrefix(const Streaming& s) {
  const std::vector<std::uint64_t> stored = s.server.StoredSequences(s.token, s.session);
  std::vector<std::uint64_t> expected(stored.size());
  std::iota(expected.begin(), expected.end(), 1);
  CHECK(stored == expected);
  return stored.size();
}

void CheckStoredOnce(const Streaming& s, std::uint64_t n) { CHECK(CheckStoredPrefix(s) == n); }

bool WaitForDurable(const Streaming& s, std::uint64_t at_least) {
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (std::chrono::steady_clock::now() < deadline) {
    if (s.server.GetSession(s.token, s.session).durable_sequence() >= at_least) return true;
    std::this_thread::sleep_for(20ms);
  }
  return false;
}

// Reads that need no write: the session, the list of sessions, the stored frames; everything
// acked is stored, and nothing twice.
void CheckReadsServed(const Streaming& s, std::uint64_t acked) {
  const v1::Session got = s.server.GetSession(s.token, s.session);
  CHECK(got.id() == s.session);
  v1::ListSessionsRequest req;
  v1::ListSessionsResponse list;
  auto ctx = Ctx(s.token);
  CHECK(s.server.history()->ListSessions(ctx.get(), req, &list).ok());
  CHECK(list.sessions_size() == 1);
  CHECK(CheckStoredPrefix(s) >= acked);
}

}  // namespace

TEST_CASE(
    "storage: at its size cap the database refuses new frames, serves reads, keeps all it acked",
    "[sqlite]") {
  Streaming s;
  const auto size = static_cast<std::int64_t>(std::filesystem::file_size(s.server.db_path()));
  // A cap a little above what the file holds now: a few hundred frames more.
  s.server.Restart([&](server::ServerOptions& o) { o.database.max_bytes = size + 256 * 1024; });
  auto sessions = s.server.sessions();
  std::uint64_t acked = 0;
  {
    TestAgent agent(*sessions, s.token, s.session);
    REQUIRE(agent.ready());
    const grpc::Status end = SendUntilRefused(agent, 1, 100000);
    CHECK(end.error_code() == grpc::StatusCode::UNAVAILABLE);
    CHECK(end.error_message().find("cannot store frames now") != std::string::npos);
    acked = agent.acked();
  }
  CheckReadsServed(s, acked);
  const std::uint64_t durable = s.server.GetSession(s.token, s.session).durable_sequence();
  CHECK(durable > 100);  // it stored until the cap
  CHECK(durable >= acked);

  // The operator raises the cap: the agent sends what it kept, from after what is stored.
  s.server.Restart([](server::ServerOptions& o) { o.database.max_bytes = 0; });
  sessions = s.server.sessions();
  TestAgent again(*sessions, s.token, s.session);
  REQUIRE(again.ready());
  CHECK(again.ready_message().durable_sequence() == durable);
  const std::uint64_t last = durable + 300;
  REQUIRE(SendUntilRefused(again, durable + 1, last).ok());
  REQUIRE(again.WaitForAck(last, 10s));
  CheckStoredOnce(s, last);
}

TEST_CASE(
    "storage: a filesystem that fills up: frames refused, reads served, and it carries on by "
    "itself",
    "[sqlite]") {
  TempDir dir;
  std::string why;
  const auto fs = SmallFilesystem::Mount(dir.path() / "fs", 12 * 1024 * 1024, &why);
  if (!fs) {
    WARN("skipped: " << why);
    return;
  }
  Streaming s(
      [&](server::ServerOptions& o) { o.db_path = (fs->folder() / "emotion.db").string(); });
  auto sessions = s.server.sessions();
  TestAgent agent(*sessions, s.token, s.session);
  REQUIRE(agent.ready());
  REQUIRE(SendUntilRefused(agent, 1, 200).ok());
  REQUIRE(agent.WaitForAck(200, 10s));

  fs->Fill();
  const grpc::Status end = SendUntilRefused(agent, 201, 100000);
  CHECK(end.error_code() == grpc::StatusCode::UNAVAILABLE);
  const std::uint64_t acked = agent.acked();
  CheckReadsServed(s, acked);
  const std::uint64_t durable = s.server.GetSession(s.token, s.session).durable_sequence();
  CHECK(durable >= acked);

  // Space is back: the frames the server still held are stored without anyone asking...
  fs->Free();
  REQUIRE(WaitForDurable(s, durable + 1));
  // ... and the agent sends the rest again from after what is stored.
  TestAgent again(*sessions, s.token, s.session);
  REQUIRE(again.ready());
  const std::uint64_t from = again.ready_message().durable_sequence();
  const std::uint64_t last = from + 300;
  REQUIRE(SendUntilRefused(again, from + 1, last).ok());
  REQUIRE(again.WaitForAck(last, 10s));
  CheckStoredOnce(s, last);
}

TEST_CASE(
    "storage: a database that cannot be written is refused at start, named, and left as it was",
    "[sqlite]") {
  TempDir dir;
  std::string why;
  // As root a file's mode does not stop writes: a read-only filesystem does. Without root, the
  // file and its folder made read-only do the same.
  const auto fs = SmallFilesystem::Mount(dir.path() / "fs", 12 * 1024 * 1024, &why);
  const std::filesystem::path folder = fs ? fs->folder() : dir.path() / "ro";
  std::filesystem::create_directories(folder);
  const std::string db = (folder / "emotion.db").string();
  {
    Streaming s([&](server::ServerOptions& o) { o.db_path = db; });
  }  // stopped: the file is complete on disk
  std::ifstream before_in(db, std::ios::binary);
  const std::string before((std::istreambuf_iterator<char>(before_in)), {});
  if (fs) {
    REQUIRE(fs->SetReadOnly(true, &why));
  } else {
    if (geteuid() == 0) {
      WARN("skipped: as root without a mount, nothing makes a file read-only");
      return;
    }
    for (const auto& entry : std::filesystem::directory_iterator(folder))
      chmod(entry.path().c_str(), 0444);
    chmod(folder.c_str(), 0555);
  }
  server::ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.db_path = db;
  o.accounts.password_limits = server::PasswordLimits::Minimum();
  auto started = server::Server::Start(o);
  REQUIRE_FALSE(started.ok());
  INFO(started.status().message());
  CHECK(started.status().message().find(db) != std::string::npos);
  std::ifstream after_in(db, std::ios::binary);
  const std::string after((std::istreambuf_iterator<char>(after_in)), {});
  CHECK(after == before);
  if (fs) {
    REQUIRE(fs->SetReadOnly(false, &why));
  } else {
    chmod(folder.c_str(), 0755);
  }
}

}  // namespace emotion::testing

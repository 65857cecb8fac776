// The group-commit writer on a real database (an SQLite file; PostgreSQL in that run), with
// storage failures made real by a trigger that aborts inserts, and commits whose answer is lost:
// what is stored after a failed commit is retried must be the frames, each once, in order,
// readable.
#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <thread>

#include "server/live/ingest_writer.h"
#include "server/storage/database.h"
#include "server/store/store.h"
#include "store_rig.h"
#include "test_database.h"

namespace emotion::server {
namespace {

using namespace std::chrono_literals;

bool Eventually(const std::function<bool()>& done) {
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (std::chrono::steady_clock::now() < deadline) {
    if (done()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return done();
}

Frame FrameAt(std::uint64_t sequence) {
  Frame f;
  f.time_s = 0.01 * static_cast<double>(sequence);
  return f;
}

std::vector<std::uint64_t> StoredSequences(Store& store, std::int64_t session) {
  auto take = store.takes().ReadTake(session, 0, 0);
  INFO("session " << session << ": " << take.status().message());
  REQUIRE(take.ok());
  std::vector<std::uint64_t> out;
  for (const StoredFrame& f : *take) out.push_back(f.sequence);
  return out;
}

std::vector<std::uint64_t> OneTo(std::uint64_t n) {
  std::vector<std::uint64_t> v;
  for (std::uint64_t i = 1; i <= n; ++i) v.push_back(i);
  return v;
}

// A store on the test's database, and sessions of players of its own to write frames for.
struct Rig : testing::StoreRig {
  Rig() : StoreRig("writer.db") {}
  // The session holds frames 1..n, each once, and its row says so.
  void CheckStored(std::int64_t session, std::uint64_t n) {
    INFO("session " << session);
    CHECK(StoredSequences(*store, session) == OneTo(n));
    auto record = store->sessions().GetSession(session);
    REQUIRE(record.ok());
    CHECK(record->frame_count == n);
    CHECK(record->durable_sequence == n);
  }
};

TEST_CASE("writer: a commit that fails part-way is retried without storing any frame twice") {
  Rig rig;
  // Two players: a patient has one open session.
  const std::int64_t a = rig.Session("pat");
  const std::int64_t b = rig.Session("sam");
  REQUIRE(a < b);  // a commit stores A's chunk first, then fails at B's

  // While `broken` says so, every chunk of B is refused, as a full disk or an I/O error would.
  auto other = storage::Database::Open(rig.path(), {});
  REQUIRE(other.ok());
  REQUIRE((*other)->Execute(emotion::testing::RefuseChunksSql((*other)->engine(), b)).ok());

  IngestWriter::Options wo;
  wo.path = rig.path();
  wo.min_interval = 300ms;  // long enough for A's and B's frames to be in one commit
  auto writer = IngestWriter::Start(wo, [](std::int64_t, std::uint64_t) {});
  REQUIRE(writer.ok());
  (*writer)->Append(a, 1, 1, FrameAt(1), 0);
  REQUIRE((*writer)->Flush().ok());  // the next commit now waits its interval
  for (std::uint64_t s = 2; s <= 11; ++s) (*writer)->Append(a, 1, s, FrameAt(s), 0);
  for (std::uint64_t s = 1; s <= 10; ++s) (*writer)->Append(b, 1, s, FrameAt(s), 0);
  REQUIRE(Eventually([&] { return (*writer)->failed_commits() >= 2; }));  // tried and retried
  REQUIRE((*other)->Execute("UPDATE broken SET on_ = 0").ok());
  REQUIRE((*writer)->Flush().ok());

  // Enough more of A's frames for its small chunks to be compacted into one.
  for (std::uint64_t s = 12; s <= 250; ++s) {
    (*writer)->Append(a, 1, s, FrameAt(s), 0);
    if (s % 25 == 0) REQUIRE((*writer)->Flush().ok());
  }
  REQUIRE((*writer)->Flush().ok());
  (*writer)->Stop();

  rig.CheckStored(a, 250);
  rig.CheckStored(b, 10);
}

TEST_CASE("writer: frames sent again while a failed commit of them waits replace them") {
  // A session dropped and loaded again while its frames could not be stored: the agent sends
  // them again from what the database holds, and they must be stored once.
  Rig rig;
  const std::int64_t a = rig.Session("pat");
  auto other = storage::Database::Open(rig.path(), {});
  REQUIRE(other.ok());
  REQUIRE((*other)->Execute(emotion::testing::RefuseChunksSql((*other)->engine(), a)).ok());
  IngestWriter::Options wo;
  wo.path = rig.path();
  auto writer = IngestWriter::Start(wo, [](std::int64_t, std::uint64_t) {});
  REQUIRE(writer.ok());
  for (std::uint64_t s = 1; s <= 10; ++s) (*writer)->Append(a, 1, s, FrameAt(s), 0);
  REQUIRE(Eventually([&] { return (*writer)->failed_commits() >= 1; }));
  for (std::uint64_t s = 4; s <= 12; ++s) (*writer)->Append(a, 2, s, FrameAt(s), 0);
  REQUIRE((*other)->Execute("UPDATE broken SET on_ = 0").ok());
  REQUIRE((*writer)->Flush().ok());
  (*writer)->Stop();
  rig.CheckStored(a, 12);
}

TEST_CASE(
    "writer: frames the row already holds are not stored again, nor what follows them, and the "
    "session is given up") {
  Rig rig;
  const std::int64_t a = rig.Session("pat");
  std::atomic<int> given_up{0};
  std::atomic<bool> in_commit{false};
  IngestWriter* w = nullptr;
  IngestWriter::Options wo;
  wo.path = rig.path();
  wo.min_interval = 200ms;  // 6..13 in one commit
  wo.on_lost_lease = [&](std::int64_t id) {
    if (id == a) ++given_up;
  };
  // Frame 14 of the second load arrives while the commit that finds 6.. stored runs: it was
  // queued after the frames that commit leaves out, and must go with them.
  wo.lose_commit_answer = [&] {
    if (in_commit.exchange(false)) w->Append(a, 2, 14, FrameAt(14), 0);
    return false;
  };
  auto writer = IngestWriter::Start(wo, [](std::int64_t, std::uint64_t) {});
  REQUIRE(writer.ok());
  w = writer->get();
  for (std::uint64_t s = 1; s <= 10; ++s) (*writer)->Append(a, 1, s, FrameAt(s), 0);
  REQUIRE((*writer)->Flush().ok());
  // As from a second load of the session that read the take before those commits: 6.. again.
  // Stored after what the row holds, 14 would leave 11..13 out of the take for good: the agent
  // is acked for what the row says.
  in_commit = true;
  for (std::uint64_t s = 6; s <= 13; ++s) (*writer)->Append(a, 2, s, FrameAt(s), 0);
  REQUIRE((*writer)->Flush().ok());  // returns, though nothing of it was stored
  CHECK_FALSE(in_commit);
  (*writer)->Append(a, 2, 15, FrameAt(15), 0);  // that load's stream, before the hub drops it
  REQUIRE((*writer)->Flush().ok());
  CHECK(given_up == 1);
  rig.CheckStored(a, 10);
  // The third load sends from what the row holds, and its frames are stored.
  for (std::uint64_t s = 11; s <= 15; ++s) (*writer)->Append(a, 3, s, FrameAt(s), 0);
  REQUIRE((*writer)->Flush().ok());
  (*writer)->Stop();
  CHECK(given_up == 1);
  rig.CheckStored(a, 15);
}

TEST_CASE("writer: a commit that seemed to fail but was made is not stored again") {
  Rig rig;
  const std::int64_t a = rig.Session("pat");
  std::atomic<bool> lose_next{false};
  std::atomic<std::uint64_t> durable{0};
  IngestWriter::Options wo;
  wo.path = rig.path();
  wo.min_interval = 50ms;  // a round's frames in one commit
  wo.lose_commit_answer = [&] { return lose_next.exchange(false); };
  auto writer = IngestWriter::Start(wo, [&](std::int64_t, std::uint64_t seq) { durable = seq; });
  REQUIRE(writer.ok());
  // Rounds of 100 frames. The answers of rounds 2 and 3 are lost: round 2's commit compacts the
  // tail (200 frames), round 3's adds a small chunk. Round 5 compacts again.
  std::uint64_t seq = 0;
  for (int round = 1; round <= 6; ++round) {
    if (round == 2 || round == 3) lose_next = true;
    for (int i = 0; i < 100; ++i) {
      ++seq;
      (*writer)->Append(a, 1, seq, FrameAt(seq), 0);
    }
    REQUIRE((*writer)->Flush().ok());
    // Acked after all, by the retry that found them stored (the callback follows the Flush).
    CHECK(Eventually([&] { return durable == seq; }));
  }
  (*writer)->Stop();
  CHECK((*writer)->failed_commits() == 2);
  rig.CheckStored(a, seq);
}

TEST_CASE("writer: more sessions than one statement takes, in one commit, each frame once") {
  Rig rig;
  // 70 patients with a session each: more than the 64 rows of one statement.
  std::vector<std::int64_t> sessions;
  for (int i = 0; i < 70; ++i) sessions.push_back(rig.Session("p" + std::to_string(i)));
  IngestWriter::Options wo;
  wo.path = rig.path();
  wo.min_interval = 200ms;  // every session's frames of a round in one commit
  auto writer = IngestWriter::Start(wo, [](std::int64_t, std::uint64_t) {});
  REQUIRE(writer.ok());
  // Rounds of 25 frames: after the 8th every session's tail is compacted, all in one commit.
  for (std::uint64_t round = 0; round < 10; ++round) {
    for (std::int64_t id : sessions) {
      for (std::uint64_t s = round * 25 + 1; s <= round * 25 + 25; ++s) {
        (*writer)->Append(id, 1, s, FrameAt(s), 0);
      }
    }
    REQUIRE((*writer)->Flush().ok());
  }
  (*writer)->Stop();
  CHECK((*writer)->commits() <= 20);
  for (std::int64_t id : sessions) rig.CheckStored(id, 250);
}

}  // namespace
}  // namespace emotion::server

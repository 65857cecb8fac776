// The group-commit writer on a real SQLite file, with storage failures made real by a trigger
// that aborts inserts: what is stored after a failed commit is retried must be the frames, each
// once, in order, readable.
#include <catch2/catch.hpp>

#include <chrono>
#include <thread>

#include "ingest_writer.h"
#include "storage/database.h"
#include "store.h"
#include "temp_dir.h"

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
  auto take = store.ReadTake(session, 0, 0);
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

TEST_CASE("writer: a commit that fails part-way is retried without storing any frame twice") {
  emotion::testing::TempDir dir;
  Store::Options so;
  so.path = dir.file("writer.db");
  so.password_limits = PasswordLimits::Minimum();
  auto store = Store::Open(so);
  REQUIRE(store.ok());
  auto player = (*store)->CreateAccount("pat", "password123", Role::kPlayer, "");
  REQUIRE(player.ok());
  auto a = (*store)->CreateSession(player->id, "sun-salutation", SessionMode::kCalibrate, player->id, 0);
  auto b = (*store)->CreateSession(player->id, "sun-salutation", SessionMode::kCalibrate, player->id, 0);
  REQUIRE(a.ok());
  REQUIRE(b.ok());
  REQUIRE(a->id < b->id);  // a commit stores A's chunk first, then fails at B's

  // While `broken` says so, every chunk of B is refused, as a full disk or an I/O error would.
  auto other = storage::Database::Open(so.path, {});
  REQUIRE(other.ok());
  REQUIRE((*other)->Execute("CREATE TABLE broken (on_ INTEGER); INSERT INTO broken VALUES (1);").ok());
  REQUIRE((*other)->Execute("CREATE TRIGGER refuse_b BEFORE INSERT ON take_chunks WHEN NEW.session_id = " +
                            std::to_string(b->id) +
                            " AND (SELECT on_ FROM broken) = 1 BEGIN SELECT RAISE(ABORT, 'disk full'); END;")
              .ok());

  IngestWriter::Options wo;
  wo.path = so.path;
  wo.min_interval = 300ms;  // long enough for A's and B's frames to be in one commit
  auto writer = IngestWriter::Start(wo, [](std::int64_t, std::uint64_t) {});
  REQUIRE(writer.ok());
  (*writer)->Append(a->id, 1, FrameAt(1), 0);
  REQUIRE((*writer)->Flush().ok());  // the next commit now waits its interval
  for (std::uint64_t s = 2; s <= 11; ++s) (*writer)->Append(a->id, s, FrameAt(s), 0);
  for (std::uint64_t s = 1; s <= 10; ++s) (*writer)->Append(b->id, s, FrameAt(s), 0);
  REQUIRE(Eventually([&] { return (*writer)->failed_commits() >= 2; }));  // tried and retried
  REQUIRE((*other)->Execute("UPDATE broken SET on_ = 0").ok());
  REQUIRE((*writer)->Flush().ok());

  // Enough more of A's frames for its small chunks to be compacted into one.
  for (std::uint64_t s = 12; s <= 250; ++s) {
    (*writer)->Append(a->id, s, FrameAt(s), 0);
    if (s % 25 == 0) REQUIRE((*writer)->Flush().ok());
  }
  REQUIRE((*writer)->Flush().ok());
  (*writer)->Stop();

  CHECK(StoredSequences(**store, a->id) == OneTo(250));
  CHECK(StoredSequences(**store, b->id) == OneTo(10));
  auto record = (*store)->GetSession(a->id);
  REQUIRE(record.ok());
  CHECK(record->frame_count == 250);
  CHECK(record->durable_sequence == 250);
}

}  // namespace
}  // namespace emotion::server

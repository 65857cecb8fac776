// The spool on its own, in a temporary folder: frames the server refused for good are skipped,
// count as acknowledged, and stay skipped across a restart.
#include "capture-agent/upload/spool.h"

#include <catch2/catch.hpp>

#include "temp_dir.h"
#include "test_spool.h"

namespace emotion::agent {
namespace {

using testing::OpenTestSpool;

std::vector<std::uint64_t> SequencesAfter(Spool& spool, std::uint64_t after) {
  std::vector<std::uint64_t> out;
  for (const SequencedFrame& f : spool.After(after, 100)) out.push_back(f.sequence);
  return out;
}

TEST_CASE(
    "Spool: a skipped frame is not sent again, also after a restart, and counts as acknowledged",
    "[spool]") {
  emotion::testing::TempDir dir;
  const std::string path = dir.file("spool.take");
  {
    auto spool = OpenTestSpool(path);
    for (int k = 0; k < 6; ++k) {
      Frame f;
      f.time_s = 0.01 * k;
      REQUIRE(spool->Append(f).ok());
    }
    REQUIRE(spool->Attach(7, 2, nullptr).ok());
    REQUIRE(spool->Skip(4).ok());
    CHECK(SequencesAfter(*spool, 2) == std::vector<std::uint64_t>{3, 5, 6});
    CHECK(spool->unacknowledged() == 3);
    // Not waiting for upload: at or below the ack, or never recorded.
    CHECK_FALSE(spool->Skip(2).ok());
    CHECK_FALSE(spool->Skip(7).ok());
  }
  {
    auto spool = OpenTestSpool(path);
    CHECK(spool->state().skipped == std::set<std::uint64_t>{4});
    CHECK(SequencesAfter(*spool, 2) == std::vector<std::uint64_t>{3, 5, 6});
    // The server makes 3 durable: the ack moves over the skipped 4, which is kept until the
    // server's own durable sequence passes it (a reconnect may report 3 again).
    REQUIRE(spool->Acknowledge(3).ok());
    CHECK(spool->state().acked == 4);
    CHECK(spool->unacknowledged() == 2);
    REQUIRE(spool->Attach(7, 3, nullptr).ok());
    CHECK(SequencesAfter(*spool, 3) == std::vector<std::uint64_t>{5, 6});
    REQUIRE(spool->Acknowledge(5).ok());
    CHECK(spool->state().skipped.empty());
    // The last frame refused: nothing is left waiting, so a drain ends.
    REQUIRE(spool->Skip(6).ok());
    CHECK(spool->state().acked == 6);
    CHECK(spool->unacknowledged() == 0);
  }
  CHECK(ReadSpoolState(path + ".state")->acked == 6);
}

}  // namespace
}  // namespace emotion::agent

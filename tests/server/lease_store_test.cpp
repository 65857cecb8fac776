// The session leases (lease_store.h) on a real database, an SQLite file or PostgreSQL: which
// sessions a starting and a stopping replica interrupt, and whose leases a stopping one gives
// back.
#include "server/store/lease_store.h"

#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "server/store/store.h"
#include "store_rig.h"

namespace emotion::server {
namespace {

struct Rig : testing::StoreRig {
  Rig() : StoreRig("leases.db") {}
  SessionState State(std::int64_t id) {
    auto record = store->sessions().GetSession(id);
    REQUIRE(record.ok());
    return record->state;
  }
  // Taken, and streaming: taking an active session marks it interrupted until its agent
  // attaches, which makes it active again.
  void Take(std::int64_t id, const std::string& owner, std::int64_t now, std::int64_t expires) {
    auto taken = store->leases().Take(id, owner, now, expires);
    REQUIRE(taken.ok());
    REQUIRE(taken->ours);
    REQUIRE(State(id) == SessionState::kInterrupted);
    REQUIRE(store->sessions().SetSessionState(id, SessionState::kActive).ok());
  }
};

TEST_CASE(
    "leases: a starting replica interrupts the active sessions no live replica holds, a "
    "stopping one its own, and gives back only its own leases") {
  Rig rig;
  LeaseStore& leases = rig.store->leases();
  const std::string x = "127.0.0.1:1#x";
  const std::string y = "127.0.0.1:2#y";
  const std::int64_t t = 1'000'000;
  const std::int64_t unheld = rig.Session("nobody");
  const std::int64_t expired = rig.Session("xexpired");
  const std::int64_t x_ended = rig.Session("xended");
  const std::int64_t held = rig.Session("yheld");
  const std::int64_t y_second = rig.Session("ysecond");
  rig.Take(expired, x, t, t + 10);
  rig.Take(x_ended, x, t, t + 10);
  REQUIRE(rig.store->sessions().SetSessionState(x_ended, SessionState::kEnded).ok());
  rig.Take(held, y, t, t + 100'000);
  rig.Take(y_second, y, t, t + 100'000);

  // A replica starts at t + 100: x's leases have expired, y's have not.
  REQUIRE(leases.InterruptUnheld("", t + 100).ok());
  CHECK(rig.State(unheld) == SessionState::kInterrupted);
  CHECK(rig.State(expired) == SessionState::kInterrupted);
  CHECK(rig.State(x_ended) == SessionState::kEnded);
  CHECK(rig.State(held) == SessionState::kActive);
  CHECK(rig.State(y_second) == SessionState::kActive);

  // y stops: its sessions are interrupted, its leases given back, x's left as they are.
  REQUIRE(leases.InterruptUnheld(y, t + 100).ok());
  CHECK(rig.State(held) == SessionState::kInterrupted);
  CHECK(rig.State(y_second) == SessionState::kInterrupted);
  CHECK(rig.State(x_ended) == SessionState::kEnded);
  CHECK(*leases.Holder(held, t + 100) == y);
  REQUIRE(leases.ReleaseAll(y).ok());
  CHECK(*leases.Holder(held, t + 100) == "");
  CHECK(*leases.Holder(y_second, t + 100) == "");
  auto renewed = leases.Renew(y, t + 200'000);
  REQUIRE(renewed.ok());
  CHECK(renewed->empty());
  renewed = leases.Renew(x, t + 200'000);  // x's open session is still x's
  REQUIRE(renewed.ok());
  CHECK(*renewed == std::vector<std::int64_t>{expired});
  REQUIRE(leases.ReleaseAll(x).ok());
  renewed = leases.Renew(x, t + 200'000);
  REQUIRE(renewed.ok());
  CHECK(renewed->empty());
}

}  // namespace
}  // namespace emotion::server

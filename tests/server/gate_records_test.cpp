// A finished session's gate records (schema version 4, session_store.h) on a real database, an
// SQLite file or PostgreSQL: stored with the feedback in one transaction, read back exactly, in
// milestone order, and refused out of bounds with nothing stored.
#include <catch2/catch.hpp>
#include <vector>

#include "server/store/session_store.h"
#include "server/store/store.h"
#include "store_rig.h"

namespace emotion::server {
namespace {

FeedbackRecord Feedback(std::vector<GateRecord> gate) {
  FeedbackRecord f;
  f.json = "{}";
  f.table = "table";
  f.score = 99.25;
  f.gate = std::move(gate);
  return f;
}

TEST_CASE("gate records: stored with the feedback, read back bit for bit in milestone order") {
  testing::StoreRig rig("gates.db");
  const std::int64_t id = rig.Session("pat");
  const std::int64_t other = rig.Session("other");
  CHECK(rig.store->feedback().GateRecords(id)->empty());
  // Values no decimal writes exactly, a skip, and records given out of milestone order.
  const std::vector<GateRecord> gate = {{1, 1.0 + 1.0 / 3, 1.0, 15.0, false},
                                        {3, 9.01 + 1e-12, 1.5, 20.000000000000004, false},
                                        {2, 40.01, 1.0, 25.0, true}};
  REQUIRE(rig.store->sessions().FinishSession(id, Feedback(gate)).ok());
  auto back = rig.store->feedback().GateRecords(id);
  REQUIRE(back.ok());
  CHECK(*back == std::vector<GateRecord>{gate[0], gate[2], gate[1]});
  // Another session's are its own; a finished session does not finish again.
  REQUIRE(rig.store->sessions().FinishSession(other, Feedback({})).ok());
  CHECK(rig.store->feedback().GateRecords(other)->empty());
  CHECK(rig.store->sessions().FinishSession(id, Feedback({})).code() ==
        ApiCode::kFailedPrecondition);
  CHECK(rig.store->feedback().GateRecords(id)->size() == 3);
}

TEST_CASE("gate records: one out of bounds fails the finish, and nothing of it is stored") {
  testing::StoreRig rig("gates-bad.db");
  const std::int64_t id = rig.Session("pat");
  const std::vector<std::vector<GateRecord>> bad = {
      {{1, -1.0, 1.0, 15.0, false}},
      {{1, 1.0, 3601.0, 15.0, false}},
      {{1, 1.0, 1.0, 0.0, false}},
      {{1, 1.0, 1.0, 181.0, false}},
      {{0, 1.0, 1.0, 15.0, false}},
      {{1, 1.0, 1.0, 15.0, false}, {1, 2.0, 1.0, 15.0, false}},  // milestone 1 twice
  };
  for (const auto& gate : bad) {
    CAPTURE(gate.front().waited_s, gate.front().required_hold_s, gate.front().tolerance_deg,
            gate.size());
    const ApiStatus s = rig.store->sessions().FinishSession(id, Feedback(gate));
    CHECK(s.code() == ApiCode::kInternal);
    CHECK(rig.store->feedback().GetFeedback(id).status().code() == ApiCode::kNotFound);
    CHECK(rig.store->feedback().GateRecords(id)->empty());
    CHECK(rig.store->sessions().GetSession(id)->state == SessionState::kActive);
  }
  REQUIRE(rig.store->sessions().FinishSession(id, Feedback({{1, 1.0, 1.0, 15.0, false}})).ok());
  CHECK(rig.store->feedback().GateRecords(id)->size() == 1);
}

}  // namespace
}  // namespace emotion::server

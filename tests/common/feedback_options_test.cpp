// FeedbackOptionsFor: a take's gate records as the feedback's options, so that a live take is
// rated the same way wherever it is rated (docs/coach.md §4).
#include "emotion/feedback_options.h"

#include <catch2/catch.hpp>
#include <cmath>

#include "emotion/feedback_json.h"
#include "live_player.h"
#include "sun_salutation.h"

namespace emotion {
namespace {

using testing::Sun;
using testing::SunExpert;

TEST_CASE("A take without gate records is rated with the default options", "[feedback_options]") {
  TakeInfo info;
  info.skipped_milestones = {3};  // an older take's skips alone say nothing of the gate
  const FeedbackOptions o = FeedbackOptionsFor(info);
  const FeedbackOptions defaults;
  CHECK(o.wait_s.empty());
  CHECK(o.gate_hold_s.empty());
  CHECK(o.gate_tolerance_deg.empty());
  CHECK(o.band_fraction == defaults.band_fraction);
  CHECK(o.band_min_s == defaults.band_min_s);
  CHECK(o.speed_cutoff_hz == defaults.speed_cutoff_hz);
  CHECK(o.worst_bones == defaults.worst_bones);
  CHECK(o.weights == defaults.weights);
}

TEST_CASE("Each gate record gives its milestone's wait, required hold and tolerance",
          "[feedback_options]") {
  TakeInfo info;
  AddGateRecord(info, {1, 1.25, 1.0, 15.0, false});
  AddGateRecord(info, {2, 40.0, 1.0, 25.0, true});
  // Milestone 3 has no record (a take cut after it, say): no wait, nothing held, unknown.
  AddGateRecord(info, {4, 9.5, 2.0, 20.0, false});
  REQUIRE(ValidateInfo(info).ok());
  const FeedbackOptions o = FeedbackOptionsFor(info);
  CHECK(o.wait_s == std::vector<double>{1.25, 40.0, 0.0, 9.5});
  CHECK(o.gate_hold_s == std::vector<double>{1.0, 1.0, 0.0, 2.0});
  REQUIRE(o.gate_tolerance_deg.size() == 4);
  CHECK(o.gate_tolerance_deg[0] == 15.0);
  CHECK(o.gate_tolerance_deg[1] == 25.0);
  CHECK(std::isnan(o.gate_tolerance_deg[2]));
  CHECK(o.gate_tolerance_deg[3] == 20.0);
}

TEST_CASE("A live take rated with its own gate records gets the live session's feedback",
          "[feedback_options]") {
  // A player who follows the coach, late: the expert waits at every gate, the hold at least.
  testing::LivePlayerOptions live;
  live.reaction_s = 0.6;
  const testing::LiveRun run = RunLive(SunExpert(), Sun(), live);
  REQUIRE(run.finished);
  Take take = run.take;
  take.info.skipped_milestones.clear();
  FeedbackOptions session;  // what the session knew as it ran: the events and the routine
  for (const CoachEvent& e : run.events) {
    if (e.kind != CoachEvent::Kind::kMilestoneCompleted) continue;
    const GateConfig& gate = Sun().milestones[e.milestone - 1].gate;
    AddGateRecord(take.info, {e.milestone, e.waited_s, gate.hold_s, gate.tolerance_deg, e.skipped});
    session.wait_s.push_back(e.waited_s);
    session.gate_hold_s.push_back(gate.hold_s);
    session.gate_tolerance_deg.push_back(gate.tolerance_deg);
  }
  REQUIRE(take.info.gate.size() == Sun().milestones.size());
  for (double w : session.wait_s) CHECK(w >= 1.0);

  auto from_take = ComputeFeedback(SunExpert(), take, FeedbackOptionsFor(take.info));
  auto as_run = ComputeFeedback(SunExpert(), take, session);
  REQUIRE(from_take.ok());
  REQUIRE(as_run.ok());
  CHECK(FeedbackToJson(*from_take) == FeedbackToJson(*as_run));
  // Without the records the waits are taken for slowness.
  auto without = ComputeFeedback(SunExpert(), take);
  REQUIRE(without.ok());
  CHECK(without->overall.timing_score < from_take->overall.timing_score - 1);
}

}  // namespace
}  // namespace emotion

// The simulated player: follows the expert through its milestone events with a reaction delay and
// minimum-jerk timing,
// applies its faults, and its sensor output goes through the real calibration path.
#include "capture-agent/sources/sim/sim_source.h"

#include <catch2/catch.hpp>

#include "capture-agent/pose/pose_assembler.h"
#include "recording_sink.h"

namespace emotion::agent {
namespace {

double MaxAngleDeg(const Pose& a, const Pose& b) {
  double worst = 0;
  for (std::size_t i = 0; i < kSegmentCount; ++i)
    worst = std::max(worst, GeodesicAngleDeg(a[i], b[i]));
  return worst;
}

std::unique_ptr<SimSource> MakeSim(const std::string& options) {
  Result<SimOptions> o = ParseSimOptions(options);
  REQUIRE(o.ok());
  auto sim = SimSource::Create(*o);
  REQUIRE(sim.ok());
  return std::move(*sim);
}

CoachEvent Reached(std::uint32_t k) { return {CoachEvent::Kind::kMilestoneReached, k, 0}; }

CoachEvent Completed(std::uint32_t k) { return {CoachEvent::Kind::kMilestoneCompleted, k, 0}; }

TEST_CASE("Sim: sets off when the expert does, after a reaction, moves with minimum jerk and holds",
          "[sim]") {
  auto routine = BuiltinRoutine("sun-salutation");
  REQUIRE(routine.ok());
  auto sim = MakeSim("reaction=0.5");
  const double leave = routine->start_hold_s + 0.5;  // the expert's start hold, then the reaction
  const double move = routine->milestones[0].move_s;
  sim->Tick(0);
  sim->Tick(leave - 0.01);
  CHECK(MaxAngleDeg(sim->body_pose(), routine->start_pose) < 1e-9);
  sim->Tick(leave + move / 2);  // half way in time is half way in angle for minimum jerk
  const double total = MaxAngleDeg(routine->start_pose, routine->milestones[0].pose);
  CHECK(MaxAngleDeg(sim->body_pose(), routine->start_pose) == Approx(total / 2).margin(0.5));
  // The expert gets there first and says so: a player already on the way goes on.
  sim->OnCoachEvent(Reached(1));
  sim->Tick(leave + move + 0.01);
  CHECK(MaxAngleDeg(sim->body_pose(), routine->milestones[0].pose) < 1e-6);
  sim->Tick(60);  // holds until told otherwise
  CHECK(MaxAngleDeg(sim->body_pose(), routine->milestones[0].pose) < 1e-6);
  // Held: the expert holds the pose as long as in the recording, then moves on, and so does the
  // player, a reaction later.
  sim->OnCoachEvent(Completed(1));
  const double next = 60 + routine->milestones[0].hold_s + 0.5;
  sim->Tick(next - 0.01);
  CHECK(MaxAngleDeg(sim->body_pose(), routine->milestones[0].pose) < 1e-6);
  sim->Tick(next + routine->milestones[1].move_s + 0.01);
  CHECK(MaxAngleDeg(sim->body_pose(), routine->milestones[1].pose) < 1e-6);
}

TEST_CASE("Sim: a player who was not on the way sets off when the expert arrives", "[sim]") {
  auto routine = BuiltinRoutine("sun-salutation");
  auto sim = MakeSim("reaction=0");
  sim->Tick(0);
  sim->OnCoachEvent(Reached(3));  // a session resumed at milestone 3
  sim->Tick(30);
  CHECK(MaxAngleDeg(sim->body_pose(), routine->milestones[2].pose) < 1e-6);
}

TEST_CASE("Sim: a slower tempo stretches the movement", "[sim]") {
  auto routine = BuiltinRoutine("sun-salutation");
  auto slow = MakeSim("tempo=2,reaction=0");
  const double leave = routine->start_hold_s;
  slow->Tick(0);
  const double move = routine->milestones[0].move_s;
  slow->Tick(leave + move + 0.01);  // the expert would be there; the slow player is half way
  CHECK(MaxAngleDeg(slow->body_pose(), routine->milestones[0].pose) > 1.0);
  slow->Tick(leave + 2 * move + 0.01);
  CHECK(MaxAngleDeg(slow->body_pose(), routine->milestones[0].pose) < 1e-6);
}

TEST_CASE("Sim: a fault holds one joint off by the given angle in the chosen milestones", "[sim]") {
  auto routine = BuiltinRoutine("sun-salutation");
  auto sim = MakeSim("fault=upper_arm_l:25@2,reaction=0");
  sim->Tick(0);
  sim->OnCoachEvent(Reached(1));
  sim->Tick(20);
  CHECK(MaxAngleDeg(sim->body_pose(), routine->milestones[0].pose) < 1e-6);
  sim->OnCoachEvent(Reached(2));
  sim->Tick(40);
  const Pose& expected = routine->milestones[1].pose;
  const Pose got = sim->body_pose();
  const std::size_t arm = Index(Segment::kUpperArmL);
  CHECK(GeodesicAngleDeg(got[arm], expected[arm]) == Approx(25).margin(1e-6));
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    if (i != arm) CHECK(GeodesicAngleDeg(got[i], expected[i]) < 1e-6);
  }
}

TEST_CASE("Sim: hidden mounting is undone by a full reset during the calibration countdown",
          "[sim]") {
  auto routine = BuiltinRoutine("sun-salutation");
  auto sim = MakeSim("mount=random,seed=11,reaction=0.2");
  PoseAssembler body{SensorMap{}};
  std::vector<std::string> notices;
  auto feed = [&](double t) {
    const Pose sensors = sim->Tick(t);
    std::vector<SensorSample> samples;
    for (std::size_t i = 0; i < kSegmentCount; ++i) {
      samples.push_back(
          {"sim:" + std::string(SegmentName(kAllSegments[i])), "", sensors[i], SteadyTime{}});
    }
    return body.Add(samples, true, notices);
  };
  sim->OnCoachEvent(Reached(3));
  auto before = feed(30);
  REQUIRE(before);
  CHECK(MaxAngleDeg(before->relative, sim->body_pose()) > 5);  // uncalibrated: wrong

  sim->OnCoachEvent({CoachEvent::Kind::kCalibrationCountdown, 0, 3.0});
  // The sim moves into the origin pose and stays there until the countdown is over.
  for (double t = 30; t < 32.9; t += 0.01) feed(t);
  CHECK(MaxAngleDeg(sim->body_pose(), IdentityPose()) < 1e-6);
  body.FullReset();
  // Back to milestone 3 afterwards; now the assembled pose is the body's.
  auto after = feed(40);
  REQUIRE(after);
  CHECK(MaxAngleDeg(sim->body_pose(), routine->milestones[2].pose) < 1e-6);
  CHECK(MaxAngleDeg(after->relative, sim->body_pose()) < 1e-6);
}

TEST_CASE("Sim: noise and tremor and drift perturb the sensors deterministically per seed",
          "[sim]") {
  auto quiet = MakeSim("");
  auto noisy = MakeSim("noise=1,seed=3");
  auto noisy_again = MakeSim("noise=1,seed=3");
  const Pose a = quiet->Tick(1), b = noisy->Tick(1), c = noisy_again->Tick(1);
  CHECK(MaxAngleDeg(a, b) > 0.1);
  for (std::size_t i = 0; i < kSegmentCount; ++i) CHECK(b[i] == c[i]);
  auto drifting = MakeSim("drift=6");
  CHECK(TwistHeadingDeg(drifting->Tick(60)[0]) - TwistHeadingDeg(quiet->Tick(60)[0]) ==
        Approx(6).margin(1e-6));
  auto shaky = MakeSim("tremor=2");
  const Quat still = BuiltinRoutine("sun-salutation")->start_pose[Index(Segment::kForearmR)];
  double worst = 0;
  for (double t = 0; t < 1; t += 0.01) {
    shaky->Tick(t);
    worst = std::max(worst, GeodesicAngleDeg(shaky->body_pose()[Index(Segment::kForearmR)], still));
  }
  CHECK(worst == Approx(2).margin(0.1));
}

TEST_CASE("Sim: sensor_drift turns each sensor about world Z at a rate of its own", "[sim]") {
  constexpr double kRate = 4;  // degrees per minute
  auto plain = MakeSim("mount=random,noise=0.5,drift=2,seed=5");
  auto drifting = MakeSim("mount=random,noise=0.5,drift=2,seed=5,sensor_drift=4");
  const std::array<double, kSegmentCount> rates = drifting->sensor_drift_deg_per_min();
  int negative = 0;
  for (double r : rates) {
    CHECK(std::abs(r) >= 0.8 * kRate);
    CHECK(std::abs(r) <= 1.2 * kRate);
    negative += r < 0;
  }
  // The sensors drift apart: not all one way.
  CHECK(negative > 0);
  CHECK(negative < static_cast<int>(kSegmentCount));
  for (double r : plain->sensor_drift_deg_per_min()) CHECK(r == 0);

  // After 60 s each sensor is turned by its rate about world Z, and by nothing else: mounting,
  // world heading, world drift and noise are those of the same seed without sensor_drift.
  const Pose before = plain->Tick(60), after = drifting->Tick(60);
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    INFO(SegmentName(kAllSegments[i]) << " at " << rates[i] << " deg/min");
    CHECK(GeodesicAngleDeg(after[i], RotZDeg(rates[i]) * before[i]) < 1e-6);
    CHECK(GeodesicAngleDeg(after[i], before[i]) == Approx(std::abs(rates[i])).margin(1e-6));
  }
  // At 90 s, one and a half times the turn.
  const Pose half_before = plain->Tick(90), half_after = drifting->Tick(90);
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    CHECK(GeodesicAngleDeg(half_after[i], RotZDeg(rates[i] * 1.5) * half_before[i]) < 1e-6);
  }

  // Deterministic per seed, different for another.
  CHECK(MakeSim("seed=5,sensor_drift=4")->sensor_drift_deg_per_min() == rates);
  CHECK(MakeSim("seed=6,sensor_drift=4")->sensor_drift_deg_per_min() != rates);
  const auto backwards = MakeSim("seed=5,sensor_drift=-4")->sensor_drift_deg_per_min();
  for (std::size_t i = 0; i < kSegmentCount; ++i) CHECK(backwards[i] == Approx(-rates[i]));
}

TEST_CASE("Sim: autonomous mode plays the routine without a server", "[sim]") {
  auto routine = BuiltinRoutine("sun-salutation");
  auto sim = MakeSim("auto,reaction=0");
  double t = routine->start_hold_s + routine->milestones[0].move_s + 0.01;
  for (double s = 0; s <= t; s += 0.05) sim->Tick(s);
  sim->Tick(t);
  CHECK(MaxAngleDeg(sim->body_pose(), routine->milestones[0].pose) < 1e-6);
}

TEST_CASE("Sim: runs on its own thread at its rate", "[sim]") {
  auto sim = MakeSim("rate=100,speed=4");
  testing::RecordingSink sink;
  REQUIRE(sim->Start(sink).ok());
  REQUIRE(sink.WaitForSets(20));
  sim->Stop();
  const auto sets = sink.sets();
  CHECK(sets[0].samples.size() == 10);
  CHECK(sets[0].complete);
  CHECK(sets[0].samples[9].sensor == "sim:shank_r");
}

TEST_CASE("Sim: options are checked", "[sim]") {
  CHECK_FALSE(ParseSimOptions("tempo=0").ok());
  CHECK_FALSE(ParseSimOptions("fault=elbow:20").ok());
  CHECK_FALSE(ParseSimOptions("fault=forearm_l:20:w").ok());
  CHECK_FALSE(ParseSimOptions("fault=forearm_l:20@x").ok());
  CHECK_FALSE(ParseSimOptions("colour=blue").ok());
  CHECK_FALSE(ParseSimOptions("sensor_drift=361").ok());
  CHECK_FALSE(ParseSimOptions("sensor_drift=fast").ok());
  REQUIRE(ParseSimOptions("sensor_drift=-360").ok());
  CHECK(ParseSimOptions("sensor_drift=-360")->sensor_drift_deg_per_min == -360);
  auto o = ParseSimOptions("fault=forearm_l:-15:y@3+5,noise=0.5");
  REQUIRE(o.ok());
  REQUIRE(o->faults.size() == 1);
  CHECK(o->faults[0].degrees == -15);
  CHECK(o->faults[0].in_segments == std::vector<std::uint32_t>{3, 5});
  CHECK_FALSE(SimSource::Create(*ParseSimOptions("fault=forearm_l:10@99")).ok());
  CHECK_FALSE(SimSource::Create(*ParseSimOptions("routine=no-such-routine")).ok());
}

}  // namespace
}  // namespace emotion::agent

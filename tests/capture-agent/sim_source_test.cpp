// The simulated player: follows milestone events with reaction delay and minimum-jerk timing,
// applies its faults, and its sensor output goes through the real calibration path.
#include "sim_source.h"

#include <catch2/catch.hpp>

#include "pose_assembler.h"
#include "recording_sink.h"

namespace emotion::agent {
namespace {

double MaxAngleDeg(const Pose& a, const Pose& b) {
  double worst = 0;
  for (std::size_t i = 0; i < kSegmentCount; ++i) worst = std::max(worst, GeodesicAngleDeg(a[i], b[i]));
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

TEST_CASE("Sim: waits in the start pose then reacts and moves with minimum jerk and holds", "[sim]") {
  auto routine = BuiltinRoutine("sun-salutation");
  REQUIRE(routine.ok());
  auto sim = MakeSim("reaction=0.5");
  sim->Tick(0);
  sim->Tick(3);
  CHECK(MaxAngleDeg(sim->body_pose(), routine->start_pose) < 1e-9);
  sim->OnCoachEvent(Reached(1));
  const double move = routine->milestones[0].move_s;
  sim->Tick(3.4);  // still reacting
  CHECK(MaxAngleDeg(sim->body_pose(), routine->start_pose) < 1e-9);
  sim->Tick(3.5 + move / 2);  // half way in time is half way in angle for minimum jerk
  const double total = MaxAngleDeg(routine->start_pose, routine->milestones[0].pose);
  CHECK(MaxAngleDeg(sim->body_pose(), routine->start_pose) == Approx(total / 2).margin(0.5));
  sim->Tick(3.5 + move + 0.01);
  CHECK(MaxAngleDeg(sim->body_pose(), routine->milestones[0].pose) < 1e-6);
  sim->Tick(60);  // holds until told otherwise
  CHECK(MaxAngleDeg(sim->body_pose(), routine->milestones[0].pose) < 1e-6);
}

TEST_CASE("Sim: a slower tempo stretches the movement", "[sim]") {
  auto routine = BuiltinRoutine("sun-salutation");
  auto slow = MakeSim("tempo=2,reaction=0");
  slow->Tick(0);
  slow->OnCoachEvent(Reached(1));
  const double move = routine->milestones[0].move_s;
  slow->Tick(move + 0.01);  // the expert would be there; the slow player is half way
  CHECK(MaxAngleDeg(slow->body_pose(), routine->milestones[0].pose) > 1.0);
  slow->Tick(2 * move + 0.01);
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

TEST_CASE("Sim: hidden mounting is undone by a full reset during the calibration countdown", "[sim]") {
  auto routine = BuiltinRoutine("sun-salutation");
  auto sim = MakeSim("mount=random,seed=11,reaction=0.2");
  PoseAssembler body{SensorMap{}};
  std::vector<std::string> notices;
  auto feed = [&](double t) {
    const Pose sensors = sim->Tick(t);
    std::vector<SensorSample> samples;
    for (std::size_t i = 0; i < kSegmentCount; ++i) {
      samples.push_back({"sim:" + std::string(SegmentName(kAllSegments[i])), "", sensors[i], SteadyTime{}});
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

TEST_CASE("Sim: noise and tremor and drift perturb the sensors deterministically per seed", "[sim]") {
  auto quiet = MakeSim("");
  auto noisy = MakeSim("noise=1,seed=3");
  auto noisy_again = MakeSim("noise=1,seed=3");
  const Pose a = quiet->Tick(1), b = noisy->Tick(1), c = noisy_again->Tick(1);
  CHECK(MaxAngleDeg(a, b) > 0.1);
  for (std::size_t i = 0; i < kSegmentCount; ++i) CHECK(b[i] == c[i]);
  auto drifting = MakeSim("drift=6");
  CHECK(TwistHeadingDeg(drifting->Tick(60)[0]) - TwistHeadingDeg(quiet->Tick(60)[0]) == Approx(6).margin(1e-6));
  auto shaky = MakeSim("tremor=2");
  const Quat still = BuiltinRoutine("sun-salutation")->start_pose[Index(Segment::kForearmR)];
  double worst = 0;
  for (double t = 0; t < 1; t += 0.01) {
    shaky->Tick(t);
    worst = std::max(worst, GeodesicAngleDeg(shaky->body_pose()[Index(Segment::kForearmR)], still));
  }
  CHECK(worst == Approx(2).margin(0.1));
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

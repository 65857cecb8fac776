// The coach in simulated live sessions, on the takes real sensors give (noise, drift, a person's
// natural deviations), through the gated playback frame by frame (live_player.h).
#include <algorithm>
#include <catch2/catch.hpp>
#include <random>

#include "emotion/feedback.h"
#include "emotion/joint_angles.h"
#include "live_player.h"
#include "sun_salutation.h"

using namespace emotion;
using namespace emotion::testing;
using Catch::Detail::Approx;
using Kind = CoachEvent::Kind;

namespace {

std::size_t Count(const LiveRun& run, Kind kind) {
  return static_cast<std::size_t>(std::count_if(
      run.events.begin(), run.events.end(), [&](const CoachEvent& e) { return e.kind == kind; }));
}

// Each sensor drifting at 5 degrees a minute, give or take 20%, half of them one way.
std::array<double, kSegmentCount> SensorDrift(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::array<double, kSegmentCount> rates{};
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    rates[s] = (s % 2 == 0 ? 5.0 : -5.0) * std::uniform_real_distribution<double>(0.8, 1.2)(rng);
  }
  std::shuffle(rates.begin(), rates.end(), rng);
  return rates;
}

double Largest(const std::array<double, kSegmentCount>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

FeedbackOptions LiveOptions(const LiveRun& run) {
  FeedbackOptions o;
  o.wait_s = run.wait_s;
  for (const Milestone& m : Sun().milestones) o.gate_hold_s.push_back(m.gate.hold_s);
  return o;
}

}  // namespace

TEST_CASE("The gate never traps a real player: noise, heading drift, natural deviations") {
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    CAPTURE(seed);
    LivePlayerOptions o;
    o.noise_deg = 0.5;
    o.deviation_deg = 8;
    o.drift_deg_per_min.fill(5);  // the whole body's heading drifts
    o.seed = seed;
    const LiveRun run = RunLive(SunExpert(), Sun(), o);
    REQUIRE(run.finished);
    CHECK(Count(run, Kind::kMilestoneCompleted) == 12);
    CHECK(Count(run, Kind::kAssist) == 0);
    CHECK(run.take.info.skipped_milestones.empty());
    // Every pose held as soon as the expert got there: the gate's hold plus a frame.
    for (double w : run.wait_s) CHECK(w < 1.1);
  }
}

TEST_CASE("A player who leaves every milestone 1.5 s early gets no pose error from the alignment") {
  LivePlayerOptions o;
  o.reaction_s = -1.5;
  const LiveRun run = RunLive(SunExpert(), Sun(), o);
  REQUIRE(run.finished);
  auto fb = ComputeFeedback(SunExpert(), run.take, LiveOptions(run));
  REQUIRE(fb.ok());
  double wide_worst = 0;
  for (const SegmentFeedback& s : fb->segments) {
    CAPTURE(s.index);
    CHECK(s.pose.geodesic_deg < 0.5);
    CHECK(s.pose.score > 99.5);
    wide_worst = std::max(wide_worst, s.pose.geodesic_deg);
  }
  // Without the band's second line and its minimum width the path cannot follow such a player.
  FeedbackOptions narrow = LiveOptions(run);
  narrow.wait_s.clear();
  narrow.band_min_s = 0;
  auto off = ComputeFeedback(SunExpert(), run.take, narrow);
  REQUIRE(off.ok());
  double worst = 0;
  for (const SegmentFeedback& s : off->segments) worst = std::max(worst, s.pose.geodesic_deg);
  CHECK(worst > 3);
  CHECK(worst > 10 * wide_worst);
}

TEST_CASE("Milestone holds correct ten minutes of sensor drift to under 3 degrees") {
  const Routine ten = Repeated(Sun(), 8);
  const Take expert = MakeExpertTake(ten);
  LivePlayerOptions o;
  o.noise_deg = 0.5;
  o.drift_deg_per_min = SensorDrift(11);
  o.correct_drift = true;
  const LiveRun corrected = RunLive(expert, ten, o);
  REQUIRE(corrected.finished);
  const double duration = corrected.take.frames.back().time_s;
  CHECK(duration > 580);
  CHECK(Count(corrected, Kind::kMilestoneCompleted) == ten.milestones.size());
  CHECK(corrected.take.info.skipped_milestones.empty());
  CHECK(Largest(corrected.final_heading_error_deg) < 3);
  // Every sensor's correction is its drift, less the body's common turn.
  std::vector<double> rates(o.drift_deg_per_min.begin(), o.drift_deg_per_min.end());
  std::sort(rates.begin(), rates.end());
  const double common = 0.5 * (rates[4] + rates[5]);
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    CAPTURE(s);
    CHECK(-corrected.correction[s] ==
          Approx((o.drift_deg_per_min[s] - common) * duration / 60).margin(3));
  }

  // The same player for as long without the correction: 50 degrees off, and held at the gate.
  o.correct_drift = false;
  o.max_s = duration;
  const LiveRun uncorrected = RunLive(expert, ten, o);
  CHECK(Largest(uncorrected.final_heading_error_deg) > 40);
  CHECK(Count(uncorrected, Kind::kAssist) > 10);
}

TEST_CASE("A player who holds a pose differently is not corrected into the expert's") {
  // The left arm held 12 degrees further forward in the prayer pose (a turn about the vertical,
  // for an arm that is nearly level) and 12 degrees low in raised arms (a tilt); no drift.
  const Take& expert = SunExpert();
  const auto marks = Markers(expert);
  Take acted = expert;
  for (std::size_t f = 0; f < acted.frames.size(); ++f) {
    const double t = expert.frames[f].time_s;
    Quat& arm = acted.frames[f].pose[Index(Segment::kUpperArmL)];
    // 12 degrees of arc along the plane (forward) and along the elevation (down), as the words
    // read them (FollowCorrection does what a deviation of -12 says).
    if (t >= expert.frames[marks[0]].time_s - 1 && t < expert.frames[marks[0]].time_s + 2.5) {
      arm = FollowCorrection(arm, arm, {Segment::kUpperArmL, 1, -12});
    }
    if (t >= expert.frames[marks[1]].time_s - 1 && t < expert.frames[marks[1]].time_s + 2.5) {
      arm = MoveJoint(Segment::kUpperArmL, arm, 0, -12);
    }
  }
  LivePlayerOptions o;
  o.noise_deg = 0.3;
  o.correct_drift = true;
  o.acted = &acted;
  const LiveRun run = RunLive(expert, Sun(), o);
  REQUIRE(run.finished);
  // At most what a fast drift (10 degrees a minute) could have built up since the start.
  const double second_hold_s = run.take.frames[MilestoneFrames(run.take)->at(1)].time_s;
  for (double c : run.correction) CHECK(std::abs(c) <= 10.0 * second_hold_s / 60.0 + 1e-9);
  // And the feedback still tells both.
  auto fb = ComputeFeedback(expert, run.take, LiveOptions(run));
  REQUIRE(fb.ok());
  REQUIRE_FALSE(fb->segments[0].deviations.empty());
  CHECK(DeviationText(fb->segments[0].deviations[0]) == "left arm 12 degrees too far forward");
  REQUIRE_FALSE(fb->segments[1].deviations.empty());
  CHECK(DeviationText(fb->segments[1].deviations[0]) == "left arm 12 degrees low");
}

TEST_CASE("A tilt is never taken for drift") {
  // Every segment held 6 degrees off about a horizontal axis in every pose: nothing to correct.
  HeadingDriftEstimator estimator(0.0);
  const Pose target = Sun().milestones[7].pose;  // downward dog
  Pose global = ToGlobal(target);
  for (Quat& q : global) q = RotXDeg(6) * q;
  const std::vector<Pose> held(100, ToRelative(global));
  const HeadingCorrection c = estimator.Update(held, target, GateConfig{}, 60.0);
  for (double x : c) CHECK(std::abs(x) < 1e-6);
  // A heading offset of one sensor is corrected as far as the bound allows: each sensor's
  // heading may have drifted 10 degrees a minute against the world's (at most 5 in one hold),
  // the world's own heading being what fits that best.
  Pose drifted = ToGlobal(target);
  drifted[Index(Segment::kThighL)] = RotZDeg(4) * drifted[Index(Segment::kThighL)];
  const HeadingCorrection d = estimator.Update({ToRelative(drifted)}, target, GateConfig{}, 90.0);
  CHECK(d[Index(Segment::kThighL)] == Approx(-4).margin(1e-6));  // one sensor: corrected alone
  CHECK(std::abs(d[Index(Segment::kChest)]) < 1e-6);
  drifted[Index(Segment::kThighL)] = RotZDeg(8) * ToGlobal(target)[Index(Segment::kThighL)];
  const HeadingCorrection e = estimator.Update({ToRelative(drifted)}, target, GateConfig{}, 120.0);
  CHECK(e[Index(Segment::kThighL)] == Approx(-5).margin(1e-6));  // 30 s since the last hold: 5
  CHECK(e[Index(Segment::kChest)] ==
        Approx(3).margin(1e-6));  // and the rest of the 8 on the others
  const HeadingCorrection f = estimator.Update({ToRelative(drifted)}, target, GateConfig{}, 126.0);
  CHECK(f[Index(Segment::kThighL)] == Approx(-1).margin(1e-6));  // 6 s since the last hold
  CHECK(f[Index(Segment::kChest)] == Approx(1).margin(1e-6));
}

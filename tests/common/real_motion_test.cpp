// The coach on a real person: CMU subject 144's two rounds of the sun salutation (tests/data/
// cmu-144_30/README.md; docs/coach.md, "A real person"). Round 1 is the expert; round 2, the same
// skilled person again, passes through downward dog without holding it.
#include <catch2/catch.hpp>
#include <cmath>

#include "cmu_rounds.h"
#include "emotion/calibration.h"
#include "emotion/correction.h"
#include "emotion/feedback.h"
#include "emotion/gate.h"
#include "emotion/playback.h"
#include "emotion/routine.h"
#include "emotion/synthetic.h"
#include "live_player.h"

using namespace emotion;
using namespace emotion::testing;

namespace {

const Routine& Sun() {
  static const Routine r = *BuiltinRoutine("sun-salutation");
  return r;
}

const Feedback& RoundTwoAgainstOne() {
  static const Feedback fb = [] {
    auto f = ComputeFeedback(CmuRound(1), CmuRound(2));
    REQUIRE(f.ok());
    return *f;
  }();
  return fb;
}

}  // namespace

TEST_CASE(
    "real: every built-in pose the recording holds is within the gate's widest tolerance at round "
    "1's frames") {
  // The built-in salutation's milestones (index) that the recording does, and when round 1 is in
  // them (seconds into the recording).
  const std::vector<std::pair<std::size_t, double>> held = {
      {0, 4.0}, {1, 5.5}, {2, 7.9}, {4, 11.0}, {7, 15.9}, {9, 20.25}, {11, 24.7}};
  const Take& take = CmuRecording();
  for (const auto& [m, t] : held) {
    const Milestone& milestone = Sun().milestones[m];
    const Pose& player = take.frames[FrameAt(take, t)].pose;
    const auto errors = PoseErrorsDeg(player, milestone.pose);
    const Pose target = ToGlobal(milestone.pose);
    const Pose aligned = HeadingAlignedGlobal(ToGlobal(player), target);
    for (Segment s : kAllSegments) {
      if (milestone.gate.weights[Index(s)] <= 0) continue;
      CAPTURE(milestone.id, t, SegmentName(s));
      CHECK(errors[Index(s)] <= 25.0);
      // Never kept out by a turn about the bone's own axis: without the twist it is no better off
      // than 25 degrees either way.
      const SwingTwist st = SwingTwistDeg(s, aligned[Index(s)], target[Index(s)]);
      CHECK(std::abs(st.twist_deg) < 25.0);
    }
  }
}

TEST_CASE("real: an arm turned 30 degrees about its own axis passes the gate and is still told") {
  const Milestone& raised = Sun().milestones[1];
  Pose player = raised.pose;
  player[Index(Segment::kUpperArmL)] =
      player[Index(Segment::kUpperArmL)] * AxisAngleDeg(BoneDirection(Segment::kUpperArmL), -30);
  const auto errors = PoseErrorsDeg(player, raised.pose);
  CHECK(errors[Index(Segment::kUpperArmL)] ==
        Approx(30 * TwistWeight(Segment::kUpperArmL)).margin(1e-6));
  CHECK(errors[Index(Segment::kUpperArmL)] <= raised.gate.tolerance_deg + 1e-9);
  bool told = false;
  for (const JointDeviation& d : JointDeviations(player, raised.pose)) {
    if (d.segment == Segment::kUpperArmL && d.angle == 2) {
      told = true;
      CHECK(DeviationText(d) == "left arm turned 30 degrees outward");
    } else {
      CHECK(std::abs(d.degrees) < 1e-6);
    }
  }
  CHECK(told);
}

TEST_CASE("real: round 2 scores as a skilled repetition where it does round 1's poses") {
  const Feedback& fb = RoundTwoAgainstOne();
  REQUIRE(fb.segments.size() == kCmuMilestones);
  for (const SegmentFeedback& s : fb.segments) {
    CAPTURE(s.index, s.pose.error_deg, s.pose.score, FeedbackTable(fb));
    if (CmuRoundTwoSkips(s.index)) {
      CHECK(s.pose.score <= 60);
    } else if (s.index == 3) {
      // Round 2's half lift has the hands on the shins, round 1's the fingertips on the floor:
      // the same pose with the arms 28-33 degrees apart, which the words say.
      REQUIRE(s.deviations.size() >= 2);
      CHECK(s.deviations[0].segment == Segment::kUpperArmL);
      CHECK(s.deviations[0].degrees <= -20);
      CHECK(s.deviations[1].segment == Segment::kUpperArmR);
      CHECK(s.deviations[1].degrees <= -20);
    } else {
      CHECK(s.pose.score >= 85);
    }
  }
}

TEST_CASE("real: a 20-degree fault added to real motion is found and named") {
  SyntheticPlayerOptions o;
  JointFault low;
  low.segment = Segment::kUpperArmL;
  low.joint_angle = 0;  // elevation
  low.degrees = -20;
  low.in_segments = {1, 2};  // into raised arms and on: full at raised arms
  o.faults = {low};
  JointFault knee;
  knee.segment = Segment::kShankR;
  knee.joint_angle = 0;
  knee.degrees = 20;
  knee.in_segments = {5, 6};  // into chaturanga and on
  o.faults.push_back(knee);
  const Take player = MakeSyntheticPlayer(CmuRound(1), o);
  auto fb = ComputeFeedback(CmuRound(1), player);
  REQUIRE(fb.ok());
  const auto said = [&](std::uint32_t k, const std::string& text) {
    for (const JointDeviation& d : fb->segments[k - 1].deviations) {
      if (DeviationText(d) == text) return true;
    }
    return false;
  };
  CAPTURE(FeedbackTable(*fb));
  CHECK(said(1, "left arm 20 degrees low"));
  CHECK(said(5, "right knee bent 20 degrees too far"));
  for (std::uint32_t k : {4u, 8u, 10u}) CHECK(fb->segments[k - 1].deviations.empty());
}

TEST_CASE(
    "real: a skipped pose, or one limb 50 degrees off, scores at most 50, and the session at most "
    "85") {
  Take skipped = CmuRound(1);
  skipped.info.skipped_milestones = {7};
  auto a = ComputeFeedback(CmuRound(1), skipped);
  REQUIRE(a.ok());
  CHECK(a->segments[6].score <= 50);
  CHECK(a->segments[6].pose.score <= 50);
  CHECK(a->overall.score <= 85);
  for (const SegmentFeedback& s : a->segments) {
    if (s.index != 7) CHECK(s.score > 99);
  }

  SyntheticPlayerOptions o;
  JointFault arm;
  arm.segment = Segment::kUpperArmL;
  arm.axis = {1, 0, 0};
  arm.degrees = 50;
  arm.in_segments = {2};  // raised arms to the forward fold
  o.faults = {arm};
  auto b = ComputeFeedback(CmuRound(1), MakeSyntheticPlayer(CmuRound(1), o));
  REQUIRE(b.ok());
  CAPTURE(FeedbackTable(*b));
  CHECK(b->segments[1].pose.score <= 50);
  CHECK(b->segments[1].score <= 50);
  CHECK(b->overall.score <= 85);
}

TEST_CASE("real: sun-salutation-a ships round 1 as its expert, the poses taken from it exactly") {
  auto routine = BuiltinRoutine("sun-salutation-a");
  REQUIRE(routine.ok());
  auto expert = BuiltinExpertTake("sun-salutation-a");
  REQUIRE(expert.ok());
  CHECK(expert->info.routine == "sun-salutation-a");
  REQUIRE(routine->milestones.size() == kCmuMilestones);
  // The shipped take is what the import, the standing reset and the cut make of the recording in
  // tests/data: the same frames to the bit's noise.
  const Take& round = CmuRound(1);
  REQUIRE(expert->frames.size() == round.frames.size());
  for (std::size_t f = 0; f < round.frames.size(); ++f) {
    CHECK(expert->frames[f].milestone == round.frames[f].milestone);
    CHECK(expert->frames[f].time_s == Approx(round.frames[f].time_s).margin(1e-9));
    for (Segment s : kAllSegments) {
      if (GeodesicAngleDeg(expert->frames[f].pose[Index(s)], round.frames[f].pose[Index(s)]) >
          1e-6) {
        FAIL("frame " << f << " segment " << SegmentName(s) << " differs from the recording");
      }
    }
  }
  // Each milestone's pose is its marker's frame; the file's rounded angles say the same pose.
  const auto at = MilestoneFrames(*expert);
  REQUIRE(at.ok());
  auto file = ParseRoutine(BuiltinRoutineText("sun-salutation-a"), "sun-salutation-a.routine");
  REQUIRE(file.ok());
  for (std::size_t k = 0; k < kCmuMilestones; ++k) {
    CAPTURE(routine->milestones[k].id);
    for (Segment s : kAllSegments) {
      CHECK(GeodesicAngleDeg(routine->milestones[k].pose[Index(s)],
                             expert->frames[(*at)[k]].pose[Index(s)]) < 1e-9);
    }
    // Rounded to the degree, and the knees' and elbows' turns off their hinge left out (the
    // capture's joints turn a little every way): the same pose within the gate's tolerance.
    for (double e : PoseErrorsDeg(file->milestones[k].pose, routine->milestones[k].pose)) {
      CHECK(e < routine->milestones[k].gate.tolerance_deg + 5);
    }
  }
  CHECK(GatedPlayback::Create(*expert, *routine).ok());
}

TEST_CASE("real: a live player following the recorded expert holds every milestone") {
  const Routine routine = *BuiltinRoutine("sun-salutation-a");
  const Take expert = *BuiltinExpertTake("sun-salutation-a");
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    LivePlayerOptions o;
    o.noise_deg = 0.5;
    o.deviation_deg = 8;
    o.seed = seed;
    const LiveRun run = RunLive(expert, routine, o);
    REQUIRE(run.finished);
    CHECK(run.take.info.skipped_milestones.empty());
    for (double w : run.wait_s) CHECK(w < 3.0);
    FeedbackOptions options;
    options.wait_s = run.wait_s;
    for (const Milestone& m : routine.milestones) options.gate_hold_s.push_back(m.gate.hold_s);
    auto fb = ComputeFeedback(expert, run.take, options);
    REQUIRE(fb.ok());
    CAPTURE(seed, FeedbackTable(*fb));
    CHECK(fb->overall.pose_score >= 90);
    CHECK(fb->overall.score >= 85);
  }
}

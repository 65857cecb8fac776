#include "emotion/routine.h"

#include <algorithm>
#include <catch2/catch.hpp>

using namespace emotion;
using Catch::Detail::Approx;

namespace {

const Routine& Sun() {
  static const Routine r = [] {
    auto parsed = BuiltinRoutine("sun-salutation");
    REQUIRE(parsed.ok());
    return *parsed;
  }();
  return r;
}

BodyPoints PointsOf(const Pose& relative, const BodyDimensions& b) {
  const Pose g = ToGlobal(relative);
  return ForwardKinematics(g, b, GroundedRoot(g, b));
}

Vec3 Wrist(const BodyPoints& p, bool left) {
  return p.distal[Index(left ? Segment::kForearmL : Segment::kForearmR)];
}
Vec3 Ankle(const BodyPoints& p, bool left) {
  return p.distal[Index(left ? Segment::kShankL : Segment::kShankR)];
}
Vec3 Hip(const BodyPoints& p) { return p.proximal[Index(Segment::kPelvis)]; }
Vec3 Shoulders(const BodyPoints& p) { return p.distal[Index(Segment::kChest)]; }

}  // namespace

TEST_CASE("The sun salutation has its twelve poses in the seed's order") {
  const std::vector<std::string> ids = {"prayer",
                                        "raised-arms",
                                        "standing-forward-bend",
                                        "low-lunge-right-back",
                                        "plank",
                                        "eight-limbed-salute",
                                        "cobra",
                                        "downward-dog",
                                        "low-lunge-right-forward",
                                        "standing-forward-bend-10",
                                        "raised-arms-11",
                                        "prayer-12"};
  REQUIRE(Sun().milestones.size() == 12);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    CHECK(Sun().milestones[i].id == ids[i]);
    CHECK(Sun().milestones[i].number == i + 1);
    CHECK_FALSE(Sun().milestones[i].instruction.empty());
    CHECK_FALSE(Sun().milestones[i].encouragement.empty());
  }
  CHECK(Sun().milestones[9].title == Sun().milestones[2].title);
  CHECK(Sun().milestones[0].gate.tolerance_deg == 15.0);
  CHECK(Sun().milestones[0].gate.hold_s == 1.0);
}

TEST_CASE("The poses look like the poses (geometry of a 1.75 m body)") {
  const BodyDimensions b = BodyDimensions::ForHeight(1.75);
  const auto& m = Sun().milestones;
  const double floor_tol = 0.12;  // a wrist or ankle this close to the floor touches it

  SECTION("prayer: standing, wrists together in front of the chest") {
    const auto p = PointsOf(m[0].pose, b);
    CHECK(Hip(p).z > 0.85);
    CHECK(glm::length(Wrist(p, true) - Wrist(p, false)) < 0.10);
    CHECK(Wrist(p, true).x > 0.1);
    CHECK(Wrist(p, true).z == Approx(1.2).margin(0.1));
  }
  SECTION("raised arms: wrists above the head, reaching slightly back") {
    const auto p = PointsOf(m[1].pose, b);
    CHECK(Wrist(p, true).z > Shoulders(p).z + 0.45);
    CHECK(Wrist(p, true).x < 0);
  }
  SECTION("standing forward bend: legs straight, hands on the floor beside the feet") {
    const auto p = PointsOf(m[2].pose, b);
    CHECK(Hip(p).z > 0.85);
    CHECK(Shoulders(p).z < Hip(p).z - 0.2);
    CHECK(Wrist(p, true).z < floor_tol);
    CHECK(std::abs(Wrist(p, true).x - Ankle(p, true).x) < 0.3);
  }
  SECTION("low lunge, right leg back: left foot forward, right knee down, hands on the floor") {
    const auto p = PointsOf(m[3].pose, b);
    CHECK(Ankle(p, true).x > Hip(p).x);                      // left foot in front
    CHECK(Ankle(p, false).x < Hip(p).x - 0.4);               // right foot far back
    CHECK(p.distal[Index(Segment::kThighR)].z < floor_tol);  // right knee on the floor
    CHECK(Wrist(p, true).z < floor_tol + 0.05);
  }
  SECTION("plank: one straight line, hands under the shoulders") {
    const auto p = PointsOf(m[4].pose, b);
    CHECK(Wrist(p, true).z < floor_tol);
    CHECK(std::abs(Wrist(p, true).x - Shoulders(p).x) < 0.1);
    const Vec3 a = Ankle(p, true), s = Shoulders(p), h = Hip(p);
    const Vec3 line = glm::normalize(s - a);
    const double off_line = glm::length((h - a) - line * glm::dot(h - a, line));
    CHECK(off_line < 0.05);
  }
  SECTION("eight-limbed salute: chest low, hips higher than shoulders, knees down") {
    const auto p = PointsOf(m[5].pose, b);
    CHECK(Shoulders(p).z < 0.2);
    CHECK(Hip(p).z > Shoulders(p).z + 0.1);
    CHECK(p.distal[Index(Segment::kThighL)].z < floor_tol);
  }
  SECTION("cobra: legs on the floor, chest lifted above the hips, hands under the shoulders") {
    const auto p = PointsOf(m[6].pose, b);
    CHECK(Hip(p).z < 0.15);
    CHECK(Ankle(p, true).z < floor_tol + 0.05);
    CHECK(Shoulders(p).z > Hip(p).z + 0.25);
    CHECK(std::abs(Wrist(p, true).x - Shoulders(p).x) < 0.1);
  }
  SECTION("downward dog: hips the highest point, hands and feet on the floor") {
    const auto p = PointsOf(m[7].pose, b);
    for (Segment s : kAllSegments) CHECK(p.distal[Index(s)].z <= Hip(p).z + 0.2);
    CHECK(Hip(p).z > 0.6);
    CHECK(Wrist(p, true).z < floor_tol);
    CHECK(Ankle(p, true).z < floor_tol);
    CHECK(Wrist(p, true).x - Ankle(p, true).x > 0.8);
  }
  SECTION("pose 9 is pose 4 mirrored: right foot forward") {
    const auto p = PointsOf(m[8].pose, b);
    CHECK(Ankle(p, false).x > Hip(p).x);
    CHECK(Ankle(p, true).x < Hip(p).x - 0.4);
  }
  SECTION("poses 10 to 12 repeat 3, 2, 1") {
    for (auto [late, early] : {std::pair{9, 2}, {10, 1}, {11, 0}}) {
      for (std::size_t i = 0; i < kSegmentCount; ++i) {
        CHECK(GeodesicAngleDeg(m[late].pose[i], m[early].pose[i]) < 1e-9);
      }
    }
  }
}

TEST_CASE("The expert take: 100 Hz, milestones marked in order on the first frame of each hold") {
  const Take t = MakeExpertTake(Sun());
  CHECK(t.info.rate_hz == 100.0);
  CHECK(t.info.routine == "sun-salutation");
  auto at = MilestoneFrames(t);
  REQUIRE(at.ok());
  REQUIRE(at->size() == 12);
  for (std::size_t k = 0; k < 12; ++k) {
    const Frame& f = t.frames[(*at)[k]];
    for (std::size_t i = 0; i < kSegmentCount; ++i) {
      REQUIRE(GeodesicAngleDeg(f.pose[i], Sun().milestones[k].pose[i]) < 1e-9);
    }
    // Held: the pose stays for hold_s.
    const Frame& later = t.frames[(*at)[k] + 150];
    CHECK(GeodesicAngleDeg(later.pose[Index(Segment::kChest)], f.pose[Index(Segment::kChest)]) <
          1e-9);
  }
  for (std::size_t i = 1; i < t.frames.size(); ++i) {
    REQUIRE(t.frames[i].time_s - t.frames[i - 1].time_s == Approx(0.01));
  }
}

TEST_CASE("Transitions are minimum jerk: smooth start and stop, no jumps") {
  CHECK(MinimumJerk(0) == 0);
  CHECK(MinimumJerk(1) == 1);
  CHECK(MinimumJerk(0.5) == Approx(0.5));
  // Zero velocity at both ends: the first step is much smaller than the middle one.
  CHECK(MinimumJerk(0.01) < 0.001);
  const Take t = MakeExpertTake(Sun());
  double max_step = 0;
  for (std::size_t i = 1; i < t.frames.size(); ++i) {
    for (std::size_t j = 0; j < kSegmentCount; ++j) {
      max_step = std::max(max_step, GeodesicAngleDeg(t.frames[i - 1].pose[j], t.frames[i].pose[j]));
    }
  }
  CHECK(max_step < 2.5);  // degrees per 10 ms: under 250 deg/s, a brisk human limb speed
}

TEST_CASE("Routine parse errors say the file, line and what was wrong") {
  auto check = [](const std::string& text, const std::string& expected) {
    auto r = ParseRoutine(text, "t.routine");
    REQUIRE_FALSE(r.ok());
    CHECK(r.status().message() == expected);
  };
  check("routine r\nmilestone a\n  elbw_l flexion 3\n",
        "t.routine:3: unknown joint or setting 'elbw_l' (joints: pelvis, trunk, shoulder_l, "
        "shoulder_r, elbow_l, elbow_r, hip_l, hip_r, knee_l, knee_r)");
  check("routine r\nmilestone a\n  knee_l bend 3\n",
        "t.routine:3: joint knee_l has no angle 'bend' (it has: flexion)");
  check("routine r\nmilestone a\n  knee_l flexion x\n",
        "t.routine:3: angle knee_l flexion wants degrees from -360 to 360, not 'x'");
  check("routine r\nmilestone a\ntolerance_deg -1\n",
        "t.routine:3: tolerance_deg wants a number from 0 to 180, not '-1'");
  check("routine r\nmilestone a\n  like b\n",
        "t.routine:3: `like` names 'b', which is not an earlier milestone");
  check("milestone a\n", "t.routine: no `routine ID` line");
  check("routine r\n", "t.routine: no milestones");
  check("routine r\nmilestone a\nweight head 1\n",
        "t.routine:3: `weight` names an unknown segment 'head'");
}

TEST_CASE("A routine whose expert take would be too long is refused before anything is built") {
  // Within every per-line bound (1000 Hz, 60 s moves and holds), 16 milestones make 1.9 million
  // frames: what an upload could otherwise make the server build in memory.
  std::string text = "routine long\nrate_hz 1000\nmove_s 60\nhold_s 60\n";
  for (int i = 0; i < 16; ++i) text += "milestone m" + std::to_string(i) + "\n";
  auto r = ParseRoutine(text, "long.routine");
  REQUIRE_FALSE(r.ok());
  CHECK(r.status().message() ==
        "long.routine: the expert take would have 1920984 frames (1920 s at 1000 Hz); at most "
        "180000 (30 minutes at 100 Hz): shorten the moves and holds, or lower rate_hz");

  // Inside: 14 milestones of two minutes at 100 Hz, 168 086 frames.
  std::string inside = "routine ok\nstart_hold_s 1\nmove_s 60\nhold_s 60\n";
  for (int i = 0; i < 14; ++i) inside += "milestone m" + std::to_string(i) + "\n";
  auto ok = ParseRoutine(inside, "ok.routine");
  REQUIRE(ok.ok());
  CHECK(ExpertTakeFrames(*ok) == 168086);
  CHECK(MakeExpertTake(*ok).frames.size() == ExpertTakeFrames(*ok));
}

TEST_CASE("ExpertTakeFrames counts what MakeExpertTake makes") {
  auto sun = BuiltinRoutine("sun-salutation");
  REQUIRE(sun.ok());
  CHECK(MakeExpertTake(*sun).frames.size() == ExpertTakeFrames(*sun));
  auto r = ParseRoutine(
      "routine r\nrate_hz 7\nstart_hold_s 0.01\nmilestone a\n  move_s 0.01\n"
      "  hold_s 0.3\nmilestone b\n",
      "t");
  REQUIRE(r.ok());
  CHECK(MakeExpertTake(*r).frames.size() == ExpertTakeFrames(*r));
}

TEST_CASE("Routine settings: defaults, per-milestone overrides, weights") {
  auto r = ParseRoutine(
      "routine r\ntolerance_deg 20\nmilestone a\n  gate_hold_s 2\n  weight pelvis 0\n"
      "  knee_l flexion 90\nmilestone b\n  tolerance_deg 10\n",
      "t");
  REQUIRE(r.ok());
  CHECK(r->milestones[0].gate.tolerance_deg == 20);
  CHECK(r->milestones[0].gate.hold_s == 2);
  CHECK(r->milestones[0].gate.weights[Index(Segment::kPelvis)] == 0);
  CHECK(r->milestones[1].gate.tolerance_deg == 10);
  CHECK(r->milestones[1].gate.hold_s == 1.0);
  CHECK(r->milestones[1].gate.weights[Index(Segment::kPelvis)] == 1);
  CHECK(GeodesicAngleDeg(r->milestones[0].pose[Index(Segment::kShankL)], Identity()) == Approx(90));
  CHECK(BuiltinRoutine("nope").status().code() == ErrorCode::kNotFound);
}

#include "emotion/skeleton.h"

#include <catch2/catch.hpp>
#include <random>
#include <set>

using namespace emotion;
using Catch::Detail::Approx;

namespace {

Pose RandomPose(std::mt19937& rng) {
  std::normal_distribution<double> n;
  Pose p;
  for (Quat& q : p) q = glm::normalize(Quat(n(rng), n(rng), n(rng), n(rng)));
  return p;
}

}  // namespace

TEST_CASE("The canonical order and the parent tree") {
  CHECK(SegmentName(Segment::kPelvis) == "pelvis");
  CHECK(SegmentName(Segment::kShankR) == "shank_r");
  CHECK_FALSE(Parent(Segment::kPelvis).has_value());
  CHECK(*Parent(Segment::kChest) == Segment::kPelvis);
  CHECK(*Parent(Segment::kUpperArmL) == Segment::kChest);
  CHECK(*Parent(Segment::kForearmR) == Segment::kUpperArmR);
  CHECK(*Parent(Segment::kThighL) == Segment::kPelvis);
  CHECK(*Parent(Segment::kShankL) == Segment::kThighL);
  std::set<std::string_view> names;
  for (Segment s : kAllSegments) {
    names.insert(SegmentName(s));
    CHECK(*SegmentFromName(SegmentName(s)) == s);
    if (auto p = Parent(s)) CHECK(Index(*p) < Index(s));  // parents come first
    CHECK(Mirror(Mirror(s)) == s);
  }
  CHECK(names.size() == kSegmentCount);
  CHECK_FALSE(SegmentFromName("head").has_value());
}

TEST_CASE("Global and relative poses convert both ways") {
  std::mt19937 rng(5);
  for (int i = 0; i < 200; ++i) {
    const Pose global = RandomPose(rng);
    const Pose back = ToGlobal(ToRelative(global));
    for (std::size_t j = 0; j < kSegmentCount; ++j) {
      REQUIRE(GeodesicAngleDeg(global[j], back[j]) < 1e-9);
    }
    const Pose rel = RandomPose(rng);
    const Pose rel_back = ToRelative(ToGlobal(rel));
    for (std::size_t j = 0; j < kSegmentCount; ++j) {
      REQUIRE(GeodesicAngleDeg(rel[j], rel_back[j]) < 1e-9);
    }
  }
}

TEST_CASE("Relative orientation is parent^-1 * child") {
  Pose global = IdentityPose();
  global[Index(Segment::kPelvis)] = RotZDeg(90);
  global[Index(Segment::kChest)] = RotZDeg(90) * RotYDeg(30);  // bent forward 30 deg
  const Pose rel = ToRelative(global);
  CHECK(GeodesicAngleDeg(rel[Index(Segment::kChest)], RotYDeg(30)) == Approx(0).margin(1e-9));
  CHECK(GeodesicAngleDeg(rel[Index(Segment::kPelvis)], RotZDeg(90)) == Approx(0).margin(1e-9));
}

TEST_CASE("Origin pose geometry: upright, arms out level, legs straight") {
  const BodyDimensions b = BodyDimensions::ForHeight(1.80);
  const Vec3 root = GroundedRoot(IdentityPose(), b);
  const BodyPoints pts = ForwardKinematics(IdentityPose(), b, root);
  // Standing on the floor: ankles at ankle height, the shoulders at about 0.82 of body height.
  CHECK(pts.distal[Index(Segment::kShankL)].z == Approx(b.ankle_height));
  CHECK(pts.distal[Index(Segment::kChest)].z == Approx(0.818 * 1.80).epsilon(0.01));
  // Left hand out to +Y at shoulder height.
  const Vec3 wrist_l = pts.distal[Index(Segment::kForearmL)];
  CHECK(wrist_l.y == Approx(b.shoulder_half + b.upper_arm + b.forearm));
  CHECK(wrist_l.z == Approx(pts.distal[Index(Segment::kChest)].z));
  CHECK(pts.distal[Index(Segment::kForearmR)].y == Approx(-wrist_l.y));
}

TEST_CASE("Mirroring swaps sides and reflects geometry across the sagittal plane") {
  std::mt19937 rng(9);
  const BodyDimensions b = BodyDimensions::ForHeight(1.7);
  for (int i = 0; i < 50; ++i) {
    const Pose rel = RandomPose(rng);
    const BodyPoints a = ForwardKinematics(ToGlobal(rel), b, Vec3(0));
    const BodyPoints m = ForwardKinematics(ToGlobal(MirrorPose(rel)), b, Vec3(0));
    for (Segment s : kAllSegments) {
      const Vec3 p = a.distal[Index(s)];
      const Vec3 q = m.distal[Index(Mirror(s))];
      REQUIRE(glm::length(Vec3(p.x, -p.y, p.z) - q) < 1e-9);
    }
  }
}

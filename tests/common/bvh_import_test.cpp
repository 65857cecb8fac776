// BVH import (docs/take-format.md, "BVH in"): our own export read back, channel orders, the
// resampling, the hinge estimate, a real recording, and the errors of a bad file.
#include "emotion/bvh_import.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "emotion/joint_angles.h"
#include "emotion/take_bvh.h"
#include "real_motion.h"
#include "sun_salutation.h"

namespace emotion {
namespace {

using Rotations =
    std::array<std::array<double, 3>, kSegmentCount>;  // per segment, in channel order

// A T-pose skeleton named as our own export names its joints, arms along BVH +-X, legs down -Y,
// every joint with the three rotation channels `order` ("Zrotation Yrotation Xrotation"), the root
// also with positions; frames as given.
std::string TPoseBvh(const std::string& order, const std::vector<Rotations>& frames,
                     const std::string& frame_time = "0.01") {
  std::ostringstream b;
  const std::string ch = "CHANNELS 3 " + order + "\n";
  b << "HIERARCHY\nROOT pelvis\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
    << order << "\n"
    << " JOINT chest\n {\n  OFFSET 0 10 0\n  " << ch;
  for (const char* side : {"l", "r"}) {
    const int x = side[0] == 'l' ? 1 : -1;
    b << "  JOINT upper_arm_" << side << "\n  {\n   OFFSET " << 15 * x << " 30 0\n   " << ch
      << "   JOINT forearm_" << side << "\n   {\n    OFFSET " << 25 * x << " 0 0\n    " << ch
      << "    End Site\n    {\n     OFFSET " << 25 * x << " 0 0\n    }\n   }\n  }\n";
  }
  b << " }\n";
  for (const char* side : {"l", "r"}) {
    const int x = side[0] == 'l' ? 1 : -1;
    b << " JOINT thigh_" << side << "\n {\n  OFFSET " << 8 * x << " 0 0\n  " << ch
      << "  JOINT shank_" << side << "\n  {\n   OFFSET 0 -40 0\n   " << ch
      << "   End Site\n   {\n    OFFSET 0 -40 0\n   }\n  }\n }\n";
  }
  b << "}\nMOTION\nFrames: " << frames.size() << "\nFrame Time: " << frame_time << "\n";
  for (const Rotations& f : frames) {
    b << "0 90 0";
    for (const auto& joint : f) b << " " << joint[0] << " " << joint[1] << " " << joint[2];
    b << "\n";
  }
  return b.str();
}

Rotations Still() { return Rotations{}; }

BvhImportOptions Options(const char* skeleton, double rate_hz = 100) {
  BvhImportOptions o;
  if (skeleton) o.skeleton = *BuiltInBvhSkeleton(skeleton);
  o.rate_hz = rate_hz;
  o.info.recorded_at = "2026-12-23T10:00:00Z";
  return o;
}

// A rotation of `deg` about a BVH axis ('X', 'Y', 'Z'), in our axes (docs/conventions.md §8:
// BVH X is our Y, BVH Y our Z, BVH Z our X).
Quat BvhAxisRotation(char axis, double deg) {
  return axis == 'X' ? RotYDeg(deg) : axis == 'Y' ? RotZDeg(deg) : RotXDeg(deg);
}

// The 1-based number of the first line that holds `needle`.
std::size_t LineOf(const std::string& text, const std::string& needle) {
  const std::size_t at = text.find(needle);
  REQUIRE(at != std::string::npos);
  return 1 + static_cast<std::size_t>(
                 std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

std::string ErrorOf(const std::string& text, const BvhImportOptions& options = Options("emotion")) {
  auto take = TakeFromBvh(text, "x.bvh", options);
  REQUIRE_FALSE(take.ok());
  return take.status().message();
}

double TiltFromUprightDeg(const Quat& global) {
  const Vec3 up = Rotate(global, Vec3(0, 0, 1));
  return std::acos(std::clamp(up.z, -1.0, 1.0)) * kDegPerRad;
}

TEST_CASE("BVH import reads our own export back to the same orientations") {
  const Take& expert = testing::SunExpert();
  const std::string text = TakeToBvh(expert);
  BvhImportReport report;
  auto back = TakeFromBvh(text, "expert.bvh", Options("emotion", expert.info.rate_hz), &report);
  REQUIRE(back.ok());
  REQUIRE(back->frames.size() == expert.frames.size());
  CHECK_FALSE(report.dropped_rest_frame);
  for (const BvhHinge& h : report.hinges) {  // every hinge bends; its axis is found to be ours
    CHECK(h.estimated);
    CHECK(h.turn_deg == Approx(0).margin(1e-6));
  }
  double worst = 0;
  for (std::size_t i = 0; i < expert.frames.size(); ++i) {
    REQUIRE(back->frames[i].time_s == Approx(expert.frames[i].time_s).margin(1e-9));
    for (Segment s : kAllSegments) {
      worst = std::max(
          worst, GeodesicAngleDeg(back->frames[i].pose[Index(s)], expert.frames[i].pose[Index(s)]));
    }
  }
  CHECK(worst < 1e-4);
  CHECK(back->info.source == "bvh:expert.bvh");
  CHECK(back->info.rate_hz == expert.info.rate_hz);
}

TEST_CASE("BVH import picks the built-in skeleton by the joint names") {
  BvhImportReport report;
  REQUIRE(TakeFromBvh(TakeToBvh(testing::SunExpert()), "e.bvh", Options(nullptr), &report).ok());
  CHECK(report.skeleton == "emotion");
  CHECK(report.detected);
  const auto emotion = BuiltInBvhSkeleton("emotion");
  REQUIRE(emotion.ok());
  for (Segment s : kAllSegments) {
    CHECK(emotion->joints[Index(s)] == std::vector<std::string>{std::string(SegmentName(s))});
  }
  CHECK(BuiltInBvhSkeleton("mixamo")->joints[Index(Segment::kChest)] ==
        std::vector<std::string>{"mixamorig:Spine2", "Spine2"});
}

TEST_CASE("BVH import composes rotation channels in the order listed, for every order") {
  std::string axes = "XYZ";
  do {
    std::string order;
    for (char a : axes) order += std::string(order.empty() ? "" : " ") + a + "rotation";
    Rotations r = Still();
    r[Index(Segment::kPelvis)] = {30.5, -20.25, 50.75};
    r[Index(Segment::kChest)] = {10.5, 5.25, -15.75};
    r[Index(Segment::kUpperArmL)] = {-40.5, 12.5, 7.25};
    auto take = TakeFromBvh(TPoseBvh(order, {r, r}), "orders.bvh", Options("emotion"));
    REQUIRE(take.ok());
    for (Segment s : {Segment::kPelvis, Segment::kChest, Segment::kUpperArmL}) {
      const auto& v = r[Index(s)];
      const Quat expected = BvhAxisRotation(axes[0], v[0]) * BvhAxisRotation(axes[1], v[1]) *
                            BvhAxisRotation(axes[2], v[2]);
      INFO(order << ", " << SegmentName(s));
      CHECK(GeodesicAngleDeg(take->frames[0].pose[Index(s)], expected) < 1e-9);
    }
  } while (std::next_permutation(axes.begin(), axes.end()));
}

TEST_CASE("BVH import resamples 120 Hz to 100 Hz, slerping between the frames around each time") {
  std::vector<Rotations> frames;
  std::vector<double> yaw;  // the pelvis's turn about BVH Y, which is our Z
  for (int i = 0; i < 13; ++i) {
    yaw.push_back(0.5 * i * i);
    Rotations r = Still();
    r[Index(Segment::kPelvis)] = {0, yaw.back(), 0};
    frames.push_back(r);
  }
  const std::string text =
      TPoseBvh("Zrotation Yrotation Xrotation", frames, "0.008333333333333333");

  auto at100 = TakeFromBvh(text, "120.bvh", Options("emotion", 100));
  REQUIRE(at100.ok());
  REQUIRE(at100->frames.size() == 11);  // 0.1 s
  CHECK(at100->info.rate_hz == 100);
  for (std::size_t j = 0; j < at100->frames.size(); ++j) {
    CHECK(at100->frames[j].time_s == static_cast<double>(j) / 100);
    const double u = 1.2 * static_cast<double>(j);
    const auto i = static_cast<std::size_t>(std::floor(u + 1e-9));
    const double f = u - static_cast<double>(i);
    const double expected = i + 1 < yaw.size() ? yaw[i] + f * (yaw[i + 1] - yaw[i]) : yaw[i];
    CHECK(TwistHeadingDeg(at100->frames[j].pose[Index(Segment::kPelvis)]) ==
          Approx(expected).margin(1e-6));
  }

  auto at240 = TakeFromBvh(text, "120.bvh", Options("emotion", 240));
  REQUIRE(at240.ok());
  REQUIRE(at240->frames.size() == 25);
  for (std::size_t j = 1; j < at240->frames.size(); j += 2) {  // halfway between two BVH frames
    const double halfway = 0.5 * (yaw[j / 2] + yaw[j / 2 + 1]);
    CHECK(TwistHeadingDeg(at240->frames[j].pose[Index(Segment::kPelvis)]) ==
          Approx(halfway).margin(1e-6));
  }
}

TEST_CASE("BVH import drops a first frame that is a converter's rest pose, and only that") {
  Rotations moving = Still();
  moving[Index(Segment::kThighL)] = {-20.5, 3.25, 1.5};
  BvhImportReport report;
  auto take = TakeFromBvh(TPoseBvh("Zrotation Yrotation Xrotation", {Still(), moving, moving}),
                          "r.bvh", Options("emotion"), &report);
  REQUIRE(take.ok());
  CHECK(report.dropped_rest_frame);
  CHECK(report.bvh_frames == 3);
  CHECK(take->frames.size() == 2);
  CHECK(GeodesicAngleDeg(take->frames[0].pose[Index(Segment::kThighL)], Identity()) > 20);

  Rotations near = Still();
  near[Index(Segment::kThighL)] = {1.5, 0, 0};  // whole degrees first, but no jump: real motion
  take = TakeFromBvh(TPoseBvh("Zrotation Yrotation Xrotation", {Still(), near}), "r.bvh",
                     Options("emotion"), &report);
  REQUIRE(take.ok());
  CHECK_FALSE(report.dropped_rest_frame);
  CHECK(take->frames.size() == 2);
}

TEST_CASE("BVH import finds a hinge that bends about another axis and reads it as pure flexion") {
  // Both elbows bend the forearm upward, about BVH Z (forward), where ours bends it forward.
  std::vector<Rotations> frames;
  std::vector<double> bend;
  for (int k = 0; k < 21; ++k) {
    bend.push_back(5.5 + 4 * k);
    Rotations r = Still();
    r[Index(Segment::kForearmL)] = {bend.back(), 0, 0};  // Zrotation first
    r[Index(Segment::kForearmR)] = {-bend.back(), 0, 0};
    frames.push_back(r);
  }
  BvhImportReport report;
  auto take = TakeFromBvh(TPoseBvh("Zrotation Yrotation Xrotation", frames), "hinge.bvh",
                          Options("emotion"), &report);
  REQUIRE(take.ok());
  REQUIRE(take->frames.size() == frames.size());
  CHECK(report.hinges[0].segment == Segment::kForearmL);
  CHECK(report.hinges[0].estimated);
  CHECK(report.hinges[0].turn_deg == Approx(-90).margin(1e-6));
  CHECK(report.hinges[1].turn_deg == Approx(90).margin(1e-6));
  CHECK(report.hinges[0].largest_bend_deg == Approx(85.5));
  CHECK_FALSE(report.hinges[2].estimated);  // the knees do not bend
  CHECK(report.hinges[2].turn_deg == 0);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    for (Segment s : {Segment::kForearmL, Segment::kForearmR}) {
      const Quat& rel = take->frames[k].pose[Index(s)];
      CHECK(JointAnglesOf(s, rel)[0] == Approx(bend[k]).margin(1e-6));
      CHECK(GeodesicAngleDeg(rel, JointRotation(s, {bend[k], 0, 0})) < 1e-6);
    }
    const Pose global = ToGlobal(take->frames[k].pose);
    const Vec3 arm = Rotate(global[Index(Segment::kUpperArmL)], BoneDirection(Segment::kUpperArmL));
    CHECK(glm::length(arm - Vec3(0, 1, 0)) < 1e-9);  // the turn is about the bone: it stays level
  }
}

TEST_CASE("BVH import of the CMU sun salutation shows a person doing it") {
  const auto& cmu = testing::CmuSunSalutation();
  REQUIRE(cmu.take.ok());
  const Take& take = *cmu.take;
  CHECK(cmu.report.skeleton == "cmu");
  CHECK(cmu.report.bvh_frames == 4956);
  CHECK(cmu.report.dropped_rest_frame);
  CHECK(take.DurationS() == Approx(4954.0 / 120).margin(0.02));
  CHECK(take.frames.size() == Approx(41.3 * 100).margin(5));
  CHECK(take.info.routine == "sun-salutation");

  // Standing at the start: trunk upright, arms hanging.
  for (std::size_t i = 0; i < 100; ++i) {
    const Pose& rel = take.frames[i].pose;
    const Pose global = ToGlobal(rel);
    CHECK(TiltFromUprightDeg(global[Index(Segment::kPelvis)]) < 15);
    CHECK(TiltFromUprightDeg(global[Index(Segment::kChest)]) < 15);
    CHECK(JointAnglesOf(Segment::kUpperArmL, rel[Index(Segment::kUpperArmL)])[0] < 40);
    CHECK(JointAnglesOf(Segment::kUpperArmR, rel[Index(Segment::kUpperArmR)])[0] < 40);
  }
  // The forward bend and downward dog of round 1: the pelvis tips forward past 60 degrees.
  double most_tilt = -180;
  for (const Frame& f : take.frames) {
    if (f.time_s < 8 || f.time_s > 20) continue;
    most_tilt =
        std::max(most_tilt, JointAnglesOf(Segment::kPelvis, f.pose[Index(Segment::kPelvis)])[0]);
  }
  CHECK(most_tilt > 60);
  // The OFFSETs' rest pose splays the legs about 20 degrees.
  CHECK(JointAnglesOf(Segment::kThighL, cmu.report.rest_pose[Index(Segment::kThighL)])[1] ==
        Approx(20).margin(3));
  CHECK(JointAnglesOf(Segment::kThighR, cmu.report.rest_pose[Index(Segment::kThighR)])[1] ==
        Approx(20).margin(3));
  // Every hinge bends enough to be found; the two sides mirror each other.
  for (const BvhHinge& h : cmu.report.hinges) CHECK(h.estimated);
  CHECK(cmu.report.hinges[0].turn_deg == Approx(-cmu.report.hinges[1].turn_deg).margin(1));
  CHECK(cmu.report.hinges[2].turn_deg == Approx(-cmu.report.hinges[3].turn_deg).margin(1));
  // The capture's own quirk (tests/data/cmu-144_30/README.md): the elbows never straighten past
  // about 15-19 degrees.
  for (Segment s : {Segment::kForearmL, Segment::kForearmR}) {
    double straightest = 180;
    for (const Frame& f : take.frames) {
      straightest = std::min(straightest, JointAnglesOf(s, f.pose[Index(s)])[0]);
    }
    CHECK(straightest == Approx(17).margin(4));
  }
}

TEST_CASE("BVH import detects the CMU file's skeleton by its joint names") {
  BvhImportReport report;
  auto take = TakeFromBvh(testing::ReadFileText(testing::CmuSunSalutationBvhPath()), "144_30.bvh",
                          Options(nullptr), &report);
  REQUIRE(take.ok());
  CHECK(report.skeleton == "cmu");
  CHECK(report.detected);
}

TEST_CASE("BVH import refuses a bad file, naming the file and the line") {
  const std::string good = TPoseBvh("Zrotation Yrotation Xrotation", {Still(), Still(), Still()});
  const std::size_t first_frame = LineOf(good, "Frame Time:") + 1;

  SECTION("cut short in the frames") {
    const std::string text =
        good.substr(0, good.rfind('\n', good.size() - 2) + 1);  // the last line gone
    CHECK_THAT(ErrorOf(text), Catch::StartsWith("x.bvh:" + std::to_string(first_frame + 1) +
                                                ": the file ends after 2 of the 3 frames"));
  }
  SECTION("cut short in the hierarchy") {
    const std::string text = good.substr(0, good.find("End Site"));
    CHECK_THAT(ErrorOf(text),
               Catch::StartsWith("x.bvh:" + std::to_string(LineOf(good, "End Site")) +
                                 ": the file ends inside joint 'forearm_l' (line " +
                                 std::to_string(LineOf(good, "JOINT forearm_l")) + ")"));
  }
  SECTION("a frame line with one number missing") {
    std::string text = good;
    const std::size_t second = text.find('\n', text.find("Frame Time:"));
    const std::size_t start = text.find('\n', second + 1) + 1;  // the second frame line
    text.erase(start, 2);                                       // "0 "
    CHECK_THAT(ErrorOf(text),
               Catch::StartsWith("x.bvh:" + std::to_string(first_frame + 1) +
                                 ": frame 2 has 32 numbers; the hierarchy's channels want 33"));
  }
  SECTION("a bad channel name") {
    std::string text = good;
    const std::size_t at = text.find("Yrotation", text.find("JOINT chest"));
    text.replace(at, 9, "Yrot");
    CHECK_THAT(ErrorOf(text),
               Catch::StartsWith("x.bvh:" + std::to_string(LineOf(good, "JOINT chest") + 3) +
                                 ": CHANNELS 3 wants 3 channel names") &&
                   Catch::Contains("'Yrot' is not one"));
  }
  SECTION("NaN") {
    std::string text = good;
    text.replace(text.find("0 90 0 0 ", text.find("Frame Time:")), 9, "0 90 0 nan ");
    CHECK_THAT(
        ErrorOf(text),
        Catch::StartsWith("x.bvh:" + std::to_string(first_frame) +
                          ": frame 1, value 4 (pelvis Zrotation) 'nan' is not a finite number"));
  }
  SECTION("an angle out of bounds") {
    std::string text = good;
    text.replace(text.find("0 90 0 0 ", text.find("Frame Time:")), 9, "0 90 0 2e5 ");
    CHECK_THAT(ErrorOf(text), Catch::Contains("is beyond +-100000 degrees"));
  }
  SECTION("a CHANNELS count out of range") {
    std::string text = good;
    text.replace(text.find("CHANNELS 3", text.find("JOINT chest")), 10, "CHANNELS 7");
    CHECK_THAT(ErrorOf(text),
               Catch::StartsWith("x.bvh:" + std::to_string(LineOf(good, "JOINT chest") + 3) +
                                 ": CHANNELS wants a count from 0 to 6, not '7'"));
  }
  SECTION("a frame time out of range") {
    for (const char* t : {"0", "1.5", "nan", "-0.01"}) {
      std::string text = good;
      text.replace(text.find("Frame Time: 0.01"), 16, std::string("Frame Time: ") + t);
      CHECK_THAT(ErrorOf(text),
                 Catch::StartsWith("x.bvh:" + std::to_string(first_frame - 1) + ": Frame Time:"));
    }
  }
  SECTION("more frames than announced") {
    const std::string text = good + good.substr(good.rfind('\n', good.size() - 2) + 1);
    CHECK_THAT(ErrorOf(text), Catch::StartsWith("x.bvh:" + std::to_string(first_frame + 3) +
                                                ": more frame lines"));
  }
  SECTION("two joints of one name") {
    std::string text = good;
    text.replace(text.find("JOINT thigh_r"), 13, "JOINT thigh_l");
    CHECK_THAT(ErrorOf(text),
               Catch::StartsWith("x.bvh:" + std::to_string(LineOf(good, "JOINT thigh_r")) +
                                 ": a second joint named 'thigh_l' (the first is on line " +
                                 std::to_string(LineOf(good, "JOINT thigh_l")) + ")"));
  }
  SECTION("an unknown skeleton") {
    auto missing = BuiltInBvhSkeleton("biped");
    REQUIRE_FALSE(missing.ok());
    CHECK(missing.status().code() == ErrorCode::kNotFound);
    CHECK_THAT(missing.status().message(), Catch::Contains("cmu") && Catch::Contains("rokoko"));
    std::string text = good;
    text.replace(text.find("ROOT pelvis"), 11, "ROOT Becken");
    CHECK_THAT(ErrorOf(text, Options(nullptr)),
               Catch::StartsWith(
                   "x.bvh: no built-in skeleton fits its joint names (the closest: emotion lacks "
                   "'pelvis' (pelvis))") &&
                   Catch::Contains("--skeleton MAP_FILE"));
    CHECK_THAT(ErrorOf(good, Options("mvn")),
               Catch::StartsWith(
                   "x.bvh: skeleton mvn: the file has no joint 'Pelvis' (pelvis), 'T8' (chest)"));
  }
  SECTION("a segment's joint not below its parent's") {
    BvhImportOptions options = Options("emotion");
    std::swap(options.skeleton->joints[Index(Segment::kForearmL)],
              options.skeleton->joints[Index(Segment::kShankL)]);
    CHECK_THAT(
        ErrorOf(good, options),
        Catch::StartsWith(
            "x.bvh: skeleton emotion: forearm_l joint 'shank_l' is not below upper_arm_l joint"));
  }
  SECTION("a take that would be too long") {
    std::vector<Rotations> frames(1001, Still());
    std::string text = TPoseBvh("Zrotation Yrotation Xrotation", frames, "1");
    CHECK_THAT(ErrorOf(text, Options("emotion", 1000)),
               Catch::Contains("would make more than 1000000 frames"));
  }
}

TEST_CASE("BVH import bounds the nesting and the number of joints") {
  std::string deep =
      "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
  for (int i = 1; i <= 300; ++i) deep += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n";
  CHECK_THAT(ErrorOf(deep), Catch::Contains("joints nested deeper than 256"));

  std::string wide = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\n";
  for (int i = 1; i <= 1100; ++i) wide += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n}\n";
  CHECK_THAT(ErrorOf(wide), Catch::Contains("more than 1024 joints"));
}

TEST_CASE("A skeleton map file names a joint per segment, with alternatives and comments") {
  const std::string text =
      "# our rig\n"
      "pelvis Root\nchest UpperChest Chest   # the first the file has\n"
      "upper_arm_l L_Arm\nforearm_l L_Elbow\nupper_arm_r R_Arm\nforearm_r R_Elbow\r\n"
      "thigh_l L_Thigh\nshank_l L_Knee\nthigh_r R_Thigh\n\nshank_r R_Knee";
  auto map = ParseBvhSkeletonMap(text, "rig.map");
  REQUIRE(map.ok());
  CHECK(map->name == "rig.map");
  CHECK(map->joints[Index(Segment::kChest)] == std::vector<std::string>{"UpperChest", "Chest"});
  CHECK(map->joints[Index(Segment::kForearmR)] == std::vector<std::string>{"R_Elbow"});

  // The map reads a file whose joints have other names.
  std::string bvh = TPoseBvh("Zrotation Yrotation Xrotation", {Still()});
  const std::pair<const char*, const char*> renames[] = {
      {"pelvis", "Root"},       {"chest", "Chest"},       {"upper_arm_l", "L_Arm"},
      {"forearm_l", "L_Elbow"}, {"upper_arm_r", "R_Arm"}, {"forearm_r", "R_Elbow"},
      {"thigh_l", "L_Thigh"},   {"shank_l", "L_Knee"},    {"thigh_r", "R_Thigh"},
      {"shank_r", "R_Knee"}};
  for (const auto& [from, to] : renames) {
    bvh.replace(bvh.find(std::string(" ") + from + "\n") + 1, std::strlen(from), to);
  }
  BvhImportOptions options = Options(nullptr);
  options.skeleton = *map;
  BvhImportReport report;
  REQUIRE(TakeFromBvh(bvh, "rig.bvh", options, &report).ok());
  CHECK(report.skeleton == "rig.map");
  CHECK_FALSE(report.detected);
}

TEST_CASE("A bad skeleton map file is refused with its line") {
  auto bad = ParseBvhSkeletonMap("pelvis Hips\nchest Spine1\nforarm_l LeftForeArm\n", "map.txt");
  REQUIRE_FALSE(bad.ok());
  CHECK_THAT(bad.status().message(),
             Catch::StartsWith("map.txt:3: unknown segment 'forarm_l' (segments: pelvis,"));
  bad = ParseBvhSkeletonMap("pelvis Hips\n# two\npelvis Root\n", "map.txt");
  CHECK_THAT(bad.status().message(),
             Catch::StartsWith("map.txt:3: segment pelvis again (first on line 1)"));
  bad = ParseBvhSkeletonMap("pelvis\n", "map.txt");
  CHECK_THAT(bad.status().message(),
             Catch::StartsWith("map.txt:1: segment pelvis wants the name of its BVH joint"));
  bad = ParseBvhSkeletonMap("pelvis Hips\n", "map.txt");
  CHECK_THAT(bad.status().message(), Catch::StartsWith("map.txt: no line for chest, upper_arm_l,"));
}

}  // namespace
}  // namespace emotion

#include "emotion/take_bvh.h"

#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <sstream>

namespace emotion {
namespace {

// A small BVH reader written from the format description, independent of the exporter.
struct BvhJoint {
  std::string name;
  int parent = -1;
  std::array<double, 3> offset{};
  std::vector<std::string> channels;
  int first_channel = 0;  // index of its first value on a motion line
};
struct Bvh {
  std::vector<BvhJoint> joints;
  std::vector<std::array<double, 3>> end_sites;
  int channels = 0;
  long frames = -1;
  double frame_time = -1;
  std::vector<std::vector<double>> motion;
};

class BvhReader {
 public:
  explicit BvhReader(const std::string& text) : in_(text) {}

  Bvh Read() {
    Expect("HIERARCHY");
    Expect("ROOT");
    ReadJoint(-1);
    Expect("MOTION");
    Expect("Frames:");
    in_ >> bvh_.frames;
    Expect("Frame");
    Expect("Time:");
    in_ >> bvh_.frame_time;
    std::string line;
    std::getline(in_, line);  // rest of the Frame Time line
    while (std::getline(in_, line)) {
      std::istringstream values(line);
      std::vector<double> row;
      double v;
      while (values >> v) row.push_back(v);
      if (!values.eof()) FAIL("not a number on motion line: " << line);
      bvh_.motion.push_back(row);
    }
    return bvh_;
  }

 private:
  std::string Word() {
    std::string w;
    in_ >> w;
    return w;
  }
  void Expect(const std::string& word) { REQUIRE(Word() == word); }
  std::array<double, 3> Offset() {
    Expect("OFFSET");
    std::array<double, 3> o{};
    in_ >> o[0] >> o[1] >> o[2];
    REQUIRE(in_.good());
    return o;
  }
  void ReadJoint(int parent) {
    BvhJoint j;
    j.name = Word();
    j.parent = parent;
    Expect("{");
    j.offset = Offset();
    Expect("CHANNELS");
    int n = 0;
    in_ >> n;
    for (int i = 0; i < n; ++i) j.channels.push_back(Word());
    j.first_channel = bvh_.channels;
    bvh_.channels += n;
    const int self = static_cast<int>(bvh_.joints.size());
    bvh_.joints.push_back(j);
    for (std::string w = Word(); w != "}"; w = Word()) {
      if (w == "JOINT") {
        ReadJoint(self);
      } else {
        REQUIRE(w == "End");
        Expect("Site");
        Expect("{");
        bvh_.end_sites.push_back(Offset());
        Expect("}");
      }
    }
  }

  std::istringstream in_;
  Bvh bvh_;
};

using Mat3 = std::array<std::array<double, 3>, 3>;

Mat3 Mul(const Mat3& a, const Mat3& b) {
  Mat3 m{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) m[i][j] += a[i][k] * b[k][j];
  return m;
}

// Elementary rotations of column vectors, angles in degrees, as BVH readers build them.
Mat3 Rx(double deg) {
  const double c = std::cos(deg * kRadPerDeg), s = std::sin(deg * kRadPerDeg);
  return {{{1, 0, 0}, {0, c, -s}, {0, s, c}}};
}
Mat3 Ry(double deg) {
  const double c = std::cos(deg * kRadPerDeg), s = std::sin(deg * kRadPerDeg);
  return {{{c, 0, s}, {0, 1, 0}, {-s, 0, c}}};
}
Mat3 Rz(double deg) {
  const double c = std::cos(deg * kRadPerDeg), s = std::sin(deg * kRadPerDeg);
  return {{{c, -s, 0}, {s, c, 0}, {0, 0, 1}}};
}

// The rotation in BVH axes: column j is the image of BVH axis j. BVH (x, y, z) is our (y, z, x).
Mat3 ExpectedBvhMatrix(const Quat& ours) {
  constexpr int kOurAxis[3] = {1, 2, 0};
  Mat3 m{};
  for (int j = 0; j < 3; ++j) {
    Vec3 e(0);
    e[kOurAxis[j]] = 1;
    const Vec3 image = Rotate(ours, e);
    for (int i = 0; i < 3; ++i) m[i][j] = image[kOurAxis[i]];
  }
  return m;
}

// The rotation a BVH reader builds from a joint's Zrotation Xrotation Yrotation values.
Mat3 MatrixFromMotion(const Bvh& bvh, std::size_t frame, const std::string& joint) {
  for (const BvhJoint& j : bvh.joints) {
    if (j.name != joint) continue;
    const std::size_t first = static_cast<std::size_t>(j.first_channel) + (j.parent < 0 ? 3 : 0);
    const std::vector<double>& row = bvh.motion.at(frame);
    return Mul(Mul(Rz(row.at(first)), Rx(row.at(first + 1))), Ry(row.at(first + 2)));
  }
  FAIL("no joint " << joint);
  return {};
}

void CheckSameMatrix(const Mat3& a, const Mat3& b) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) CHECK(a[i][j] == Approx(b[i][j]).margin(1e-6));
}

Take TakeWithPoses(const std::vector<Pose>& poses, double rate_hz) {
  Take take;
  take.info.rate_hz = rate_hz;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    Frame f;
    f.time_s = static_cast<double>(i) / rate_hz;
    f.pose = poses[i];
    take.frames.push_back(f);
  }
  return take;
}

TEST_CASE("BVH hierarchy follows the skeleton with offsets in centimetres", "[take_bvh]") {
  const BodyDimensions body = BodyDimensions::ForHeight(1.75);
  const std::string text = TakeToBvh(TakeWithPoses({IdentityPose(), IdentityPose()}, 120), body);
  const Bvh bvh = BvhReader(text).Read();

  REQUIRE(bvh.joints.size() == 10);
  for (Segment s : kAllSegments) {
    const BvhJoint& j = bvh.joints[Index(s)];
    CHECK(j.name == SegmentName(s));
    CHECK(j.parent == (Parent(s) ? static_cast<int>(Index(*Parent(s))) : -1));
    if (s == Segment::kPelvis) {
      CHECK(j.channels == std::vector<std::string>{"Xposition", "Yposition", "Zposition",
                                                   "Zrotation", "Xrotation", "Yrotation"});
    } else {
      CHECK(j.channels == std::vector<std::string>{"Zrotation", "Xrotation", "Yrotation"});
    }
  }
  CHECK(bvh.channels == 6 + 9 * 3);
  CHECK(bvh.end_sites.size() == 4);  // the forearms' and shanks' distal ends

  // The left shoulder sits left (BVH +X) and up (BVH +Y) of the lumbar joint.
  const auto& shoulder = bvh.joints[Index(Segment::kUpperArmL)].offset;
  CHECK(shoulder[0] == Approx(body.shoulder_half * 100).margin(1e-6));
  CHECK(shoulder[1] == Approx(body.chest * 100).margin(1e-6));
  CHECK(shoulder[2] == Approx(0).margin(1e-6));
  // The left forearm's end (the wrist) is one forearm length further along BVH +X.
  CHECK(bvh.end_sites[0][0] == Approx(body.forearm * 100).margin(1e-6));

  CHECK(bvh.frames == 2);
  CHECK(bvh.frame_time == Approx(1.0 / 120).epsilon(1e-12));
  REQUIRE(bvh.motion.size() == 2);
  for (const auto& row : bvh.motion) CHECK(row.size() == 33);
  // Standing in the origin pose, the pelvis is a leg length and the ankle height above the floor.
  const auto& root = bvh.motion[0];
  CHECK(root[0] == Approx(0).margin(1e-6));
  CHECK(root[1] == Approx((body.thigh + body.shank + body.ankle_height) * 100).margin(1e-6));
  CHECK(root[2] == Approx(0).margin(1e-6));
}

TEST_CASE("BVH rotations rebuild the pose after the axis change", "[take_bvh]") {
  Pose pose = IdentityPose();
  pose[Index(Segment::kPelvis)] = QuatFromEuler({25, 10, -5});
  pose[Index(Segment::kUpperArmL)] = AxisAngleDeg(glm::normalize(Vec3(1, 2, 3)), 70);
  pose[Index(Segment::kShankR)] = RotYDeg(80);  // knee bent
  // BVH's Z, X and Y axes are our X, Y and Z: this is Rz(30) Rx(90) Ry(20) in BVH axes, the
  // gimbal case of the Z-X-Y decomposition.
  pose[Index(Segment::kForearmR)] = RotXDeg(30) * RotYDeg(90) * RotZDeg(20);
  const Bvh bvh = BvhReader(TakeToBvh(TakeWithPoses({IdentityPose(), pose}, 100))).Read();
  REQUIRE(bvh.motion.size() == 2);

  for (Segment s : kAllSegments) {
    INFO("segment " << SegmentName(s));
    CheckSameMatrix(MatrixFromMotion(bvh, 1, std::string(SegmentName(s))),
                    ExpectedBvhMatrix(pose[Index(s)]));
  }
  CheckSameMatrix(MatrixFromMotion(bvh, 1, "forearm_r"), Mul(Mul(Rz(30), Rx(90)), Ry(20)));
  const std::size_t forearm_r =
      static_cast<std::size_t>(bvh.joints[Index(Segment::kForearmR)].first_channel);
  CHECK(bvh.motion[1][forearm_r + 1] == Approx(90).margin(1e-6));
}

TEST_CASE("BVH frame time follows the take's rate with full precision", "[take_bvh]") {
  for (double rate : {100.0, 60.0, 120.0, 29.97}) {
    const Bvh bvh = BvhReader(TakeToBvh(TakeWithPoses({IdentityPose()}, rate))).Read();
    CHECK(bvh.frame_time == Approx(1.0 / rate).epsilon(1e-15));
    CHECK(bvh.frames == 1);
  }
  const Bvh empty = BvhReader(TakeToBvh(TakeWithPoses({}, 100))).Read();
  CHECK(empty.frames == 0);
  CHECK(empty.motion.empty());
}

}  // namespace
}  // namespace emotion

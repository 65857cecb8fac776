// BVH export. Axis change and angle decomposition: docs/take-format.md ("BVH") and
// docs/conventions.md §8.
#include "emotion/take_bvh.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <vector>

#include "bvh_axes.h"

namespace emotion {
namespace {

constexpr double kCmPerM = 100.0;

using bvh::ToBvh;

struct ZxyDeg {
  double z = 0, x = 0, y = 0;
};

// Angles with R = Rz(z) Rx(x) Ry(y) (column vectors). With c = cos, s = sin that matrix is
//   [ cz cy - sz sx sy   -sz cx   cz sy + sz sx cy ]
//   [ sz cy + cz sx sy    cz cx   sz sy - cz sx cy ]
//   [ -cx sy              sx      cx cy            ]
// so x = asin(R21), z = atan2(-R01, R11), y = atan2(-R20, R22). When cos x vanishes (x = +-90)
// only z + y (or z - y) is defined: y is set to 0 and z = atan2(R10, R00).
ZxyDeg ZxyFromQuat(const Quat& q_in) {
  const Quat q = glm::normalize(q_in);
  const double w = q.w, x = q.x, y = q.y, z = q.z;
  const double r00 = 1 - 2 * (y * y + z * z);
  const double r01 = 2 * (x * y - w * z);
  const double r10 = 2 * (x * y + w * z);
  const double r11 = 1 - 2 * (x * x + z * z);
  const double r20 = 2 * (x * z - w * y);
  const double r21 = 2 * (y * z + w * x);
  const double r22 = 1 - 2 * (x * x + y * y);
  ZxyDeg a;
  const double cos_x = std::hypot(r01, r11);
  a.x = std::atan2(r21, cos_x) * kDegPerRad;
  if (cos_x > 1e-9) {
    a.z = std::atan2(-r01, r11) * kDegPerRad;
    a.y = std::atan2(-r20, r22) * kDegPerRad;
  } else {
    a.z = std::atan2(r10, r00) * kDegPerRad;
    a.y = 0;
  }
  return a;
}

void AppendFixed(std::string& out, double v) {
  char buf[48];
  // Six decimals: micro-degrees and 10 nm; every BVH reader parses plain fixed notation.
  const int n = std::snprintf(buf, sizeof buf, "%.6f", v == 0 ? 0.0 : v);
  out.append(buf, static_cast<std::size_t>(n));
}

void AppendVec(std::string& out, const Vec3& v) {
  AppendFixed(out, v.x);
  out += ' ';
  AppendFixed(out, v.y);
  out += ' ';
  AppendFixed(out, v.z);
}

std::vector<Segment> Children(Segment parent) {
  std::vector<Segment> out;
  for (Segment s : kAllSegments) {
    if (Parent(s) == parent) out.push_back(s);
  }
  return out;
}

// Writes `s` and its subtree; `order` receives the joints in the order their channels appear.
void WriteJoint(std::string& out, Segment s, const BodyDimensions& body, int depth,
                std::vector<Segment>& order) {
  const std::string indent(static_cast<std::size_t>(depth), '\t');
  const bool root = !Parent(s).has_value();
  out += indent + (root ? "ROOT " : "JOINT ") + std::string(SegmentName(s)) + "\n";
  out += indent + "{\n";
  out += indent + "\tOFFSET ";
  AppendVec(out, ToBvh(JointOffset(s, body)) * kCmPerM);
  out += "\n";
  out +=
      indent + (root ? "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                     : "\tCHANNELS 3 Zrotation Xrotation Yrotation\n");
  order.push_back(s);
  const std::vector<Segment> children = Children(s);
  for (Segment c : children) WriteJoint(out, c, body, depth + 1, order);
  if (children.empty()) {
    out += indent + "\tEnd Site\n";
    out += indent + "\t{\n";
    out += indent + "\t\tOFFSET ";
    AppendVec(out, ToBvh(BoneDirection(s) * body.Length(s)) * kCmPerM);
    out += "\n";
    out += indent + "\t}\n";
  }
  out += indent + "}\n";
}

void AppendAngles(std::string& out, const Quat& q_bvh) {
  const ZxyDeg a = ZxyFromQuat(q_bvh);
  out += ' ';
  AppendFixed(out, a.z);
  out += ' ';
  AppendFixed(out, a.x);
  out += ' ';
  AppendFixed(out, a.y);
}

}  // namespace

std::string BvhHeader(std::size_t frame_count, double rate_hz, const BodyDimensions& body) {
  std::string out = "HIERARCHY\n";
  std::vector<Segment> order;
  WriteJoint(out, Segment::kPelvis, body, 0, order);

  out += "MOTION\n";
  out += "Frames: " + std::to_string(frame_count) + "\n";
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, 1.0 / rate_hz, std::chars_format::fixed);
  out += "Frame Time: " + std::string(buf, r.ptr) + "\n";
  return out;
}

void AppendBvhFrames(std::span<const Frame> frames, std::string& out, const BodyDimensions& body) {
  // The joints in the order the hierarchy lists them, which is the order of the channels.
  static const std::vector<Segment> order = [] {
    std::string scratch;
    std::vector<Segment> o;
    WriteJoint(scratch, Segment::kPelvis, BodyDimensions::ForHeight(1.75), 0, o);
    return o;
  }();
  for (const Frame& f : frames) {
    const Pose global = ToGlobal(f.pose);
    AppendVec(out, ToBvh(GroundedRoot(global, body)) * kCmPerM);
    // A BVH joint's rotation is relative to its parent, as a take's orientations are; the root's
    // is its global orientation.
    for (Segment s : order) AppendAngles(out, ToBvh(f.pose[Index(s)]));
    out += "\n";
  }
}

std::string TakeToBvh(const Take& take, const BodyDimensions& body) {
  std::string out = BvhHeader(take.frames.size(), take.info.rate_hz, body);
  AppendBvhFrames(take.frames, out, body);
  return out;
}

}  // namespace emotion

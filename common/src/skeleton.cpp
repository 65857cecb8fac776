#include "emotion/skeleton.h"

#include <algorithm>
#include <limits>

namespace emotion {
namespace {

struct SegmentInfo {
  std::string_view name;
  std::string_view spoken;
  std::optional<Segment> parent;
  Segment mirror;
};

constexpr std::array<SegmentInfo, kSegmentCount> kInfo = {{
    {"pelvis", "pelvis", std::nullopt, Segment::kPelvis},
    {"chest", "chest", Segment::kPelvis, Segment::kChest},
    {"upper_arm_l", "left upper arm", Segment::kChest, Segment::kUpperArmR},
    {"forearm_l", "left forearm", Segment::kUpperArmL, Segment::kForearmR},
    {"upper_arm_r", "right upper arm", Segment::kChest, Segment::kUpperArmL},
    {"forearm_r", "right forearm", Segment::kUpperArmR, Segment::kForearmL},
    {"thigh_l", "left thigh", Segment::kPelvis, Segment::kThighR},
    {"shank_l", "left shank", Segment::kThighL, Segment::kShankR},
    {"thigh_r", "right thigh", Segment::kPelvis, Segment::kThighL},
    {"shank_r", "right shank", Segment::kThighR, Segment::kShankL},
}};

}  // namespace

std::string_view SegmentName(Segment s) { return kInfo[Index(s)].name; }
std::string_view SegmentSpokenName(Segment s) { return kInfo[Index(s)].spoken; }

std::optional<Segment> SegmentFromName(std::string_view name) {
  for (Segment s : kAllSegments) {
    if (kInfo[Index(s)].name == name) return s;
  }
  return std::nullopt;
}

std::string SegmentSetNames(SegmentSet set) {
  std::string out;
  for (Segment s : kAllSegments) {
    if (!set.Has(s)) continue;
    if (!out.empty()) out += ',';
    out += SegmentName(s);
  }
  return out;
}

std::optional<SegmentSet> ParseSegmentSet(std::string_view names, std::string* bad) {
  if (names == "all") return SegmentSet::All();
  SegmentSet set;
  while (!names.empty()) {
    const std::size_t comma = names.find(',');
    const std::string_view name = names.substr(0, comma);
    const auto s = SegmentFromName(name);
    if (!s || set.Has(*s)) {
      if (bad != nullptr) *bad = std::string(name);
      return std::nullopt;
    }
    set.Add(*s);
    names = comma == std::string_view::npos ? std::string_view() : names.substr(comma + 1);
  }
  return set;
}

std::optional<Segment> Parent(Segment s) { return kInfo[Index(s)].parent; }
Segment Mirror(Segment s) { return kInfo[Index(s)].mirror; }

Pose IdentityPose() {
  Pose p;
  p.fill(Identity());
  return p;
}

Pose ToRelative(const Pose& global) {
  Pose rel;
  for (Segment s : kAllSegments) {
    const auto parent = Parent(s);
    rel[Index(s)] = parent ? Relative(global[Index(*parent)], global[Index(s)]) : global[Index(s)];
  }
  return rel;
}

Pose ToGlobal(const Pose& relative) {
  Pose global;
  for (Segment s : kAllSegments) {  // canonical order: parents first
    const auto parent = Parent(s);
    global[Index(s)] = parent ? global[Index(*parent)] * relative[Index(s)] : relative[Index(s)];
  }
  return global;
}

Quat MirrorRotation(const Quat& q) { return Quat(q.w, -q.x, q.y, -q.z); }

Pose MirrorPose(const Pose& relative) {
  Pose out;
  for (Segment s : kAllSegments) out[Index(Mirror(s))] = MirrorRotation(relative[Index(s)]);
  return out;
}

BodyDimensions BodyDimensions::ForHeight(double h) {
  BodyDimensions b;
  b.height = h;
  // Shoulder height 0.818 H and hip (greater trochanter) height 0.530 H give a trunk of 0.288 H,
  // split at the lumbar joint.
  b.pelvis = 0.100 * h;
  b.chest = 0.188 * h;
  b.shoulder_half = 0.110 * h;  // a little inside half the biacromial width (0.259 H)
  b.hip_half = 0.050 * h;
  b.upper_arm = 0.186 * h;
  b.forearm = 0.146 * h;
  b.thigh = 0.245 * h;
  b.shank = 0.246 * h;
  b.ankle_height = 0.039 * h;
  return b;
}

double BodyDimensions::Length(Segment s) const {
  switch (s) {
    case Segment::kPelvis:
      return pelvis;
    case Segment::kChest:
      return chest;
    case Segment::kUpperArmL:
    case Segment::kUpperArmR:
      return upper_arm;
    case Segment::kForearmL:
    case Segment::kForearmR:
      return forearm;
    case Segment::kThighL:
    case Segment::kThighR:
      return thigh;
    case Segment::kShankL:
    case Segment::kShankR:
      return shank;
  }
  return 0;
}

Vec3 BoneDirection(Segment s) {
  switch (s) {
    case Segment::kPelvis:
    case Segment::kChest:
      return {0, 0, 1};
    case Segment::kUpperArmL:
    case Segment::kForearmL:
      return {0, 1, 0};
    case Segment::kUpperArmR:
    case Segment::kForearmR:
      return {0, -1, 0};
    default:
      return {0, 0, -1};
  }
}

Vec3 JointOffset(Segment s, const BodyDimensions& b) {
  switch (s) {
    case Segment::kPelvis:
      return {0, 0, 0};
    case Segment::kChest:
      return {0, 0, b.pelvis};
    case Segment::kUpperArmL:
      return {0, b.shoulder_half, b.chest};
    case Segment::kUpperArmR:
      return {0, -b.shoulder_half, b.chest};
    case Segment::kThighL:
      return {0, b.hip_half, 0};
    case Segment::kThighR:
      return {0, -b.hip_half, 0};
    default: {  // forearms and shanks hang from their parent's distal end
      const Segment parent = *Parent(s);
      return BoneDirection(parent) * b.Length(parent);
    }
  }
}

BodyPoints ForwardKinematics(const Pose& global, const BodyDimensions& body, const Vec3& root) {
  BodyPoints pts;
  for (Segment s : kAllSegments) {
    const auto parent = Parent(s);
    const Vec3 offset = JointOffset(s, body);
    const Vec3 proximal =
        parent ? pts.proximal[Index(*parent)] + Rotate(global[Index(*parent)], offset) : root;
    pts.proximal[Index(s)] = proximal;
    pts.distal[Index(s)] = proximal + Rotate(global[Index(s)], BoneDirection(s) * body.Length(s));
  }
  return pts;
}

Vec3 GroundedRoot(const Pose& global, const BodyDimensions& body) {
  const BodyPoints pts = ForwardKinematics(global, body, Vec3(0));
  double lowest = std::numeric_limits<double>::infinity();
  for (Segment s : kAllSegments) {
    lowest = std::min(lowest, pts.proximal[Index(s)].z);
    double distal = pts.distal[Index(s)].z;
    if (s == Segment::kShankL || s == Segment::kShankR) distal -= body.ankle_height;
    lowest = std::min(lowest, distal);
  }
  return Vec3(0, 0, -lowest);
}

}  // namespace emotion

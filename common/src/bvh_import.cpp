// BVH import: which joints stand for our segments, their rest offsets, the hinge axes, and the
// resampling. The math is in docs/take-format.md, "BVH in"; axes change as docs/conventions.md
// §8 says, relative orientations are formed as in §3.
#include "emotion/bvh_import.h"

#include <algorithm>
#include <cmath>

#include "bvh_axes.h"
#include "bvh_reader.h"
#include "emotion/joint_angles.h"

namespace emotion {
namespace {

using bvh::Node;

// A rest frame's values are whole degrees, and it jumps from the next frame by more than this.
constexpr double kRestFrameJumpDeg = 5.0;
// Below this largest bend a hinge axis is not estimated (docs/take-format.md, "BVH in").
constexpr double kHingeMinBendDeg = 20.0;
// A hinge axis closer than this (sine of the angle) to the bone is a twist, not a hinge.
constexpr double kHingeOffBoneAtLeast = 0.1;
constexpr double kTinyLength = 1e-9;

// The ten mapped joints, as node indices, and the map's name.
struct Mapping {
  std::string skeleton;
  bool detected = false;
  std::array<int, kSegmentCount> node{};
};

std::string Quote(std::string_view name) { return "'" + std::string(name) + "'"; }

int FindJoint(const std::vector<Node>& nodes, std::string_view name) {
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    if (!nodes[i].end_site && nodes[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

// The joints of `map` the file lacks, "'T8' (chest)", or none when every segment has one.
std::vector<std::string> Resolve(const BvhSkeletonMap& map, const std::vector<Node>& nodes,
                                 Mapping& out) {
  std::vector<std::string> missing;
  for (Segment s : kAllSegments) {
    int found = -1;
    for (const std::string& name : map.joints[Index(s)]) {
      if ((found = FindJoint(nodes, name)) >= 0) break;
    }
    out.node[Index(s)] = found;
    if (found >= 0) continue;
    std::string names;
    for (const std::string& name : map.joints[Index(s)]) {
      names += (names.empty() ? "" : " or ") + Quote(name);
    }
    missing.push_back(names + " (" + std::string(SegmentName(s)) + ")");
  }
  out.skeleton = map.name;
  return missing;
}

std::string Join(const std::vector<std::string>& parts) {
  std::string out;
  for (const std::string& p : parts) out += (out.empty() ? "" : ", ") + p;
  return out;
}

Result<Mapping> ChooseSkeleton(const std::vector<Node>& nodes, const BvhImportOptions& options,
                               std::string_view file) {
  Mapping m;
  if (options.skeleton) {
    const auto missing = Resolve(*options.skeleton, nodes, m);
    if (missing.empty()) return m;
    return Status::InvalidArgument(std::string(file) + ": skeleton " + options.skeleton->name +
                                   ": the file has no joint " + Join(missing));
  }
  std::size_t fewest = kSegmentCount + 1;
  std::vector<std::string> closest;  // "cmu lacks 'Spine1' (chest)", for the maps missing fewest
  for (std::string_view name : BuiltInBvhSkeletonNames()) {
    const auto missing = Resolve(*BuiltInBvhSkeleton(name), nodes, m);
    if (missing.empty()) {
      m.detected = true;
      return m;
    }
    if (missing.size() < fewest) closest.clear();
    fewest = std::min(fewest, missing.size());
    if (missing.size() == fewest) closest.push_back(std::string(name) + " lacks " + Join(missing));
  }
  std::string list;
  for (const std::string& c : closest) list += (list.empty() ? "" : "; ") + c;
  return Status::InvalidArgument(
      std::string(file) + ": no built-in skeleton fits its joint names (the closest: " + list +
      "). Name the joint of each segment in a map file (--skeleton MAP_FILE, lines 'segment "
      "JointName')");
}

bool IsBelow(const std::vector<Node>& nodes, int node, int ancestor) {
  for (int n = nodes[static_cast<std::size_t>(node)].parent; n >= 0;
       n = nodes[static_cast<std::size_t>(n)].parent) {
    if (n == ancestor) return true;
  }
  return false;
}

// Each segment's joint must lie below its parent segment's joint, so that the bones between them
// are the segment's.
Status CheckTree(const std::vector<Node>& nodes, const Mapping& m, std::string_view file) {
  for (Segment s : kAllSegments) {
    const auto parent = Parent(s);
    if (!parent || IsBelow(nodes, m.node[Index(s)], m.node[Index(*parent)])) continue;
    return Status::InvalidArgument(
        std::string(file) + ": skeleton " + m.skeleton + ": " + std::string(SegmentName(s)) +
        " joint " + Quote(nodes[static_cast<std::size_t>(m.node[Index(s)])].name) +
        " is not below " + std::string(SegmentName(*parent)) + " joint " +
        Quote(nodes[static_cast<std::size_t>(m.node[Index(*parent)])].name));
  }
  return Status::Ok();
}

// ---- Reading the frames: the ten mapped joints' global rotations in BVH axes --------------------

// Composes each frame's rotations (docs/take-format.md, "BVH in", 1): a joint's local rotation is
// the product of its rotation channels in the order listed; its global one is its parent's times
// it.
class Poser {
 public:
  Poser(const std::vector<Node>& nodes, const Mapping& m)
      : nodes_(nodes), mapping_(m), global_(nodes.size()) {
    std::vector<bool> needed(nodes.size(), false);
    for (int n : m.node) {
      for (; n >= 0 && !needed[static_cast<std::size_t>(n)];
           n = nodes[static_cast<std::size_t>(n)].parent) {
        needed[static_cast<std::size_t>(n)] = true;
      }
    }
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      if (needed[i]) order_.push_back(i);  // file order: parents first
    }
  }

  Pose Globals(const std::vector<double>& values) {
    for (std::size_t i : order_) {
      const Node& n = nodes_[i];
      Quat r = Identity();
      for (std::size_t c = 0; c < n.channel_count; ++c) {
        if (!bvh::IsRotation(n.channels[c])) continue;
        Vec3 axis(0.0);
        axis[bvh::Axis(n.channels[c])] = 1.0;
        r = r * AxisAngleDeg(axis, values[n.first_value + c]);
      }
      global_[i] = n.parent < 0 ? r : global_[static_cast<std::size_t>(n.parent)] * r;
    }
    Pose out;
    for (Segment s : kAllSegments) {
      out[Index(s)] = global_[static_cast<std::size_t>(mapping_.node[Index(s)])];
    }
    return out;
  }

 private:
  const std::vector<Node>& nodes_;
  const Mapping& mapping_;
  std::vector<Quat> global_;
  std::vector<std::size_t> order_;
};

// A converter's rest pose written as the first frame (the CMU cgspeed release does): every
// rotation value whole degrees (all 0, or a hand-set stance) and far from the next frame's.
class RestFrameCheck {
 public:
  explicit RestFrameCheck(const std::vector<Node>& nodes) {
    for (const Node& n : nodes) {
      for (std::size_t c = 0; c < n.channel_count; ++c) {
        if (bvh::IsRotation(n.channels[c])) rotations_.push_back(n.first_value + c);
      }
    }
  }
  void See(std::size_t frame, const std::vector<double>& values) {
    if (frame == 0) {
      for (std::size_t i : rotations_) first_.push_back(values[i]);
      whole_ =
          std::all_of(first_.begin(), first_.end(), [](double v) { return v == std::round(v); });
    } else if (frame == 1 && whole_) {
      for (std::size_t k = 0; k < rotations_.size(); ++k) {
        jump_ = std::max(jump_, std::abs(values[rotations_[k]] - first_[k]));
      }
    }
  }
  bool IsRestFrame() const { return whole_ && jump_ > kRestFrameJumpDeg; }

 private:
  std::vector<std::size_t> rotations_;
  std::vector<double> first_;
  bool whole_ = false;
  double jump_ = 0;
};

struct Motion {
  std::vector<Pose> frames;  // the mapped joints' globals, BVH axes; later relative orientations
  bool dropped_rest_frame = false;
};

Result<Motion> ReadMotion(bvh::Reader& reader, std::size_t text_bytes, const Mapping& m) {
  Poser poser(reader.nodes(), m);
  RestFrameCheck rest(reader.nodes());
  Motion motion;
  // The file's frame count is only a claim; a frame line takes at least 2 bytes a value.
  motion.frames.reserve(
      std::min(reader.frame_count(), text_bytes / (2 * reader.channel_count()) + 1));
  std::vector<double> values;
  for (std::size_t f = 0; f < reader.frame_count(); ++f) {
    if (auto s = reader.ReadFrame(values); !s.ok()) return s;
    rest.See(f, values);
    motion.frames.push_back(poser.Globals(values));
  }
  if (auto s = reader.ReadEnd(); !s.ok()) return s;
  if (motion.frames.size() > 1 && rest.IsRestFrame()) {
    motion.frames.erase(motion.frames.begin());
    motion.dropped_rest_frame = true;
  }
  return motion;
}

// ---- The rest pose: each segment's constant offset C_s (docs/take-format.md, "BVH in", 3) ------

// The arms' and legs' segments: all but the pelvis and the chest.
bool IsLimb(Segment s) { return s != Segment::kPelvis && s != Segment::kChest; }

// The segment a limb segment's joint leads to: the forearm for the upper arm, the shank for the
// thigh; none for the forearms and shanks.
std::optional<Segment> DistalSegment(Segment s) {
  if (!IsLimb(s)) return std::nullopt;
  for (Segment c : kAllSegments) {
    if (Parent(c) == s) return c;
  }
  return std::nullopt;
}

// The rest direction of a limb segment's bone in BVH axes; zero when the OFFSETs give none.
Vec3 RestBone(const std::vector<Node>& nodes, const Mapping& m, Segment s) {
  const int joint = m.node[Index(s)];
  if (const auto distal = DistalSegment(s)) {
    Vec3 sum(0.0);  // the OFFSETs from the joint down to the distal segment's
    for (int n = m.node[Index(*distal)]; n != joint && n >= 0;
         n = nodes[static_cast<std::size_t>(n)].parent) {
      sum += nodes[static_cast<std::size_t>(n)].offset;
    }
    return sum;
  }
  // A forearm or shank: its first child's OFFSET (an End Site's too), or that child's first
  // child's when it is zero, and so on; failing all, the bone continues its parent's.
  for (int c = nodes[static_cast<std::size_t>(joint)].first_child; c >= 0;
       c = nodes[static_cast<std::size_t>(c)].first_child) {
    if (glm::length(nodes[static_cast<std::size_t>(c)].offset) > kTinyLength) {
      return nodes[static_cast<std::size_t>(c)].offset;
    }
  }
  return RestBone(nodes, m, *Parent(s));
}

Pose RestOffsets(const std::vector<Node>& nodes, const Mapping& m) {
  Pose c = IdentityPose();  // the trunk's rest pose is our origin pose (upright, facing +Z)
  for (Segment s : kAllSegments) {
    if (!IsLimb(s)) continue;
    const Vec3 bone = RestBone(nodes, m, s);
    if (glm::length(bone) > kTinyLength) {
      c[Index(s)] = RotationBetween(BoneDirection(s), bvh::FromBvh(bone));
    }
  }
  return c;
}

// ---- Hinges (docs/take-format.md, "BVH in", 4) ---------------------------------------------

// The unit eigenvector of the largest eigenvalue of a symmetric positive semi-definite matrix, by
// power iteration from its longest column (which is not orthogonal to that eigenvector).
Vec3 PrincipalAxis(const glm::dmat3& m) {
  Vec3 v = m[0];
  for (int i = 1; i < 3; ++i) {
    if (glm::length(m[i]) > glm::length(v)) v = m[i];
  }
  if (glm::length(v) == 0.0) return Vec3(0.0);
  v = glm::normalize(v);
  for (int i = 0; i < 500; ++i) {
    const Vec3 next = glm::normalize(m * v);
    const bool settled = glm::length(next - v) < 1e-15;
    v = next;
    if (settled) break;
  }
  return v;
}

// The anatomical flexion axis of an elbow or knee in its parent segment's frame: the rotation
// vector of one degree of flexion (docs/routine-format.md, "Joints and their angles").
Vec3 FlexionAxis(Segment s) {
  return glm::normalize(RotationVectorDeg(JointRotation(s, {1.0, 0.0, 0.0})));
}

// Estimates one hinge and returns the turn T about the bone's own axis that both the parent's and
// the child's offsets take (C_parent T, C_child T).
Quat EstimateHinge(const Motion& motion, Segment child, const Vec3& child_bone_bvh,
                   const Quat& c_parent, BvhHinge& hinge) {
  const Segment parent = *Parent(child);
  glm::dmat3 scatter(0.0);
  Vec3 sum(0.0);
  for (const Pose& g : motion.frames) {
    const Vec3 r = RotationVectorDeg(Inverse(g[Index(parent)]) * g[Index(child)]);
    scatter += glm::outerProduct(r, r);
    sum += r;
    hinge.largest_bend_deg = std::max(hinge.largest_bend_deg, glm::length(r));
  }
  hinge.segment = child;
  if (hinge.largest_bend_deg < kHingeMinBendDeg) return Identity();
  Vec3 h = PrincipalAxis(scatter);
  if (glm::dot(h, sum) < 0) h = -h;  // the mean bend is flexion
  if (glm::length(child_bone_bvh) > kTinyLength) {
    const Vec3 bone = glm::normalize(child_bone_bvh);
    h -= glm::dot(h, bone) * bone;
  }
  const Vec3 u = BoneDirection(parent);
  Vec3 a = Rotate(Inverse(c_parent), bvh::FromBvh(h));  // the hinge in the parent segment's frame
  a -= glm::dot(a, u) * u;
  if (glm::length(h) < kHingeOffBoneAtLeast || glm::length(a) < kHingeOffBoneAtLeast) {
    return Identity();
  }
  const Vec3 t = FlexionAxis(child);
  hinge.turn_deg = std::atan2(glm::dot(u, glm::cross(t, a)), glm::dot(t, a)) * kDegPerRad;
  hinge.estimated = true;
  return AxisAngleDeg(u, hinge.turn_deg);
}

constexpr std::array<Segment, 4> kHingeSegments = {Segment::kForearmL, Segment::kForearmR,
                                                   Segment::kShankL, Segment::kShankR};

std::array<BvhHinge, 4> EstimateHinges(const std::vector<Node>& nodes, const Mapping& m,
                                       const Motion& motion, Pose& offsets) {
  std::array<BvhHinge, 4> hinges;
  for (std::size_t k = 0; k < kHingeSegments.size(); ++k) {
    const Segment child = kHingeSegments[k];
    const Segment parent = *Parent(child);
    const Quat turn =
        EstimateHinge(motion, child, RestBone(nodes, m, child), offsets[Index(parent)], hinges[k]);
    offsets[Index(parent)] = offsets[Index(parent)] * turn;
    offsets[Index(child)] = offsets[Index(child)] * turn;
  }
  return hinges;
}

// ---- Relative orientations and resampling (docs/take-format.md, "BVH in", 5 and 6) -----------

void ToRelativeInPlace(Motion& motion, const Pose& offsets) {
  for (Pose& g : motion.frames) {
    Pose global;
    for (Segment s : kAllSegments) global[Index(s)] = bvh::FromBvh(g[Index(s)]) * offsets[Index(s)];
    g = ToRelative(global);
  }
}

Result<std::size_t> ResampledCount(std::size_t kept, double frame_time_s, double rate_hz,
                                   std::string_view file) {
  const double duration = static_cast<double>(kept - 1) * frame_time_s;
  const double count = std::floor(duration * rate_hz + 1e-9) + 1;
  if (count > static_cast<double>(kMaxImportedFrames)) {
    return Status::InvalidArgument(std::string(file) + ": " + std::to_string(duration) + " s at " +
                                   std::to_string(rate_hz) + " Hz would make more than " +
                                   std::to_string(kMaxImportedFrames) + " frames");
  }
  return static_cast<std::size_t>(count);
}

std::vector<Frame> Resample(const std::vector<Pose>& rel, double frame_time_s, double rate_hz,
                            std::size_t count) {
  std::vector<Frame> frames(count);
  for (std::size_t j = 0; j < count; ++j) {
    Frame& f = frames[j];
    f.time_s = static_cast<double>(j) / rate_hz;
    const double u = f.time_s / frame_time_s;  // in BVH frames from the first one used
    std::size_t i = static_cast<std::size_t>(std::floor(u + 1e-9));
    double t = std::max(0.0, u - static_cast<double>(i));
    if (i + 1 >= rel.size()) {
      i = rel.size() - 1;
      t = 0;
    }
    for (Segment s : kAllSegments) {
      f.pose[Index(s)] =
          t == 0 ? rel[i][Index(s)] : Slerp(rel[i][Index(s)], rel[i + 1][Index(s)], t);
    }
  }
  return frames;
}

Result<TakeInfo> ImportedInfo(const BvhImportOptions& options, std::string_view file) {
  TakeInfo info = options.info;
  info.rate_hz = options.rate_hz;
  info.source = "bvh:" + std::string(file);
  if (info.source.size() > kMaxInfoStringBytes) info.source.resize(kMaxInfoStringBytes);
  if (info.recorded_at.empty()) info.recorded_at = UtcNowIso8601();
  if (auto s = ValidateInfo(info); !s.ok()) return s;
  return info;
}

}  // namespace

Result<Take> TakeFromBvh(std::string_view text, std::string_view file_name,
                         const BvhImportOptions& options, BvhImportReport* report) {
  auto info = ImportedInfo(options, file_name);
  if (!info.ok()) return info.status();
  bvh::Reader reader(text, file_name);
  if (auto s = reader.ReadHeader(); !s.ok()) return s;
  auto mapping = ChooseSkeleton(reader.nodes(), options, file_name);
  if (!mapping.ok()) return mapping.status();
  if (auto s = CheckTree(reader.nodes(), *mapping, file_name); !s.ok()) return s;
  auto motion = ReadMotion(reader, text.size(), *mapping);
  if (!motion.ok()) return motion.status();
  auto count =
      ResampledCount(motion->frames.size(), reader.frame_time_s(), options.rate_hz, file_name);
  if (!count.ok()) return count.status();

  Pose offsets = RestOffsets(reader.nodes(), *mapping);
  const auto hinges = EstimateHinges(reader.nodes(), *mapping, *motion, offsets);
  ToRelativeInPlace(*motion, offsets);
  Take take;
  take.info = std::move(info).value();
  take.frames = Resample(motion->frames, reader.frame_time_s(), options.rate_hz, *count);
  if (report) {
    report->skeleton = mapping->skeleton;
    report->detected = mapping->detected;
    report->bvh_frames = reader.frame_count();
    report->bvh_frame_time_s = reader.frame_time_s();
    report->dropped_rest_frame = motion->dropped_rest_frame;
    report->hinges = hinges;
    report->rest_pose = ToRelative(offsets);
  }
  return take;
}

}  // namespace emotion

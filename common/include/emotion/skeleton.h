// The ten-segment body model: names, the parent tree, adult proportions and the conversion of a
// pose between global and parent-relative orientations. docs/conventions.md §2, §3, §6.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "emotion/quat.h"

namespace emotion {

// The canonical segment order, used everywhere: files, the wire, the database. Every parent comes
// before its children, so a single forward pass composes a pose.
enum class Segment : std::uint8_t {
  kPelvis = 0,
  kChest,
  kUpperArmL,
  kForearmL,
  kUpperArmR,
  kForearmR,
  kThighL,
  kShankL,
  kThighR,
  kShankR,
};
inline constexpr std::size_t kSegmentCount = 10;

inline constexpr std::array<Segment, kSegmentCount> kAllSegments = {
    Segment::kPelvis,    Segment::kChest,    Segment::kUpperArmL, Segment::kForearmL,
    Segment::kUpperArmR, Segment::kForearmR, Segment::kThighL,    Segment::kShankL,
    Segment::kThighR,    Segment::kShankR};

constexpr std::size_t Index(Segment s) { return static_cast<std::size_t>(s); }

// "pelvis", "chest", "upper_arm_l", ... as in files and on the wire.
std::string_view SegmentName(Segment s);
// "left forearm": for sentences shown or spoken to a player.
std::string_view SegmentSpokenName(Segment s);
std::optional<Segment> SegmentFromName(std::string_view name);

// A set of segments: those a player wears sensors on, say (docs/conventions.md §11). Bit i is
// segment i, so the set travels as one number in files, on the wire and in the database.
class SegmentSet {
 public:
  static constexpr std::uint16_t kAllBits = (1u << kSegmentCount) - 1;

  constexpr SegmentSet() = default;  // empty
  static constexpr SegmentSet All() { return SegmentSet(kAllBits); }
  // nullopt when a bit above the last segment is set.
  static constexpr std::optional<SegmentSet> FromBits(std::uint32_t bits) {
    if ((bits & ~std::uint32_t{kAllBits}) != 0) return std::nullopt;
    return SegmentSet(static_cast<std::uint16_t>(bits));
  }

  constexpr bool Has(Segment s) const { return (bits_ >> Index(s)) & 1u; }
  constexpr void Add(Segment s) { bits_ = static_cast<std::uint16_t>(bits_ | (1u << Index(s))); }
  constexpr void Remove(Segment s) {
    bits_ = static_cast<std::uint16_t>(bits_ & ~(1u << Index(s)));
  }
  constexpr bool IsAll() const { return bits_ == kAllBits; }
  constexpr bool Empty() const { return bits_ == 0; }
  constexpr std::size_t Count() const {
    return static_cast<std::size_t>(__builtin_popcount(bits_));
  }
  constexpr std::uint16_t bits() const { return bits_; }
  constexpr bool operator==(const SegmentSet&) const = default;

 private:
  constexpr explicit SegmentSet(std::uint16_t bits) : bits_(bits) {}
  std::uint16_t bits_ = 0;
};

// "pelvis,chest,thigh_l": the segments in canonical order, comma-separated; "" for none.
std::string SegmentSetNames(SegmentSet set);
// The inverse of SegmentSetNames, also "all". nullopt names the first unknown or repeated name in
// `bad` when given.
std::optional<SegmentSet> ParseSegmentSet(std::string_view names, std::string* bad = nullptr);

// The parent segment; nullopt for the root (pelvis).
std::optional<Segment> Parent(Segment s);

// The mirror image across the body's sagittal plane: upper_arm_l <-> upper_arm_r, and so on.
Segment Mirror(Segment s);

// One orientation per segment in canonical order. Whether they are global (segment -> world) or
// relative (segment -> parent segment; the root's is its global) is said by the variable's name.
using Pose = std::array<Quat, kSegmentCount>;

Pose IdentityPose();
// relative[i] = global[parent]^-1 * global[i]; relative[pelvis] = global[pelvis] (§3).
Pose ToRelative(const Pose& global);
// global[i] = global[parent] * relative[i].
Pose ToGlobal(const Pose& relative);

// Mirrors a relative pose across the sagittal (X-Z) plane: left and right swap, and each
// rotation (w, x, y, z) becomes (w, -x, y, -z) (§6).
Pose MirrorPose(const Pose& relative);
Quat MirrorRotation(const Quat& q);

// Segment lengths and joint positions of an adult, in metres, scaled from body height with
// ratios after Winter (Biomechanics and Motor Control of Human Movement, 4th ed., table 4.1) and
// Drillis & Contini. Geometry of the origin pose: §6.
struct BodyDimensions {
  double height = 1.75;
  double pelvis = 0;         // hip-joint centre line to the lumbar joint (chest's base)
  double chest = 0;          // lumbar joint to the shoulder line
  double shoulder_half = 0;  // half the distance between the shoulder joint centres
  double hip_half = 0;       // half the distance between the hip joint centres
  double upper_arm = 0;
  double forearm = 0;  // elbow to wrist
  double thigh = 0;
  double shank = 0;         // knee to ankle
  double ankle_height = 0;  // ankle joint above the sole, for standing on the floor

  static BodyDimensions ForHeight(double height_m);
  double Length(Segment s) const;
};

// Unit vector along a segment from its proximal joint to its distal end, in segment coordinates
// (equal to world coordinates in the origin pose): +Z for the trunk, +Y/-Y for the left/right
// arm, -Z for the legs.
Vec3 BoneDirection(Segment s);

// Where a segment's proximal joint sits in its parent's coordinates (the root: origin).
Vec3 JointOffset(Segment s, const BodyDimensions& body);

// Proximal and distal point of every segment in world coordinates, for a global pose with the
// pelvis origin (mid-point of the hip joints) at `root`.
struct BodyPoints {
  std::array<Vec3, kSegmentCount> proximal;
  std::array<Vec3, kSegmentCount> distal;
};
BodyPoints ForwardKinematics(const Pose& global, const BodyDimensions& body, const Vec3& root);

// The pelvis position that puts the lowest point of the body on the floor z = 0: the lowest of
// all segment end points, with the ankles lowered by the ankle height (the foot under them).
Vec3 GroundedRoot(const Pose& global, const BodyDimensions& body);

}  // namespace emotion

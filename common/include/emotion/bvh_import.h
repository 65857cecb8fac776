// BVH import (Biovision hierarchy, from motion capture: CMU, Xsens MVN, Mixamo, Rokoko, our own
// export): the joints that stand for our ten segments, their rest pose, the elbow and knee hinge
// axes, and the frames resampled to a take. The math is in docs/take-format.md, "BVH in"; axes
// change as docs/conventions.md §8 says.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "emotion/take.h"

namespace emotion {

// Which BVH joint stands for each of our segments, canonical order. A segment may name several
// joints: the first one the file has is used (Rokoko's chest is Spine3, or Spine2 in files
// without one; Mixamo's joints with or without their "mixamorig:" prefix).
struct BvhSkeletonMap {
  std::string name;  // "cmu", ..., or the map file's name
  std::array<std::vector<std::string>, kSegmentCount> joints;
};

// The built-in maps in the order detection tries them: "emotion" (our own export), "mvn",
// "rokoko", "mixamo", "cmu". More specific names come first: CMU's joints (Hips, Spine1, LeftArm,
// ...) are also in Rokoko and Mixamo files, whose chest is higher up the spine.
std::vector<std::string_view> BuiltInBvhSkeletonNames();
// kNotFound for another name; the message lists the built-in ones.
Result<BvhSkeletonMap> BuiltInBvhSkeleton(std::string_view name);

// A map file: one line per segment, "segment JointName [OtherJointName ...]", '#' starts a
// comment, blank lines are ignored; every segment exactly once. Errors name the file and line:
// "map.txt:3: unknown segment 'forarm_l' (segments: pelvis, chest, ...)". The map's name is
// `file_name`. At most 64 KiB.
inline constexpr std::size_t kMaxBvhSkeletonMapBytes = 64 * 1024;  // a map file has ten lines
Result<BvhSkeletonMap> ParseBvhSkeletonMap(std::string_view text, std::string_view file_name);

// Bounds on a BVH file, which comes from outside.
inline constexpr std::size_t kMaxBvhJoints = 1024;          // JOINTs and the ROOT; End Sites apart
inline constexpr std::size_t kMaxBvhDepth = 256;            // nesting of joints
inline constexpr std::size_t kMaxBvhFrames = 1000000;       // "Frames: N"
inline constexpr double kMaxBvhFrameTimeS = 1.0;            // "Frame Time: t", and t > 0
inline constexpr double kMaxBvhAngleDeg = 1e5;              // |rotation channel value|
inline constexpr double kMaxBvhOffset = 1e6;                // |OFFSET component|
inline constexpr std::size_t kMaxImportedFrames = 1000000;  // frames of the resampled take

struct BvhImportOptions {
  std::optional<BvhSkeletonMap> skeleton;  // nullopt: the first built-in map the file fits
  double rate_hz = 100.0;                  // of the take made, in (0, kMaxRateHz]
  // routine, player, recorded_at (now when empty) and skipped_milestones go into the take as
  // they are; rate_hz and source are set by the import ("bvh:<file name>").
  TakeInfo info;
};

// How the hinge of one elbow or knee was found (docs/take-format.md, "BVH in").
struct BvhHinge {
  Segment segment = Segment::kForearmL;  // forearm_l, forearm_r, shank_l or shank_r
  double largest_bend_deg = 0;           // over the frames used
  bool estimated = false;                // false: bent too little to tell, the rest frame is used
  double turn_deg = 0;                   // the turn of both segments about their bone axis
};

// What the import found beyond the frames.
struct BvhImportReport {
  std::string skeleton;        // the map's name
  bool detected = false;       // the map was chosen by the joint names
  std::size_t bvh_frames = 0;  // frames in the file
  double bvh_frame_time_s = 0;
  bool dropped_rest_frame = false;  // the first frame was a converter's rest pose (not motion)
  std::array<BvhHinge, 4> hinges;   // forearm_l, forearm_r, shank_l, shank_r
  // Relative orientations of the file's rest pose (every rotation 0), as the OFFSETs draw it.
  Pose rest_pose = IdentityPose();
};

// Reads a BVH file and resamples it to a take at options.rate_hz: frame k at k / rate_hz s from
// the first frame used, each segment's relative orientation slerped between the two BVH frames
// around it. Position channels are ignored (a take holds orientations). Every error names the file
// and, where there is one, the line: "144_30.bvh:57: CHANNELS wants a count from 0 to 6, not
// '7'"; nothing is returned but the error. `report`, when given, is filled on success.
Result<Take> TakeFromBvh(std::string_view text, std::string_view file_name,
                         const BvhImportOptions& options, BvhImportReport* report = nullptr);

}  // namespace emotion

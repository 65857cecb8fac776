// A take: what one performance of a routine recorded, frame by frame (docs/conventions.md §7).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "emotion/skeleton.h"
#include "emotion/status.h"

namespace emotion {

struct Frame {
  double time_s = 0;           // seconds from the take's start
  std::uint32_t milestone = 0;  // 0, or k on the frame where milestone k is reached
  Pose pose = IdentityPose();   // relative orientations, canonical segment order
};

struct TakeInfo {
  std::string routine;      // routine id, e.g. "sun-salutation"
  double rate_hz = 100.0;   // nominal frame rate
  std::string player;       // who performed it ("expert" for an expert take)
  std::string recorded_at;  // ISO 8601 UTC, e.g. "2026-12-13T10:00:00Z"
  std::string source;       // what produced it: "routine:sun-salutation", "xsens", "sim", ...
  // Milestones the player did not hold: the gate's policy let them go on (docs/coach.md). Their
  // markers are in the frames as for any other; increasing, each in 1..kMaxMilestones.
  std::vector<std::uint32_t> skipped_milestones;
};

struct Take {
  TakeInfo info;
  std::vector<Frame> frames;

  double DurationS() const { return frames.empty() ? 0.0 : frames.back().time_s - frames.front().time_s; }
};

// Bounds on untrusted metadata (files, the network).
inline constexpr std::size_t kMaxInfoStringBytes = 256;
inline constexpr double kMaxRateHz = 1000.0;
inline constexpr std::uint32_t kMaxMilestones = 1000;
// The latest time a frame may have: a take's clock starts at its recording; this is 11.5 days.
inline constexpr double kMaxFrameTimeS = 1e6;

// Checks one frame from outside: time finite, 0..kMaxFrameTimeS, not before `previous_time_s`, milestone
// within bounds, every quaternion unit (renormalised in place when within 1e-3, see CheckedUnit).
// The message names the segment: "segment forearm_l: quaternion norm 0.9 is not unit".
Status ValidateFrame(Frame& frame, double previous_time_s);

// Checks the metadata strings, the rate and the skipped milestones.
Status ValidateInfo(const TakeInfo& info);

// The frame index of each milestone marker, in frame order. Fails when markers are not
// 1, 2, ..., N in order, each once ("milestone 3 at frame 812 follows milestone 1").
Result<std::vector<std::size_t>> MilestoneFrames(const Take& take);

// The current UTC time as ISO 8601 ("2026-12-13T10:00:00Z").
std::string UtcNowIso8601();

}  // namespace emotion

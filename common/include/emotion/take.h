// A take: what one performance of a routine recorded, frame by frame (docs/conventions.md §7).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "emotion/skeleton.h"
#include "emotion/status.h"

namespace emotion {

struct Frame {
  double time_s = 0;            // seconds from the take's start
  std::uint32_t milestone = 0;  // 0, or k on the frame where milestone k is reached
  Pose pose = IdentityPose();   // relative orientations, canonical segment order
};

// What the milestone gate did at one milestone of a live session (docs/coach.md §2, §4): how long
// the expert waited there, the hold the gate required, the tolerance in effect when it completed
// (the policy's widening included), and whether the policy let the player go on without the pose.
// The feedback on the take needs them (FeedbackOptionsFor, feedback_options.h); the frames alone do
// not tell them.
struct GateRecord {
  std::uint32_t milestone = 0;  // k, 1..kMaxMilestones
  double waited_s = 0;          // CoachEvent::waited_s of kMilestoneCompleted k
  double required_hold_s = 0;   // the routine milestone's GateConfig::hold_s
  double tolerance_deg = 0;     // GateState::tolerance_deg when the gate completed
  bool skipped = false;         // CoachEvent::skipped: listed in skipped_milestones as well

  bool operator==(const GateRecord&) const = default;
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
  // A live take: what the gate did at each milestone completed, in increasing milestone order
  // (take file version 3). Empty for other takes. When there are any, a milestone is in
  // skipped_milestones exactly when its record says skipped (AddGateRecord keeps them so).
  std::vector<GateRecord> gate;
  // The segments the player wore sensors on (docs/conventions.md §11; take file version 4). An
  // unworn segment's relative orientation is the identity in every frame: drawn grey, it moves
  // with its parent, and the gate, the scores and the words leave it out. The pelvis is always
  // worn: every other segment is measured from it.
  SegmentSet worn = SegmentSet::All();
};

struct Take {
  TakeInfo info;
  std::vector<Frame> frames;

  double DurationS() const {
    return frames.empty() ? 0.0 : frames.back().time_s - frames.front().time_s;
  }
};

// Bounds on untrusted metadata (files, the network).
inline constexpr std::size_t kMaxInfoStringBytes = 256;
inline constexpr double kMaxRateHz = 1000.0;
inline constexpr std::uint32_t kMaxMilestones = 1000;
// The latest time a frame may have: a take's clock starts at its recording; this is 11.5 days.
inline constexpr double kMaxFrameTimeS = 1e6;
// The longest wait or required hold a gate record holds; the tolerance is in (0,
// kMaxGateToleranceDeg].
inline constexpr double kMaxGateSeconds = 3600.0;
inline constexpr double kMaxGateToleranceDeg = 180.0;

// Checks one frame from outside: time finite, 0..kMaxFrameTimeS, not before `previous_time_s`,
// milestone within bounds, every quaternion unit (renormalised in place when within 1e-3, see
// CheckedUnit). The message names the segment: "segment forearm_l: quaternion norm 0.9 is not
// unit".
Status ValidateFrame(Frame& frame, double previous_time_s);

// Checks the metadata strings, the rate, the skipped milestones and the gate records (each value
// finite and within its bounds, milestones increasing, at most kMaxMilestones records, the skipped
// ones those of skipped_milestones). The message names what was wrong: "gate record 2 (milestone
// 3): waited_s -1 is not in 0..3600 s".
Status ValidateInfo(const TakeInfo& info);

// Sets every segment not in `worn` to the identity (relative): what an unworn segment holds in a
// take (§11), whatever a file or the wire sent for it.
void KeepWorn(SegmentSet worn, Pose& relative);
// The same for a global pose: every segment not in `worn` takes its parent's orientation (in
// canonical order, so a chain of unworn segments follows the worn one above it). ToRelative of
// the result has the identity there, to rounding (KeepWorn makes it exact).
void CarryUnworn(SegmentSet worn, Pose& global);
// A relative pose as a player wearing only `worn` would have it: each other segment carried with
// its parent and the relative orientations taken again (KeepWorn exact). Two takes compare joint
// by joint only on one worn set: a worn arm below an unworn chest is relative to the pelvis, so
// the coach puts both takes on the segments both wore before comparing relative orientations.
Pose OnWornSegments(const Pose& relative, SegmentSet worn);

// Appends `record` to info.gate and, when it says skipped, its milestone to skipped_milestones:
// how a live session records each milestone as it completes. The caller keeps milestones
// increasing (ValidateInfo checks).
void AddGateRecord(TakeInfo& info, const GateRecord& record);

// The frame index of each milestone marker, in frame order. Fails when markers are not
// 1, 2, ..., N in order, each once ("milestone 3 at frame 812 follows milestone 1").
Result<std::vector<std::size_t>> MilestoneFrames(const Take& take);

// The frames of `take` from from_s to to_s, their times counted from the first of them, with
// milestone k's marker on the frame nearest milestone_s[k-1] (times in the original take), every
// other marker cleared: a routine's expert take, or a player's, cut out of a longer recording.
// Fails when no frame is in range, or the milestone times do not increase within it.
Result<Take> TakeExcerpt(const Take& take, double from_s, double to_s,
                         const std::vector<double>& milestone_s);

// The current UTC time as ISO 8601 ("2026-12-13T10:00:00Z").
std::string UtcNowIso8601();
// A Unix time (seconds) as ISO 8601 UTC, "2026-12-13T10:00:00Z".
std::string UtcIso8601(std::int64_t unix_s);

}  // namespace emotion

// A routine: an ordered list of milestone poses, authored as joint angles in a text file that a
// therapist can edit (docs/routine-format.md), and the expert take made from it.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "emotion/take.h"

namespace emotion {

// How strictly the gate compares a milestone pose, and what it does when the pose does not come
// (docs/coach.md, "When a pose does not come"). The defaults are the sun salutation's.
struct GateConfig {
  double tolerance_deg = 15.0;  // per weighed segment, geodesic angle
  double hold_s = 1.0;          // how long the player must stay within tolerance
  std::array<double, kSegmentCount> weights = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1};  // 0: not weighed
  // After trying this long, the player is told what to change, and again every as long (0: never).
  double assist_after_s = 8.0;
  // At each of those moments the tolerance widens by this much (0: never), up to widen_max_deg.
  double widen_step_deg = 5.0;
  double widen_max_deg = 25.0;
  // After trying this long, the player goes on and the milestone is recorded as skipped (0: the
  // expert waits for ever).
  double skip_after_s = 40.0;
};

struct Milestone {
  std::uint32_t number = 0;    // 1..N
  std::string id;              // "prayer", "raised-arms", ...
  std::string title;           // "Prayer pose (Pranamasana)"
  std::string instruction;     // spoken when the milestone comes up
  std::string encouragement;   // spoken when the player completes it
  Pose pose = IdentityPose();  // relative orientations
  double move_s = 2.0;         // the expert's transition from the previous pose
  double hold_s = 1.5;         // how long the expert holds it
  GateConfig gate;
};

struct Routine {
  std::string id;     // "sun-salutation"
  std::string title;  // "Sun salutation"
  double rate_hz = 100.0;
  Pose start_pose = IdentityPose();  // where the expert starts, before milestone 1
  double start_hold_s = 1.0;
  std::vector<Milestone> milestones;
};

// The longest expert take a routine may make: 30 minutes at 100 Hz (about 60 MB in memory). The
// file's own bounds (1000 milestones, 60 s moves and holds, 1000 Hz) would allow 120 million
// frames, which no server or client should be asked to build from an uploaded file.
inline constexpr std::size_t kMaxExpertFrames = 180000;
// The longest routine file a server takes by default, and the most emotionctl reads of one.
inline constexpr std::size_t kMaxRoutineFileBytes = 1 << 20;

// A routine's or milestone's id: 1 to 64 of lowercase letters, digits, '-' and '_'.
bool ValidRoutineId(std::string_view id);

// Parses a routine file. Errors name the file, line and what was wrong:
// "sun-salutation.routine:42: unknown joint 'elbw_l' (expected one of ...)".
// A routine whose expert take would have more than kMaxExpertFrames frames is refused.
Result<Routine> ParseRoutine(std::string_view text, std::string_view file_name);

// How many frames MakeExpertTake makes of the routine.
std::size_t ExpertTakeFrames(const Routine& routine);

// The routines built into the programs (their files are compiled in). A routine recorded from a
// person (sun-salutation-a) ships its expert take too: BuiltinRoutine then takes the start pose
// and every milestone's pose from the take's frames at its markers, and the moves and holds from
// their times, so that the routine and its recording agree exactly (the file's joint angles are
// the same poses rounded to the degree).
std::vector<std::string> BuiltinRoutineIds();
Result<Routine> BuiltinRoutine(std::string_view id);
// A built-in routine's expert take: its recording if it ships one, else MakeExpertTake of it.
// kNotFound for an id that is not built in.
Result<Take> BuiltinExpertTake(std::string_view id);
// The recording a built-in routine ships as its expert take; nothing for one that ships none.
std::optional<Take> BuiltinRecording(std::string_view id);
// The source text of a built-in routine file, or empty if there is none.
std::string_view BuiltinRoutineText(std::string_view id);

// Shape of each transition: minimum jerk, s(t) = 10 t^3 - 15 t^4 + 6 t^5 (Flash & Hogan 1985).
double MinimumJerk(double t);

// The expert take: start pose held for start_hold_s, then for each milestone a minimum-jerk
// transition (slerp of every relative orientation) over move_s and a hold of hold_s, at rate_hz.
// The milestone marker sits on the first frame of each hold. The last frame ends the last hold.
Take MakeExpertTake(const Routine& routine);

}  // namespace emotion

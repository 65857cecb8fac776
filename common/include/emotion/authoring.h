// A routine from a recording (docs/routine-format.md, "A routine from a recording"): the holds of
// a take, where the body is still, become the milestones of a routine whose poses are the
// recording's own; given a routine the recording is like, the holds are matched to its
// milestones, in order and by pose, and the authored routine takes its words and gates.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "emotion/routine.h"

namespace emotion {

// When the body counts as still. The defaults were tuned on a real recording (CMU subject 144's
// sun salutation; docs/routine-format.md gives the figures).
struct StillnessOptions {
  // Every worn segment's global orientation turns slower than this, in degrees per second.
  double still_deg_per_s = 25.0;
  // For at least this long, seconds (first to last still frame).
  double min_hold_s = 0.3;
  // A segment's speed at a frame is the angle its orientation turns across this window, centred
  // on the frame, over the window's time: a mean over the window, so that sensor noise of a
  // fraction of a degree does not read as tens of degrees per second from frame to frame.
  double window_s = 0.2;
};

// A stretch of the take where the body is still.
struct Hold {
  std::size_t first = 0;  // the first and last still frame, indices into the take's frames
  std::size_t last = 0;
  std::size_t frame = 0;  // the milestone frame: the stillest (docs/routine-format.md says why)
  double from_s = 0;      // the times of first and last
  double to_s = 0;
  double speed_deg_per_s = 0;  // the body's speed (BodySpeedsDegPerS) at `frame`

  double DurationS() const { return to_s - from_s; }
};

// The body's speed at every frame of the take: the fastest of the worn segments (TakeInfo::worn;
// an unworn one only moves with its parent), each the angular speed of its global orientation
// over `window_s` (StillnessOptions). Frames at equal times read the speed of their neighbours'.
std::vector<double> BodySpeedsDegPerS(const Take& take, double window_s);

// The holds of the take in time order: every run of frames where the body's speed is below
// still_deg_per_s lasting at least min_hold_s. Empty when there is none.
std::vector<Hold> FindHolds(const Take& take, const StillnessOptions& options);
// The same from speeds already computed (BodySpeedsDegPerS(take, options.window_s), one a frame).
std::vector<Hold> FindHolds(const Take& take, const std::vector<double>& speeds,
                            const StillnessOptions& options);

struct AuthoringOptions {
  StillnessOptions stillness;
  std::string id;     // the authored routine's id (a routine file's: lowercase, digits, '-', '_')
  std::string title;  // its title; empty: the id
  // The routine the recording is like (emotionctl's --like), or nullptr. It must outlive the call.
  const Routine* like = nullptr;
};

// What one hold of the take became.
struct HoldUse {
  enum class Role {
    kPause,      // nothing: a pause in a transition, or outside the part cut out
    kStart,      // the start pose, before milestone 1
    kMilestone,  // milestone `milestone` of the authored routine
  };
  Hold hold;
  Role role = Role::kPause;
  std::uint32_t milestone = 0;  // 1..N for kMilestone
  // With a routine it is like: the milestone of that routine it matched (1..M), or for a pause or
  // the start the one it is nearest to (0 when there is none), and its pose error to it: the mean
  // of the worn segments' errors (PoseErrorsDeg) weighted by that milestone's gate weights, and
  // the worst of them.
  std::uint32_t like_milestone = 0;
  double error_deg = 0;
  double worst_error_deg = 0;
  Segment worst_segment = Segment::kPelvis;
};

struct AuthoredRoutine {
  // The routine, its poses exactly the recording's at the milestone frames.
  Routine routine;
  // RoutineToText(routine), checked by ParseRoutine as `routine upload` checks it.
  std::string text;
  // The take cut to the routine (from the start pose to the end of the last milestone's hold,
  // times from 0) with the milestone markers on the milestone frames: the routine's expert take.
  Take expert;
  double from_s = 0;  // where `expert` was cut from the take, in the take's times
  double to_s = 0;
  std::vector<HoldUse> holds;  // every hold found in the take, in time order
  // With a routine it is like: its milestones that no hold matched, in order.
  std::vector<std::uint32_t> not_found;
  // How far the file's joint angles are from the recording's poses: the largest geodesic angle
  // of any worn segment of any milestone pose, ParseRoutine(text) against `routine` (the angles
  // cannot say an elbow or a knee turned off its hinge; the expert take has the exact poses).
  double file_pose_error_deg = 0;
  // The milestones whose file pose the gate would find more than half its tolerance from the
  // recording's on a weighed segment (a player in the recording's exact pose is that far off
  // where the routine is run from its file), with that segment and its error (PoseErrorsDeg).
  struct FilePoseMiss {
    std::uint32_t milestone = 0;
    Segment segment = Segment::kPelvis;
    double error_deg = 0;
  };
  std::vector<FilePoseMiss> file_pose_misses;
};

// Finds the holds of `take` (FindHolds) and makes a routine of them.
//
// Without options.like, every hold is a milestone, named pose-1, pose-2, ..., with the default
// gate (GateConfig) asking for a hold no longer than the recording's own; a hold at the take's
// first frame is the start pose instead. With options.like, the holds are aligned to its
// milestones, in order, minimising the pose error (dynamic programming); a hold may match nothing
// and a milestone may not be found. The authored routine has the matched milestones, with their
// ids, texts and gates from options.like; the last hold before milestone 1 that matched nothing
// is the start pose. Either way each segment the take's player did not wear has weight 0 in every
// gate, the poses are the frames' at the milestone frames, and the moves and holds are the
// recording's times. Fails, saying what to try, when no hold is found ("no holds found: ..."),
// when none matches options.like, or when the routine does not parse (a bad id, say).
Result<AuthoredRoutine> AuthorRoutine(const Take& take, const AuthoringOptions& options);

// A milestone placed by hand on a take's timeline (the portal's routine editor): where, and what
// the routine says of it. Its pose and times come from the take.
struct PlacedMilestone {
  double at_s = 0;  // the take's time of the milestone pose
  // id, title, instruction, encouragement and gate; number, pose, move_s and hold_s are ignored.
  Milestone words;
};

// A routine laid out on a take: its start pose and its milestones, each at a time of the take.
struct RoutineDraft {
  std::string id;
  std::string title;                        // empty: the id
  double start_s = 0;                       // the start pose's time, where the expert take begins
  std::vector<PlacedMilestone> milestones;  // in time order, after start_s
  // The holds (FindHolds) that say how long the expert holds each pose.
  StillnessOptions stillness;
};

// The most milestones a draft may have: the editor's page, its form and this function are sized
// for a routine a person lays out by hand (a longer one is a file, `emotionctl routine author`).
inline constexpr std::size_t kMaxDraftMilestones = 64;

// The routine `draft` makes of `take`, as AuthorRoutine makes one of the holds it finds: each
// pose is the take's frame nearest its time; the expert holds it for as long as the hold around
// that frame lasts (FindHolds with draft.stillness, up to the next milestone's frame), and not at
// all when the body is moving there; the start pose likewise; unworn segments weigh nothing. The
// result's `holds` are the holds found, each marked with the milestone placed in it. Fails,
// naming the milestone (number and id) and what to change, for a bad id or a duplicate one, a
// text over 500 bytes, a gate value out of its range (docs/routine-format.md), a time outside the
// take, milestones out of time order or on one frame, a start not before milestone 1, none or
// more than kMaxDraftMilestones milestones.
Result<AuthoredRoutine> RoutineFromDraft(const Take& take, const RoutineDraft& draft);

// The draft of what AuthorRoutine made of `take`: its start and milestones at their frames' times.
RoutineDraft DraftOf(const AuthoredRoutine& authored, const Take& take);

// The report for the person who recorded it: the stillness used, each hold (from-to, duration,
// what it became, with options.like its pose error to the matched milestone) and the milestones
// of options.like not found. `like` is the routine given as options.like, or nullptr.
std::string AuthoringReport(const AuthoredRoutine& authored, const StillnessOptions& stillness,
                            const Routine* like);

}  // namespace emotion

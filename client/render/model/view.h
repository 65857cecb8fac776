// What the client shows at one moment, whatever the source (takes on disk or a live session):
// the poses, the coach's state in words and numbers, and the results. The 3-D part becomes a
// SceneFrame (BuildSceneFrame); the panels (ui/) read the rest.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "emotion/feedback.h"
#include "emotion/gate.h"
#include "scene/scene_frame.h"

namespace emotion::render {

enum class Mode { kCalibrate, kExpert, kLive, kPlayback, kResults };
inline constexpr std::array<Mode, 5> kAllModes = {Mode::kCalibrate, Mode::kExpert, Mode::kLive,
                                                  Mode::kPlayback, Mode::kResults};
// "calibrate", "expert", "live", "playback", "results".
std::optional<Mode> ModeFromName(std::string_view name);
std::string_view ModeName(Mode mode);
std::string_view ModeTitle(Mode mode);  // "Expert playback", ...

// Where the expert guide stands: beside the player (on their left), over them semi-transparent,
// or not shown.
enum class GuideLayout { kBeside, kOverlay, kOff };
std::optional<GuideLayout> GuideLayoutFromName(std::string_view name);
std::string_view GuideLayoutName(GuideLayout layout);

struct SensorRow {
  std::string segment;  // canonical name
  std::string sensor;
  float rate_hz = 0;
  float battery = -1;      // 0..1, < 0 unknown
  int signal_dbm = 0;      // 0 unknown
  float latency_ms = 0;    // round trip of the agent's pings to the sensor, 0 unknown
  float packet_loss = -1;  // share of those pings unanswered, 0..1, < 0 unknown (not pinged)
  std::uint64_t dropped = 0;
  bool silent = false;
};

// One earlier session on the progress chart.
struct ProgressPoint {
  std::int64_t session_id = 0;
  std::int64_t started_unix = 0;
  double score = 0, pose_score = 0, timing_score = 0, smoothness_score = 0;
};

// Joint angle curves of one take: per segment, the angle of its rotation relative to its parent
// (degrees), sampled at evenly spaced points of routine progress (milestone k at k / N).
inline constexpr std::size_t kCurveSamples = 240;
using JointCurves = std::array<std::vector<float>, kSegmentCount>;

// One of the player's sessions in the history list.
struct SessionRow {
  std::int64_t id = 0;
  std::int64_t started_unix = 0;
  std::string routine;
  std::string state;  // "finished", "ended", "interrupted", "active"
  double score = 0;
};

struct ResultsView {
  std::optional<Feedback> feedback;
  std::string feedback_error;                 // why there is none
  std::vector<std::string> milestone_titles;  // index k-1
  JointCurves player_curves, expert_curves;
  std::vector<ProgressPoint> progress;
  std::vector<SessionRow> sessions;  // --history: the sessions to choose from
  std::int64_t shown_session = 0;    // the one shown
};

struct ViewState {
  Mode mode = Mode::kPlayback;
  std::string title;      // routine title
  std::string source;     // "offline: take.take", "session 12 on host:port"
  double time_s = 0;      // the position shown on the timeline
  double duration_s = 0;  // 0 when there is no timeline (live sessions)

  std::optional<Pose> player;  // relative orientations
  std::optional<Pose> expert;
  // The segments the player wears sensors on (docs/conventions.md §11); the others are drawn
  // grey and never coloured by the gate.
  SegmentSet player_worn = SegmentSet::All();

  // Coaching (live mode; the milestone fields also in expert playback).
  std::uint32_t milestone = 0;  // current milestone 1..N, 0 before the first
  std::uint32_t milestone_count = 0;
  std::uint32_t completed = 0;
  std::string milestone_title;
  std::string instruction;
  bool waiting = false;  // the expert waits at the milestone for the player
  std::optional<std::array<SegmentError, kSegmentCount>> errors;  // colours the player's segments
  // The tolerance in effect: the milestone's own (milestone_tolerance_deg), widened by its policy
  // while the player tries (GateState::tolerance_deg); the colours and `within` use it.
  double tolerance_deg = 15;
  double milestone_tolerance_deg = 15;
  double held_s = 0, hold_s = 0, hold_progress = 0;
  std::vector<std::string> worst;  // "left forearm 23 degrees off", worst first
  // While the expert waits: how long the player has tried, and once that is the milestone's
  // assist_after_s, what to change ("raise your left arm about 20 degrees"); empty before.
  double tried_s = 0;
  std::string hint;
  std::vector<std::uint32_t>
      skipped;  // milestones the policy let the player go on from, increasing
  bool finished = false;

  std::vector<SensorRow> sensors;
  std::string status;  // connection or loading problems, shown in the status bar

  ResultsView results;
};

// Sentences naming the `count` worst weighed segments that are off tolerance, worst first:
// "left forearm 23 degrees off".
std::vector<std::string> WorstSegmentSentences(
    const std::array<SegmentError, kSegmentCount>& errors, std::size_t count);

struct SceneSettings {
  GuideLayout guide = GuideLayout::kBeside;
  OrbitCamera camera;
  float guide_offset_m = 1.3f;  // beside: the expert stands this far on the player's left (+Y)
};

// The 3-D frame: the player coloured by their errors (neutral without), the expert in blue,
// translucent when overlaid. When only one avatar is shown it stands at the origin.
SceneFrame BuildSceneFrame(const ViewState& view, const SceneSettings& settings,
                           const BodyDimensions& body);

}  // namespace emotion::render

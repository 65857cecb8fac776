// The panels over the 3-D view, one set per mode: the top bar (modes, camera, guide, mute), the
// coach's banner and cues, the timeline, the calibration buttons and sensor table, the results.
// Immediate mode: called once per frame between ImGuiLayer::BeginFrame and EndFrame.
#pragma once

#include <optional>

#include "emotion/skeleton.h"
#include "model/source.h"
#include "model/today.h"
#include "scene/camera.h"

namespace emotion::render {

// What the panels show and let the player change; kept by the app between frames.
struct UiState {
  Mode mode = Mode::kPlayback;
  GuideLayout guide = GuideLayout::kBeside;
  bool playing = true;
  bool mute = false;
  bool can_calibrate = false;     // a live session is connected
  float countdown_s = 3.0f;       // for the reset buttons
  double countdown_ends_at = -1;  // app clock; a countdown runs while now < this
  ResetKind countdown_kind = ResetKind::kFull;
  std::string calibration_result;  // "sent", "no agent connected", errors
  // --record: the Record expert button (docs/client.md, "Recording an expert"), and what the
  // recording does now: the app keeps these as StepRecording (remote/recording.h) says.
  bool can_record = false;
  bool record_counting = false;  // the countdown before the recording runs
  double record_starts_at = 0;   // app clock
  bool recording = false;
  std::string record_result;
  Segment curve_segment = Segment::kForearmL;
  // --today: the patient's programme first, then the session started from it, then the rating
  // (docs/client.md, "Today").
  std::optional<TodayState> today;
};

// What the player asked for this frame.
struct UiActions {
  std::optional<Mode> mode;
  std::optional<double> seek_s;
  std::optional<CameraPreset> camera;
  std::optional<ResetKind> reset;
  std::optional<std::int64_t> open_session;  // a session chosen in the history list
  std::optional<bool> record;                // true: Record expert; false: Stop
  TodayPress today;
};

void DrawPanels(const ViewState& view, UiState& ui, UiActions& actions, double now_s, int width,
                int height);

}  // namespace emotion::render

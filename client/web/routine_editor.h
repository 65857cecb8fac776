// The portal's routine editor (docs/portal.md, "The routine editor"): a take's timeline, the
// milestones proposed from its holds (AuthorRoutine), and a form to add, move, remove and word
// them, checked and saved as a new routine by the server. Plain functions: the form as typed, the
// draft it makes (RoutineFromDraft, emotion/authoring.h), the page and the timeline's data; the
// portal's handler makes the gRPC calls around them.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "emotion/authoring.h"
#include "emotion/skeleton.h"
#include "templates.h"

namespace emotion::web {

// One milestone of the form, as typed, so a bad value comes back to the page as it was sent.
struct EditorRow {
  std::string at_s, id, title, say, praise;
  std::string tolerance_deg, gate_hold_s, assist_after_s, widen_step_deg, widen_max_deg,
      skip_after_s;
  std::string weights;  // ten numbers, comma-separated, canonical segment order (hidden)
};

struct EditorForm {
  std::string id, title, start_s;
  std::string still_deg_per_s, min_hold_s;  // the stillness the holds were found with
  std::string assign;                       // a patient's account id, or empty
  std::vector<EditorRow> rows;
};

// The form of a draft (the proposal, or a routine the editor is asked to show).
EditorForm FormOf(const RoutineDraft& draft);

// The form from a POST's fields: `id`, `title`, `start_s`, `still`, `min_hold`, `assign`, and per
// milestone k `m<k>_at`, `m<k>_id`, `_title`, `_say`, `_praise`, `_tolerance`, `_hold`,
// `_assist`, `_widen_step`, `_widen_max`, `_skip`, `_weights`. The rows come in time order
// (rows whose time is not a number last). More than kMaxDraftMilestones rows fail.
Result<EditorForm> ReadEditorForm(const std::map<std::string, std::string>& fields);

// The draft the form says, every number checked: "milestone 3: the tolerance (degrees) 'abc' is
// not a number". What the numbers may be is RoutineFromDraft's to say.
Result<RoutineDraft> DraftFromForm(const EditorForm& form);

// What the page shows besides the form.
struct EditorPage {
  std::int64_t session_id = 0;
  std::string heading;    // "Session 7: Pat, sun-salutation, 2026-12-24 10:00"
  double duration_s = 0;  // of the take
  std::string like;       // the routine the proposal was matched to, or empty
  std::vector<std::pair<std::string, std::string>> routines;   // id, title: for `like`
  std::vector<std::pair<std::int64_t, std::string>> patients;  // id, name: for `assign`
  std::string notice;              // a success ("The server would take this routine...")
  std::string error;               // what was wrong
  std::vector<std::string> notes;  // the proposal's report lines, the file's pose notes
  std::array<double, kSegmentCount> worn_weights{};  // a new milestone's weights (unworn: 0)
  EditorForm form;
};

// What templates/editor.html shows of the page (the portal puts it in its layout, with body.js
// and editor.js, and adds the CSRF token).
View EditorView(const EditorPage& page);

// The timeline's data for editor.js, JSON: {"times": [s...], "points": [[60 numbers, mm]...],
// "speeds": [deg/s...], "worn": [10 booleans], "holds": [[from_s, to_s]...]}, the take's frames
// thinned to at most kMaxTimelineFrames (evenly, the last frame always kept); the points are the
// forward kinematics every program shares (skeleton.h), as the live view's are.
inline constexpr std::size_t kMaxTimelineFrames = 4000;
std::string TimelineJson(const Take& take, const StillnessOptions& stillness,
                         const BodyDimensions& body);

// The stillness of a GET's or POST's `still` and `min_hold` (empty: the defaults); fails naming
// the field that is not a number in range (above 0 to 360 deg/s; 0 to 60 s).
Result<StillnessOptions> ReadStillness(const std::string& still, const std::string& min_hold);

}  // namespace emotion::web

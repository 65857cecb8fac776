// The client's today screen (docs/client.md, "Today"): the patient's programme as the server
// reckons it (due today, done this week, the streak, the last sessions' scores) and the routines
// to start, in plain values; remote/today.h reads them from the server. The sentences the panel
// shows are made here, so that the tests read them without a window.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace emotion::render {

// What the today screen is doing: showing the programme, following a session it started, or
// asking how the session felt.
enum class TodayPhase { kToday, kSession, kRating };

struct TodayRoutine {
  std::string routine_id;
  std::string title;         // the routine's own, else its id
  double tolerance_deg = 0;  // the gate of its next session; 0: the routine's own
  double hold_s = 0;
  std::uint32_t sessions = 0;  // done under the current prescription
};

struct TodaySession {
  std::int64_t id = 0;
  std::int64_t started_unix = 0;
  std::string day;  // in the patient's time zone
  std::string routine_id;
  bool over = false;                                        // finished or ended
  double score = std::numeric_limits<double>::quiet_NaN();  // finished sessions only
  int exertion = -1;                                        // Borg CR10 when rated, else -1
  int pain = -1;
};

struct TodayView {
  bool prescribed = false;
  std::string today, from, until;  // days, "2026-12-25"
  bool in_programme = false;
  bool due_today = false;
  int due_this_week = 0, done_this_week = 0, left_this_week = 0;
  double week_percent = 0, four_weeks_percent = 0;
  int streak_weeks = 0;
  std::string note;  // the therapist's, to the patient
  // The prescription's routines; without one, the routines the patient may do.
  std::vector<TodayRoutine> routines;
  std::vector<TodaySession> recent;  // newest first
};

// What the patient pressed on the today screen this frame.
struct TodayPress {
  std::optional<std::string> start;         // Start on a routine
  bool end = false;                         // End session
  std::optional<std::pair<int, int>> rate;  // Save on the rating dialog: exertion, pain
  bool skip = false;                        // Not now
  bool refresh = false;                     // Refresh on the today screen
};

// The today screen as StepToday (remote/today.h) keeps it and the panels show it.
struct TodayState {
  TodayPhase phase = TodayPhase::kToday;
  TodayView view;
  std::int64_t session_id = 0;  // the session started, while it runs and while it is rated
  std::string routine_id;
  // The started session is on screen (its watch opened). Only then is the view's "routine
  // finished" the session's: otherwise it is the expert playing behind the programme.
  bool watching = false;
  std::string result;          // what happened, in words
  int exertion = 3, pain = 0;  // the rating dialog's sliders
  // A rating the server could not take yet: tried again from `retry_at` until `give_up_at`.
  std::optional<std::pair<int, int>> pending;
  double retry_at = 0, give_up_at = 0;
  // Back on the programme after a session whose score the server had not stored yet: the
  // programme is read again (from retry_at, every second) until it has, to say the comparison,
  // or until this time. 0: not waiting.
  double compare_until = 0;
};

// "A session is due today.", "Nothing is due today; 1 more this week.", "This week's sessions
// are done.", "Your programme starts on 2026-12-28.", "No programme has been prescribed yet.".
std::string DueLine(const TodayView& v);
// "This week: 2 of 3 done (67%). Over four weeks: 80%." Empty without a prescription.
std::string WeekLine(const TodayView& v);
// "3 weeks in a row kept to the programme." Empty without a streak.
std::string StreakLine(const TodayView& v);
// The scores of the last `count` finished sessions, oldest first: the progress line.
std::vector<float> ProgressLine(const TodayView& v, std::size_t count = 12);
// The newest finished session against the patient's own earlier ones (OwnComparisonSentence in
// emotion/programme.h). Empty without a finished session.
std::string OwnSummary(const TodayView& v);
// "Pain: 0 no pain at all" and the Borg CR10 words for the rating dialog's sliders.
std::string ExertionWords(int exertion);
std::string PainWords(int pain);

}  // namespace emotion::render

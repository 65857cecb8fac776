// The home programme's rules (docs/programme.md): what a therapist prescribes, which sessions a
// week it asks for, how far the patient has kept to it, and how a routine's gate tightens or
// loosens with the patient's scores. Pure: the server, the client and the portal give it the
// prescription, the days sessions were done on and today, and it answers; nothing here reads a
// clock, so tests give it any calendar.
//
// Days are calendar days (std::chrono::sys_days) in the patient's own time: whoever asks turns a
// session's time into the day it was done on where the patient lives. Weeks run Monday to Sunday
// (ISO 8601).
#pragma once

#include <chrono>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "emotion/routine.h"
#include "emotion/status.h"

namespace emotion {

using Day = std::chrono::sys_days;

// "2026-12-25" (ISO 8601, the only form): the day, or an error naming what was wrong.
Result<Day> ParseDay(std::string_view text);
std::string DayText(Day day);
// The Monday of `day`'s week.
Day WeekStart(Day day);

// How a routine's gate follows the patient: after `tighten_after` sessions in a row that score
// over `tighten_above`, the tolerance narrows by `step_deg`; after `loosen_after` in a row under
// `loosen_below`, it widens by as much; never past [min_tolerance_deg, max_tolerance_deg], the
// bounds the therapist allows. A change starts the count again.
struct Progression {
  bool enabled = false;
  double step_deg = 2;
  int tighten_after = 3;
  double tighten_above = 85;
  int loosen_after = 2;
  double loosen_below = 60;
  double min_tolerance_deg = 5;
  double max_tolerance_deg = 40;
};

// One routine of a programme with the gate's difficulty for this patient.
struct PrescribedRoutine {
  std::string routine_id;
  double tolerance_deg = 15;  // the gate's starting tolerance (the routine's own is a default)
  double hold_s = 1;          // how long a pose is held
  Progression progression;
};

// How often: `times_per_week` sessions on any days, or on the given `days` of the week. Exactly
// one of the two is set.
struct Frequency {
  int times_per_week = 0;
  std::vector<std::chrono::weekday> days;
};

struct Prescription {
  std::vector<PrescribedRoutine> routines;
  Frequency frequency;
  Day from{};   // the first day of the programme
  Day until{};  // its last day, inclusive
};

// What is wrong with `p`, naming the field ("routines[1].tolerance_deg: ..."), or ok.
Status CheckPrescription(const Prescription& p);

// Sessions asked for over [first, last] (days outside the programme ask for none; none when last
// is before first). With given
// days, each of them in the range is one; with times a week, each week asks for its times, less
// in a week the programme covers only part of (in proportion to the days it covers, rounded
// down, at least one if it covers any day), and a week not yet over asks for what is due by
// `last` in the same proportion.
int SessionsDue(const Prescription& p, Day first, Day last);

// How the patient keeps to the programme on `today`. A day counts once however many sessions
// were done on it, days outside the programme not at all; a session on another day than a given
// one still counts for its week, and a week's done never counts past what the week asks for.
struct Adherence {
  int due_this_week = 0;   // what this week asks for, by Sunday
  int done_this_week = 0;  // at most due_this_week
  int left_this_week = 0;  // due_this_week - done_this_week
  // Today is in the programme, no session was done today, and today is a given day or this week
  // still asks for sessions.
  bool due_today = false;
  // Done against due by today, in percent (100 when nothing was due, never more): this week so
  // far, and the four weeks that end with this one.
  double week_percent = 100;
  double four_weeks_percent = 100;
  // Weeks in a row, back from the last one over, that asked for sessions and got them all; this
  // week adds one once it has all it asks for.
  int streak_weeks = 0;
};
Adherence ComputeAdherence(const Prescription& p, const std::vector<Day>& done_days, Day today);

// One week of the programme: Monday `monday`, what the week asks for by Sunday, and the days
// done in it (at most that).
struct WeekTally {
  Day monday{};
  int due = 0;
  int done = 0;
};
// The `weeks` weeks that end with today's, oldest first; today's week is counted so far.
std::vector<WeekTally> WeeklyAdherence(const Prescription& p, const std::vector<Day>& done_days,
                                       Day today, int weeks);

// When a patient needs the therapist's attention (docs/programme.md, "Who needs attention").
// A clinic sets its own; these are the defaults.
struct AttentionThresholds {
  double four_weeks_below_percent = 75;  // adherence over four weeks under this
  double week_below_percent = 50;        // adherence this week so far under this, once one was due
  double score_drop = 10;       // the last three scores' mean this far under the three before
  double pain_rise = 2;         // the last three pain ratings' mean this far over those before
  int pain_at_least = 7;        // the newest pain rating at least this
  double skipped_share = 0.25;  // of the poses of the last five sessions, more let go than this
};

// What the attention rules read of one session: its score (NaN: none, ended early), its pain
// rating (-1: not rated), and of its poses how many the gate let go.
struct SessionSignal {
  double score = std::numeric_limits<double>::quiet_NaN();
  int pain = -1;
  int poses = 0;
  int skipped = 0;
};

// Why a patient needs attention: each reason broken, in words, with its figures. No reasons:
// none needed.
struct Attention {
  std::vector<std::string> reasons;
  bool operator==(const Attention&) const = default;
};
// `adherence`: none when nothing is prescribed; `recent`: the patient's live sessions, oldest
// first.
Attention AssessAttention(const Adherence* adherence, const std::vector<SessionSignal>& recent,
                          const AttentionThresholds& t);

// How the patient's newest finished session compares with their own earlier ones, not with the
// expert (docs/programme.md, "Encouragement"): its score against the mean of up to `window`
// finished sessions before it.
struct OwnComparison {
  bool any = false;        // there is a finished session to speak of
  double last = 0;         // its score, 0..100
  std::size_t before = 0;  // how many earlier sessions the mean is over, at most `window`
  double mean_before = 0;
  bool best = false;  // higher than every earlier one (of at least two)
};
// `scores`: the finished sessions' scores, oldest first.
OwnComparison CompareWithOwn(const std::vector<double>& scores, std::size_t window = 5);
// The comparison in a sentence or two, to show and to say: "82, 6 above your average of 76 over
// your last 5 sessions." Within 3 points it is "as steady as"; below, it says that coming counts.
// Empty when there is no session.
std::string OwnComparisonSentence(const OwnComparison& c);

// The gate's tolerance for the next session of `r`, from the scores (0..100, oldest first) of
// its sessions under this prescription: the starting tolerance moved by `r.progression`.
double NextToleranceDeg(const PrescribedRoutine& r, const std::vector<double>& scores);

// The routine as a session under a prescription runs it: every milestone's gate takes
// `tolerance_deg` and `hold_s` where given. The widening when a pose does not come keeps the
// room it had above the milestone's own tolerance.
void ApplyPrescribedGate(Routine& routine, std::optional<double> tolerance_deg,
                         std::optional<double> hold_s);

}  // namespace emotion

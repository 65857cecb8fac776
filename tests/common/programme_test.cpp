// The home programme's rules (emotion/programme.h, docs/programme.md) on a calendar the test
// gives: no clock is read.
#include "emotion/programme.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

using namespace emotion;
using std::chrono::Friday;
using std::chrono::Monday;
using std::chrono::Wednesday;

namespace {

Day D(const char* text) {
  Result<Day> day = ParseDay(text);
  REQUIRE(day.ok());
  return *day;
}

Prescription TimesAWeek(int times, const char* from, const char* until) {
  Prescription p;
  p.routines = {{"sun-salutation", 15, 1, {}}};
  p.frequency.times_per_week = times;
  p.from = D(from);
  p.until = D(until);
  return p;
}

Prescription OnDays(std::vector<std::chrono::weekday> days, const char* from, const char* until) {
  Prescription p = TimesAWeek(1, from, until);
  p.frequency.times_per_week = 0;
  p.frequency.days = std::move(days);
  return p;
}

std::vector<Day> Days(std::initializer_list<const char*> texts) {
  std::vector<Day> out;
  for (const char* t : texts) out.push_back(D(t));
  return out;
}

}  // namespace

TEST_CASE("programme: days are written and read as 2026-12-25, and weeks start on Monday") {
  CHECK(DayText(D("2026-12-25")) == "2026-12-25");
  CHECK(DayText(D("2028-02-29")) == "2028-02-29");
  CHECK(DayText(WeekStart(D("2026-12-25"))) == "2026-12-21");  // a Friday
  CHECK(DayText(WeekStart(D("2026-12-21"))) == "2026-12-21");
  CHECK(DayText(WeekStart(D("2027-01-03"))) == "2026-12-28");  // a Sunday
  for (const char* bad : {"2026-02-29", "2026-13-01", "2026-00-10", "26-12-25", "2026/12/25",
                          "2026-12-2x", "", "1999-12-31"}) {
    CAPTURE(bad);
    const Result<Day> day = ParseDay(bad);
    REQUIRE(!day.ok());
    CHECK_THAT(day.status().message(), Catch::Contains("no day"));
  }
}

TEST_CASE("programme: a prescription that cannot be kept is refused, naming the field") {
  Prescription p = TimesAWeek(3, "2026-12-01", "2027-02-28");
  CHECK(CheckPrescription(p).ok());
  auto refused = [](const Prescription& bad, const char* field) {
    const Status s = CheckPrescription(bad);
    REQUIRE(!s.ok());
    CHECK(s.message().rfind(field, 0) == 0);
  };
  Prescription both = p;
  both.frequency.days = {Monday};
  refused(both, "frequency:");
  Prescription none = p;
  none.frequency.times_per_week = 0;
  refused(none, "frequency:");
  Prescription daily_thrice = p;
  daily_thrice.frequency.times_per_week = 21;
  refused(daily_thrice, "frequency.times_per_week:");
  refused(OnDays({Monday, Monday}, "2026-12-01", "2027-01-01"), "frequency.days:");
  Prescription backwards = p;
  backwards.until = D("2026-11-30");
  refused(backwards, "until:");
  Prescription endless = p;
  endless.until = D("2036-01-01");
  refused(endless, "until:");
  Prescription empty = p;
  empty.routines.clear();
  refused(empty, "routines:");
  Prescription twice = p;
  twice.routines.push_back(p.routines[0]);
  refused(twice, "routines[1].routine_id:");
  Prescription bad_id = p;
  bad_id.routines[0].routine_id = "Sun Salutation!";
  refused(bad_id, "routines[0].routine_id:");
  Prescription loose = p;
  loose.routines[0].tolerance_deg = std::numeric_limits<double>::quiet_NaN();
  refused(loose, "routines[0].tolerance_deg:");
  Prescription long_hold = p;
  long_hold.routines[0].hold_s = 90;
  refused(long_hold, "routines[0].hold_s:");
  Prescription progression = p;
  progression.routines[0].progression.enabled = true;
  CHECK(CheckPrescription(progression).ok());
  Prescription outside = progression;
  outside.routines[0].progression.min_tolerance_deg = 20;  // above the starting 15
  refused(outside, "routines[0].progression:");
  Prescription crossed = progression;
  crossed.routines[0].progression.loosen_below = 90;
  refused(crossed, "routines[0].progression:");
}

TEST_CASE("programme: the sessions a prescription asks for, over whole and partial weeks") {
  // Monday, Wednesday and Friday from Wednesday 2 to Friday 18 December 2026.
  const Prescription days = OnDays({Monday, Wednesday, Friday}, "2026-12-02", "2026-12-18");
  CHECK(SessionsDue(days, D("2026-12-02"), D("2026-12-18")) == 2 + 3 + 3);
  CHECK(SessionsDue(days, D("2026-11-01"), D("2026-12-31")) == 8);  // nothing outside it
  CHECK(SessionsDue(days, D("2026-12-07"), D("2026-12-09")) == 2);  // Monday and Wednesday
  CHECK(SessionsDue(days, D("2026-12-08"), D("2026-12-08")) == 0);  // a Tuesday
  CHECK(SessionsDue(days, D("2026-12-11"), D("2026-12-07")) == 0);  // a range the wrong way
  // Three times a week from Thursday 3 December: that week covers four days and asks for one.
  const Prescription times = TimesAWeek(3, "2026-12-03", "2026-12-31");
  CHECK(SessionsDue(times, D("2026-12-03"), D("2026-12-06")) == 1);
  CHECK(SessionsDue(times, D("2026-12-07"), D("2026-12-13")) == 3);
  CHECK(SessionsDue(times, D("2026-12-07"), D("2026-12-09")) == 1);  // by Wednesday: 3 x 3/7
  CHECK(SessionsDue(times, D("2026-12-03"), D("2026-12-31")) == 1 + 3 + 3 + 3 + 1);
  // The days in a range add up to the range: Monday to Wednesday and Thursday to Sunday.
  CHECK(SessionsDue(times, D("2026-12-07"), D("2026-12-09")) +
            SessionsDue(times, D("2026-12-10"), D("2026-12-13")) ==
        3);
}

TEST_CASE("programme: adherence over a calendar, a day counted once, and the streak") {
  // Three times a week from Monday 30 November 2026. Weeks 1 and 2 kept (two sessions on the 11th
  // count once), week 3 one session, week 4 none, week 5 Monday.
  const Prescription p = TimesAWeek(3, "2026-11-30", "2027-03-31");
  const std::vector<Day> done =
      Days({"2026-11-30", "2026-12-02", "2026-12-04", "2026-12-07", "2026-12-09", "2026-12-11",
            "2026-12-11", "2026-12-14", "2026-12-28"});

  // Sunday of week 2: the week is kept and so was the one before.
  Adherence a = ComputeAdherence(p, done, D("2026-12-13"));
  CHECK(a.due_this_week == 3);
  CHECK(a.done_this_week == 3);
  CHECK(a.left_this_week == 0);
  CHECK_FALSE(a.due_today);
  CHECK(a.week_percent == 100);
  CHECK(a.four_weeks_percent == 100);
  CHECK(a.streak_weeks == 2);

  // Wednesday of week 5: on time this week (one by Wednesday), half over four weeks.
  a = ComputeAdherence(p, done, D("2026-12-30"));
  CHECK(a.due_this_week == 3);
  CHECK(a.done_this_week == 1);
  CHECK(a.left_this_week == 2);
  CHECK(a.due_today);
  CHECK(a.week_percent == 100);
  // Weeks 2 to 4 asked for 9 and got 4, this week so far 1 of 1.
  CHECK(a.four_weeks_percent == Approx(100.0 * 5 / 10));
  CHECK(a.streak_weeks == 0);

  // Sunday of week 4: nothing this week.
  a = ComputeAdherence(p, done, D("2026-12-27"));
  CHECK(a.done_this_week == 0);
  CHECK(a.week_percent == 0);
  CHECK(a.due_today);
  CHECK(a.four_weeks_percent == Approx(100.0 * 7 / 12));

  // Before the programme and after it, nothing is due.
  a = ComputeAdherence(p, done, D("2026-11-20"));
  CHECK(a.due_this_week == 0);
  CHECK_FALSE(a.due_today);
  CHECK(a.week_percent == 100);
  CHECK(a.streak_weeks == 0);
  a = ComputeAdherence(p, {}, D("2027-05-05"));
  CHECK(a.due_this_week == 0);
  CHECK_FALSE(a.due_today);
}

TEST_CASE("programme: on given days, a session on another day counts for its week") {
  const Prescription p = OnDays({Monday, Wednesday, Friday}, "2026-12-02", "2026-12-18");
  const std::vector<Day> done = Days({"2026-12-07", "2026-12-08", "2026-12-19"});
  Adherence a = ComputeAdherence(p, done, D("2026-12-10"));  // Thursday
  CHECK(a.due_this_week == 3);
  CHECK(a.done_this_week == 2);  // Monday, and Tuesday for Wednesday
  CHECK(a.week_percent == 100);  // Monday and Wednesday were due by Thursday
  CHECK_FALSE(a.due_today);      // Thursday is no given day
  CHECK(ComputeAdherence(p, done, D("2026-12-11")).due_today);  // Friday is
  // Saturday 19th is after the programme: it counts for nothing.
  a = ComputeAdherence(p, done, D("2026-12-20"));
  CHECK(a.done_this_week == 0);
  CHECK(a.week_percent == 0);
  CHECK(a.streak_weeks == 0);
}

TEST_CASE("programme: the gate tightens with scores that rise and loosens with scores that fall") {
  PrescribedRoutine r{"sun-salutation", 15, 1, {}};
  r.progression = {true, 2, 3, 85, 2, 60, 9, 19};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK(NextToleranceDeg(r, {}) == 15);
  CHECK(NextToleranceDeg(r, {90, 90}) == 15);
  CHECK(NextToleranceDeg(r, {90, 90, 90}) == 13);
  CHECK(NextToleranceDeg(r, {90, 90, 80, 90, 90}) == 15);   // an 80 starts the count again
  CHECK(NextToleranceDeg(r, {90, 90, nan, 90, 90}) == 15);  // so does a session without a score
  // A player who improves: each three good sessions narrow it, down to the bound of 9.
  std::vector<double> rising(12, 92);
  CHECK(NextToleranceDeg(r, rising) == 9);
  // Then falls back: two poor sessions widen it.
  std::vector<double> falls = rising;
  falls.insert(falls.end(), {55, 50});
  CHECK(NextToleranceDeg(r, falls) == 11);
  falls.insert(falls.end(), {40, 40, 40, 40, 40, 40, 40, 40, 40, 40});
  CHECK(NextToleranceDeg(r, falls) == 19);  // five more widenings would pass the bound of 19
  // Without a progression the starting tolerance stays whatever the scores.
  r.progression.enabled = false;
  CHECK(NextToleranceDeg(r, falls) == 15);
}

TEST_CASE("programme: the weeks' tallies for the chart, this week's so far") {
  // Three a week from Thursday 2026-12-03 (that week covers four days: one asked).
  const Prescription p = TimesAWeek(3, "2026-12-03", "2027-02-28");
  const auto done = Days({"2026-12-04", "2026-12-07", "2026-12-09", "2026-12-09", "2026-12-11",
                          "2026-12-12", "2026-12-15"});
  const std::vector<WeekTally> weeks = WeeklyAdherence(p, done, D("2026-12-16"), 4);
  REQUIRE(weeks.size() == 4);
  CHECK(weeks[0].monday == D("2026-11-23"));  // before the programme
  CHECK(weeks[0].due == 0);
  CHECK(weeks[0].done == 0);
  CHECK(weeks[1].monday == D("2026-11-30"));
  CHECK(weeks[1].due == 1);
  CHECK(weeks[1].done == 1);
  CHECK(weeks[2].due == 3);
  CHECK(weeks[2].done == 3);  // four days done, capped at three
  CHECK(weeks[3].monday == D("2026-12-14"));
  CHECK(weeks[3].due == 3);   // by Sunday
  CHECK(weeks[3].done == 1);  // so far
}

TEST_CASE("programme: who needs attention, and why") {
  const AttentionThresholds t;
  auto session = [](double score, int pain = -1, int skipped = 0) {
    return SessionSignal{score, pain, 12, skipped};
  };
  Adherence kept;
  kept.week_percent = 100;
  kept.four_weeks_percent = 90;
  const std::vector<SessionSignal> steady = {session(80), session(82), session(81),
                                             session(79), session(83), session(80)};
  CHECK(AssessAttention(&kept, steady, t).reasons.empty());
  CHECK(AssessAttention(nullptr, {}, t).reasons.empty());

  // Missed sessions: over four weeks first, this week only when four weeks are kept to.
  Adherence missed = kept;
  missed.four_weeks_percent = 57.1;
  CHECK(AssessAttention(&missed, steady, t).reasons ==
        std::vector<std::string>{"adherence 57% over four weeks"});
  Adherence slow_week = kept;
  slow_week.week_percent = 0;
  CHECK(AssessAttention(&slow_week, steady, t).reasons ==
        std::vector<std::string>{"adherence 0% this week"});

  // Scores falling: the last three against the three before, by the clinic's margin; a session
  // ended early (no score) is left out.
  const std::vector<SessionSignal> falling = {session(85), session(84), session(86), session(NAN),
                                              session(70), session(72), session(71)};
  CHECK(
      AssessAttention(&kept, falling, t).reasons ==
      std::vector<std::string>{"scores falling: 71 in the last three sessions against 85 before"});
  AttentionThresholds lenient = t;
  lenient.score_drop = 20;
  CHECK(AssessAttention(&kept, falling, lenient).reasons.empty());

  // Pain: high after the last rated session, or rising.
  std::vector<SessionSignal> hurting = steady;
  hurting.back().pain = 8;
  CHECK(AssessAttention(&kept, hurting, t).reasons ==
        std::vector<std::string>{"pain 8 of 10 after the last rated session"});
  const std::vector<SessionSignal> rising = {session(80, 1), session(80, 1), session(80, 2),
                                             session(80, 4), session(80, 3), session(80, 4)};
  CHECK(AssessAttention(&kept, rising, t).reasons ==
        std::vector<std::string>{"pain rising: 3.7 in the last three ratings against 1.3"});

  // Poses let go at the gate: over the last five sessions.
  std::vector<SessionSignal> skipping = steady;
  for (std::size_t i = 1; i < skipping.size(); ++i) skipping[i].skipped = 4;  // 20 of 60
  CHECK(AssessAttention(&kept, skipping, t).reasons ==
        std::vector<std::string>{"20 of 60 poses let go at the gate in the last sessions"});
  skipping[1].skipped = skipping[2].skipped = 0;  // 12 of 60: not over a quarter
  CHECK(AssessAttention(&kept, skipping, t).reasons.empty());

  // Every reason at once.
  std::vector<SessionSignal> all = falling;
  all.back().pain = 9;
  for (SessionSignal& s : all) s.skipped = 6;
  CHECK(AssessAttention(&missed, all, t).reasons.size() == 4);
}

TEST_CASE("programme: the newest session against the patient's own earlier ones") {
  const double none = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(CompareWithOwn({}).any);
  CHECK(OwnComparisonSentence(CompareWithOwn({none})).empty());

  const OwnComparison first = CompareWithOwn({none, 71.6});
  CHECK(first.any);
  CHECK(first.before == 0);
  CHECK(OwnComparisonSentence(first) ==
        "Your first session scored 72. The next ones will be measured against it.");

  // Sessions without a score (ended early) are passed over; the mean is of the last five.
  const OwnComparison up = CompareWithOwn({90, 70, none, 74, 76, 78, 72, 82});
  CHECK(up.before == 5);
  CHECK(up.mean_before == Approx(74));
  CHECK_FALSE(up.best);  // 90 was higher, six sessions ago
  CHECK(OwnComparisonSentence(up) ==
        "You scored 82, 8 above your average of 74 over your last 5 sessions.");

  const OwnComparison best = CompareWithOwn({60, 70, 80.4});
  CHECK(best.best);
  CHECK(OwnComparisonSentence(best) ==
        "You scored 80, your best so far: 15 above your average of 65 over your last 2 sessions.");
  CHECK(OwnComparisonSentence(CompareWithOwn({80, 80.2})) ==
        "You scored 80, as steady as your session before (80).");
  // Halves round up in the figures as in their difference: 72.5 is 73, three above 70.
  CHECK(OwnComparisonSentence(CompareWithOwn({70, 72.5})) ==
        "You scored 73, 3 above your session before (70).");
  CHECK(OwnComparisonSentence(CompareWithOwn({75, 77, 76, 74.1})) ==
        "You scored 74, as steady as your last 3 sessions (76 on average).");
  CHECK(OwnComparisonSentence(CompareWithOwn({80, 82, 78, 66})) ==
        "You scored 66, under your average of 80 over your last 3 sessions. Some days are "
        "harder; what counts is that you came.");
}

#include "emotion/programme.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "emotion/routine.h"

namespace emotion {
namespace {

using std::chrono::days;

constexpr std::size_t kMaxRoutines = 20;
constexpr int kMaxTimesPerWeek = 14;  // twice a day
constexpr int kMaxProgrammeDays = 3 * 366;

int DaysIn(Day first, Day last) { return last < first ? 0 : (last - first).count() + 1; }

Day Later(Day a, Day b) { return a < b ? b : a; }
Day Earlier(Day a, Day b) { return a < b ? a : b; }

bool GivenDay(const Frequency& f, Day day) {
  const std::chrono::weekday wd{day};
  return std::find(f.days.begin(), f.days.end(), wd) != f.days.end();
}

// What the week starting on Monday `week` asks for, by the end of `last` (a day in that week).
int DueInWeek(const Prescription& p, Day week, Day last) {
  const Day first = Later(week, p.from), end = Earlier(last, p.until);
  if (end < first) return 0;
  if (!p.frequency.days.empty()) {
    int n = 0;
    for (Day d = first; d <= end; d += days(1)) n += GivenDay(p.frequency, d) ? 1 : 0;
    return n;
  }
  const int covered = DaysIn(Later(week, p.from), Earlier(week + days(6), p.until));
  const int times = p.frequency.times_per_week;
  const int whole = covered == 7 ? times : std::max(1, times * covered / 7);
  const int elapsed = DaysIn(first, end);
  return elapsed == covered ? whole : whole * elapsed / covered;
}

// The days done in [first, last] within the programme, at most `cap`.
int DoneIn(const Prescription& p, const std::set<Day>& done, Day first, Day last, int cap) {
  first = Later(first, p.from);
  last = Earlier(last, p.until);
  int n = 0;
  for (auto it = done.lower_bound(first); it != done.end() && *it <= last; ++it) ++n;
  return std::min(n, cap);
}

// A whole week gone by, Monday `week` to Sunday: what it asked for and what of that was done.
struct PastWeek {
  int asked = 0, done = 0;
};
PastWeek Tally(const Prescription& p, const std::set<Day>& done, Day week) {
  const int asked = DueInWeek(p, week, week + days(6));
  return {asked, DoneIn(p, done, week, week + days(6), asked)};
}

double Percent(int done, int due) { return due == 0 ? 100.0 : std::min(100.0, 100.0 * done / due); }

Status Field(const std::string& where, const std::string& what) {
  return Status::InvalidArgument(where + ": " + what);
}

Status CheckRoutine(const PrescribedRoutine& r, const std::string& at) {
  if (!ValidRoutineId(r.routine_id))
    return Field(at + ".routine_id", "'" + r.routine_id + "' is no routine id");
  if (!(r.tolerance_deg > 0 && r.tolerance_deg <= 90))
    return Field(at + ".tolerance_deg", "must be over 0 and at most 90 degrees");
  if (!(r.hold_s >= 0 && r.hold_s <= 60))
    return Field(at + ".hold_s", "must be from 0 to 60 seconds");
  const Progression& g = r.progression;
  if (!g.enabled) return Status::Ok();
  const std::string pg = at + ".progression";
  if (!(g.step_deg > 0 && g.step_deg <= 20))
    return Field(pg + ".step_deg", "must be over 0 and at most 20 degrees");
  if (g.tighten_after < 1 || g.tighten_after > 100 || g.loosen_after < 1 || g.loosen_after > 100)
    return Field(pg, "a change must follow 1 to 100 sessions in a row");
  if (!(g.tighten_above >= 0 && g.tighten_above <= 100 && g.loosen_below >= 0 &&
        g.loosen_below <= 100))
    return Field(pg, "the scores that tighten and loosen are from 0 to 100");
  if (!(g.loosen_below < g.tighten_above))
    return Field(pg, "the score that loosens must be under the one that tightens");
  if (!(g.min_tolerance_deg > 0 && g.min_tolerance_deg <= r.tolerance_deg &&
        r.tolerance_deg <= g.max_tolerance_deg && g.max_tolerance_deg <= 90))
    return Field(pg, "the bounds must hold the starting tolerance, within 0 to 90 degrees");
  return Status::Ok();
}

}  // namespace

Result<Day> ParseDay(std::string_view text) {
  const auto digits = [&](std::size_t from, std::size_t n) {
    int v = 0;
    for (std::size_t i = from; i < from + n; ++i) {
      if (text[i] < '0' || text[i] > '9') return -1;
      v = v * 10 + (text[i] - '0');
    }
    return v;
  };
  if (text.size() != 10 || text[4] != '-' || text[7] != '-')
    return Status::InvalidArgument("'" + std::string(text.substr(0, 40)) +
                                   "' is no day: write it as 2026-12-25");
  const int y = digits(0, 4), m = digits(5, 2), d = digits(8, 2);
  const std::chrono::year_month_day ymd{std::chrono::year(y), std::chrono::month(m),
                                        std::chrono::day(d)};
  if (y < 2000 || m < 0 || d < 0 || !ymd.ok())
    return Status::InvalidArgument("'" + std::string(text) + "' is no day there is (2000 on)");
  return Day(ymd);
}

std::string DayText(Day day) {
  const std::chrono::year_month_day ymd{day};
  char buf[16];
  std::snprintf(buf, sizeof buf, "%04d-%02u-%02u", static_cast<int>(ymd.year()),
                static_cast<unsigned>(ymd.month()), static_cast<unsigned>(ymd.day()));
  return buf;
}

Day WeekStart(Day day) {
  const std::chrono::weekday wd{day};
  return day - days(wd.iso_encoding() - 1);
}

Status CheckPrescription(const Prescription& p) {
  if (p.routines.empty() || p.routines.size() > kMaxRoutines)
    return Field("routines", "a programme has 1 to 20 routines");
  std::set<std::string> ids;
  for (std::size_t i = 0; i < p.routines.size(); ++i) {
    const std::string at = "routines[" + std::to_string(i) + "]";
    if (Status s = CheckRoutine(p.routines[i], at); !s.ok()) return s;
    if (!ids.insert(p.routines[i].routine_id).second)
      return Field(at + ".routine_id", p.routines[i].routine_id + " is in the programme twice");
  }
  const Frequency& f = p.frequency;
  if ((f.times_per_week != 0) == !f.days.empty())
    return Field("frequency", "either times a week or the days of the week, not both");
  if (f.days.empty() && (f.times_per_week < 1 || f.times_per_week > kMaxTimesPerWeek))
    return Field("frequency.times_per_week", "must be 1 to 14");
  std::set<unsigned> seen;
  for (const std::chrono::weekday& d : f.days) {
    if (!d.ok() || !seen.insert(d.iso_encoding()).second)
      return Field("frequency.days", "each day of the week at most once");
  }
  if (p.until < p.from) return Field("until", DayText(p.until) + " is before " + DayText(p.from));
  if (DaysIn(p.from, p.until) > kMaxProgrammeDays)
    return Field("until", "a programme runs at most three years");
  return Status::Ok();
}

int SessionsDue(const Prescription& p, Day first, Day last) {
  if (last < first) return 0;
  int n = 0;
  for (Day week = WeekStart(first); week <= last; week += days(7)) {
    const Day from = Later(week, first), to = Earlier(week + days(6), last);
    n += DueInWeek(p, week, to) - (from > week ? DueInWeek(p, week, from - days(1)) : 0);
  }
  return n;
}

Adherence ComputeAdherence(const Prescription& p, const std::vector<Day>& done_days, Day today) {
  const std::set<Day> done(done_days.begin(), done_days.end());
  const Day week = WeekStart(today);
  Adherence a;
  a.due_this_week = DueInWeek(p, week, week + days(6));
  const int due_so_far = DueInWeek(p, week, today);
  a.done_this_week = DoneIn(p, done, week, today, a.due_this_week);
  a.left_this_week = a.due_this_week - a.done_this_week;
  const bool in_programme = p.from <= today && today <= p.until;
  const bool asks_today =
      p.frequency.days.empty() ? a.left_this_week > 0 : GivenDay(p.frequency, today);
  a.due_today = in_programme && done.count(today) == 0 && asks_today;
  a.week_percent = Percent(std::min(a.done_this_week, due_so_far), due_so_far);

  int due = due_so_far, got = std::min(a.done_this_week, due_so_far);
  for (int back = 1; back < 4; ++back) {
    const PastWeek w = Tally(p, done, week - days(7 * back));
    due += w.asked;
    got += w.done;
  }
  a.four_weeks_percent = Percent(got, due);

  for (Day monday = week - days(7);; monday -= days(7)) {
    const PastWeek w = Tally(p, done, monday);
    if (w.asked == 0 || w.done < w.asked) break;
    ++a.streak_weeks;
  }
  if (a.due_this_week > 0 && a.left_this_week == 0) ++a.streak_weeks;
  return a;
}

std::vector<WeekTally> WeeklyAdherence(const Prescription& p, const std::vector<Day>& done_days,
                                       Day today, int weeks) {
  const std::set<Day> done(done_days.begin(), done_days.end());
  const Day week = WeekStart(today);
  std::vector<WeekTally> out;
  for (int back = weeks - 1; back >= 0; --back) {
    const Day monday = week - days(7 * back);
    const PastWeek w = Tally(p, done, monday);
    // This week: what it asks for by Sunday, and what is done so far.
    out.push_back({monday, w.asked, back == 0 ? DoneIn(p, done, monday, today, w.asked) : w.done});
  }
  return out;
}

namespace {

// The mean of the finite values among `values`, NaN when there is none.
double MeanOf(const std::vector<double>& values) {
  double sum = 0;
  int n = 0;
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    sum += v;
    ++n;
  }
  return n > 0 ? sum / n : std::numeric_limits<double>::quiet_NaN();
}

// A whole number as people round it, a half away from zero (printf's "%.0f" rounds it to even):
// as std::lround rounds the differences said beside it.
std::string Fixed(double v) {
  if (std::isfinite(v) && std::abs(v) < 1e15) return std::to_string(std::lround(v));
  char text[32];
  std::snprintf(text, sizeof text, "%.0f", v);
  return text;
}

// The last three values against the three before them: both means, when there are six.
bool LastAgainstBefore(const std::vector<double>& values, double* last, double* before) {
  if (values.size() < 6) return false;
  const auto end = values.end();
  *last = MeanOf(std::vector<double>(end - 3, end));
  *before = MeanOf(std::vector<double>(end - 6, end - 3));
  return std::isfinite(*last) && std::isfinite(*before);
}

}  // namespace

Attention AssessAttention(const Adherence* adherence, const std::vector<SessionSignal>& recent,
                          const AttentionThresholds& t) {
  Attention a;
  if (adherence) {
    if (adherence->four_weeks_percent < t.four_weeks_below_percent) {
      a.reasons.push_back("adherence " + Fixed(adherence->four_weeks_percent) +
                          "% over four weeks");
    } else if (adherence->week_percent < t.week_below_percent) {
      a.reasons.push_back("adherence " + Fixed(adherence->week_percent) + "% this week");
    }
  }
  std::vector<double> scores, pains;
  for (const SessionSignal& s : recent) {
    if (std::isfinite(s.score)) scores.push_back(s.score);
    if (s.pain >= 0) pains.push_back(s.pain);
  }
  double last = 0, before = 0;
  if (LastAgainstBefore(scores, &last, &before) && before - last >= t.score_drop) {
    a.reasons.push_back("scores falling: " + Fixed(last) + " in the last three sessions against " +
                        Fixed(before) + " before");
  }
  if (!pains.empty() && pains.back() >= t.pain_at_least) {
    a.reasons.push_back("pain " + Fixed(pains.back()) + " of 10 after the last rated session");
  } else if (LastAgainstBefore(pains, &last, &before) && last - before >= t.pain_rise) {
    char text[96];
    std::snprintf(text, sizeof text, "pain rising: %.1f in the last three ratings against %.1f",
                  last, before);
    a.reasons.emplace_back(text);
  }
  int poses = 0, skipped = 0;
  for (std::size_t i = recent.size() > 5 ? recent.size() - 5 : 0; i < recent.size(); ++i) {
    poses += recent[i].poses;
    skipped += recent[i].skipped;
  }
  if (poses > 0 && static_cast<double>(skipped) / poses > t.skipped_share) {
    a.reasons.push_back(std::to_string(skipped) + " of " + std::to_string(poses) +
                        " poses let go at the gate in the last sessions");
  }
  return a;
}

double NextToleranceDeg(const PrescribedRoutine& r, const std::vector<double>& scores) {
  const Progression& g = r.progression;
  double t = r.tolerance_deg;
  if (!g.enabled) return t;
  int over = 0, under = 0;
  for (double score : scores) {
    // A session with no score (ended early) is neither good nor bad: the count starts again.
    over = std::isfinite(score) && score > g.tighten_above ? over + 1 : 0;
    under = std::isfinite(score) && score < g.loosen_below ? under + 1 : 0;
    if (over == g.tighten_after) {
      t = std::max(g.min_tolerance_deg, t - g.step_deg);
      over = 0;
    } else if (under == g.loosen_after) {
      t = std::min(g.max_tolerance_deg, t + g.step_deg);
      under = 0;
    }
  }
  return t;
}

void ApplyPrescribedGate(Routine& routine, std::optional<double> tolerance_deg,
                         std::optional<double> hold_s) {
  for (Milestone& m : routine.milestones) {
    if (tolerance_deg) {
      const double room = std::max(0.0, m.gate.widen_max_deg - m.gate.tolerance_deg);
      m.gate.tolerance_deg = *tolerance_deg;
      m.gate.widen_max_deg = std::min(180.0, *tolerance_deg + room);  // session_gates bound
    }
    if (hold_s) m.gate.hold_s = *hold_s;
  }
}

OwnComparison CompareWithOwn(const std::vector<double>& scores, std::size_t window) {
  OwnComparison c;
  std::vector<double> finite;
  for (double v : scores)
    if (std::isfinite(v)) finite.push_back(v);
  if (finite.empty()) return c;
  c.any = true;
  c.last = finite.back();
  const std::size_t earlier = finite.size() - 1;
  c.before = std::min(window, earlier);
  if (c.before == 0) return c;
  const auto last = finite.end() - 1;
  c.mean_before = MeanOf(std::vector<double>(last - static_cast<std::ptrdiff_t>(c.before), last));
  c.best = earlier >= 2 && std::all_of(finite.begin(), last, [&](double v) { return v < c.last; });
  return c;
}

std::string OwnComparisonSentence(const OwnComparison& c) {
  if (!c.any) return "";
  const std::string last = "You scored " + Fixed(c.last);
  if (c.before == 0) {
    return "Your first session scored " + Fixed(c.last) +
           ". The next ones will be measured against it.";
  }
  // The difference of the figures as written, so that the sentence adds up.
  const long diff = std::lround(c.last) - std::lround(c.mean_before);
  const std::string mean = Fixed(c.mean_before);
  const std::string sessions = "your last " + std::to_string(c.before) + " sessions";
  const std::string against = c.before == 1 ? "your session before (" + mean + ")"
                                            : "your average of " + mean + " over " + sessions;
  if (c.best) {
    return last + ", your best so far" +
           (diff >= 1 ? ": " + std::to_string(diff) + " above " + against : std::string()) + ".";
  }
  if (diff >= 3) return last + ", " + std::to_string(diff) + " above " + against + ".";
  if (diff > -3) {
    return last + ", as steady as " +
           (c.before == 1 ? "your session before (" + mean + ")"
                          : sessions + " (" + mean + " on average)") +
           ".";
  }
  return last + ", under " + against + ". Some days are harder; what counts is that you came.";
}

}  // namespace emotion

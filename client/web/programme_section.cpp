#include "programme_section.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "emotion/client/report_source.h"
#include "emotion/v1/names.h"

namespace emotion::web {

namespace {

constexpr const char* kDayFields[] = {"day_mon", "day_tue", "day_wed", "day_thu",
                                      "day_fri", "day_sat", "day_sun"};
constexpr std::size_t kMaxNoteBytes = 2000;

std::string Number(double v, const char* format = "%.0f") {
  if (!std::isfinite(v)) return "\u2013";
  char text[32];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

// A whole form field as a finite number, or nothing.
std::optional<double> NumberOf(const std::string& text) {
  if (text.empty() || text.size() > 32) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

View VersionView(const v1::PrescriptionVersion& v) {
  const v1::Prescription& p = v.prescription();
  ViewList routines;
  for (const v1::PrescribedRoutine& r : p.routines()) {
    View row = ViewObject{{"id", r.routine_id()},
                          {"tolerance", Number(r.tolerance_deg())},
                          {"hold", Number(r.hold_s(), "%.1f")}};
    if (r.progression().enabled()) {
      const v1::ProgressionRule& g = r.progression();
      row.set("progression",
              Number(g.step_deg()) + "\u00b0 after " + std::to_string(g.tighten_after()) +
                  " over " + Number(g.tighten_above()) + " or " + std::to_string(g.loosen_after()) +
                  " under " + Number(g.loosen_below()) + ", within " +
                  Number(g.min_tolerance_deg()) + "\u2013" + Number(g.max_tolerance_deg()) +
                  "\u00b0");
    }
    routines.push_back(std::move(row));
  }
  View view = ViewObject{{"version", std::to_string(v.version())},
                         {"date", client::DateText(v.created_unix())},
                         {"how_often", v1::FrequencyText(p, v1::DayWords::kTitles)},
                         {"from", p.from()},
                         {"until", p.until()},
                         {"time_zone", p.time_zone().empty() ? "UTC" : p.time_zone()},
                         {"routines", routines}};
  Optional(view, "note", p.note());
  return view;
}

// The adherence chart's bars: per week what was asked (the outline) and what was done (filled),
// on a scale of the most any week asked.
View Chart(const v1::Programme& m) {
  std::uint32_t top = 1;
  for (const v1::WeekAdherence& w : m.weeks()) top = std::max({top, w.due(), w.done()});
  ViewList bars;
  constexpr double kWidth = 40, kHeight = 100;
  for (int i = 0; i < m.weeks_size(); ++i) {
    const v1::WeekAdherence& w = m.weeks(i);
    const double due_h = kHeight * w.due() / top, done_h = kHeight * w.done() / top;
    bars.push_back(ViewObject{{"x", Number(i * kWidth + 6)},
                              {"label_x", Number(i * kWidth + 20)},
                              {"due_y", Number(kHeight + 4 - due_h, "%.1f")},
                              {"due_h", Number(due_h, "%.1f")},
                              {"done_y", Number(kHeight + 4 - done_h, "%.1f")},
                              {"done_h", Number(done_h, "%.1f")},
                              {"label", w.monday().size() == 10 ? w.monday().substr(5) : ""},
                              {"text", "week of " + w.monday() + ": " + std::to_string(w.done()) +
                                           " of " + std::to_string(w.due()) + " done"}});
  }
  return ViewObject{{"width", Number(m.weeks_size() * kWidth + 12)}, {"bars", bars}};
}

// The form's fields as the current version has them (empty ones for a first prescription).
View FormView(const v1::Programme& m,
              const std::vector<std::pair<std::string, std::string>>& routines) {
  const v1::Prescription& p = m.current().prescription();
  ViewList rows;
  for (int i = 0; i < kFormRoutines; ++i) {
    const v1::PrescribedRoutine* r = i < p.routines_size() ? &p.routines(i) : nullptr;
    ViewList options;
    for (const auto& [id, title] : routines) {
      options.push_back(ViewObject{
          {"id", id}, {"title", title}, {"selected", r != nullptr && r->routine_id() == id}});
    }
    rows.push_back(ViewObject{{"n", std::to_string(i)},
                              {"options", options},
                              {"tolerance", r ? Number(r->tolerance_deg(), "%g") : "15"},
                              {"hold", r ? Number(r->hold_s(), "%g") : "1"}});
  }
  ViewList days;
  for (std::uint32_t d = 1; d <= 7; ++d) {
    const bool on = std::find(p.days().begin(), p.days().end(), d) != p.days().end();
    days.push_back(
        ViewObject{{"field", kDayFields[d - 1]}, {"title", v1::kDayTitles[d - 1]}, {"on", on}});
  }
  const bool progression = p.routines_size() > 0 && p.routines(0).progression().enabled();
  View view = ViewObject{
      {"rows", rows},
      {"days", days},
      {"on_days", p.days_size() > 0},
      {"times", p.times_per_week() > 0 ? std::to_string(p.times_per_week()) : std::string("3")},
      {"from", p.from().empty() ? m.today() : p.from()},
      {"until", p.until()},
      {"time_zone", p.time_zone()},
      {"note", p.note()},
      {"progression", progression}};
  if (progression) {
    view.set("min_deg", Number(p.routines(0).progression().min_tolerance_deg(), "%g"));
    view.set("max_deg", Number(p.routines(0).progression().max_tolerance_deg(), "%g"));
  }
  return view;
}

}  // namespace

Attention AttentionOf(const v1::Programme& m, const AttentionThresholds& t) {
  std::vector<SessionSignal> signals;
  for (auto it = m.recent().rbegin(); it != m.recent().rend(); ++it) {
    const bool finished = it->state() == v1::SESSION_STATE_FINISHED;
    if (!finished && it->state() != v1::SESSION_STATE_ENDED) continue;  // still running
    signals.push_back({finished ? it->score() : std::numeric_limits<double>::quiet_NaN(),
                       it->rated() ? static_cast<int>(it->pain()) : -1,
                       static_cast<int>(it->poses()), static_cast<int>(it->skipped_poses())});
  }
  if (!m.has_current()) return AssessAttention(nullptr, signals, t);
  Adherence a;
  a.week_percent = m.week_percent();
  a.four_weeks_percent = m.four_weeks_percent();
  return AssessAttention(&a, signals, t);
}

View ProgrammeSection(const v1::Programme& m, const std::vector<v1::PrescriptionVersion>& versions,
                      const std::vector<std::pair<std::string, std::string>>& routines) {
  View view = ViewObject{{"form", FormView(m, routines)}, {"today", m.today()}};
  if (!m.has_current()) return view;
  View current = VersionView(m.current());
  ViewList next;
  for (const v1::RoutineToday& r : m.routines()) {
    next.push_back(ViewObject{{"id", r.routine_id()},
                              {"tolerance", Number(r.next_tolerance_deg())},
                              {"hold", Number(r.hold_s(), "%.1f")},
                              {"sessions", std::to_string(r.sessions_this_version())}});
  }
  current.set("next", next);
  current.set("in_programme", m.in_programme());
  current.set("due_today", m.due_today());
  current.set("done", std::to_string(m.done_this_week()));
  current.set("due", std::to_string(m.due_this_week()));
  current.set("week_percent", Number(m.week_percent()));
  current.set("four_weeks_percent", Number(m.four_weeks_percent()));
  current.set("streak", std::to_string(m.streak_weeks()));
  current.set("chart", Chart(m));
  view.set("current", current);
  ViewList older;
  for (const v1::PrescriptionVersion& v : versions) older.push_back(VersionView(v));
  view.set("versions", older);
  return view;
}

Result<v1::Prescription> PrescriptionFromForm(
    const std::function<const std::string&(const std::string&)>& field) {
  v1::Prescription p;
  for (int i = 0; i < kFormRoutines; ++i) {
    const std::string n = std::to_string(i);
    const std::string& id = field("routine_" + n);
    if (id.empty()) continue;
    const auto tolerance = NumberOf(field("tolerance_" + n));
    const auto hold = NumberOf(field("hold_" + n));
    if (!tolerance)
      return Status::InvalidArgument("Routine " + std::to_string(i + 1) +
                                     ": the tolerance is no number.");
    if (!hold)
      return Status::InvalidArgument("Routine " + std::to_string(i + 1) +
                                     ": the hold is no number.");
    v1::PrescribedRoutine* r = p.add_routines();
    r->set_routine_id(id);
    r->set_tolerance_deg(*tolerance);
    r->set_hold_s(*hold);
  }
  if (field("frequency") == "days") {
    for (std::uint32_t d = 1; d <= 7; ++d) {
      if (!field(kDayFields[d - 1]).empty()) p.add_days(d);
    }
  } else {
    const auto times = NumberOf(field("times_per_week"));
    if (!times || *times < 0 || *times > 1000 || std::floor(*times) != *times)
      return Status::InvalidArgument("Sessions a week: give a whole number.");
    p.set_times_per_week(static_cast<std::uint32_t>(*times));
  }
  p.set_from(field("from"));
  p.set_until(field("until"));
  p.set_time_zone(field("time_zone"));
  if (field("note").size() > kMaxNoteBytes)
    return Status::InvalidArgument("The note is longer than 2000 characters.");
  p.set_note(field("note"));
  if (!field("progression").empty()) {
    v1::ProgressionRule rule;
    rule.set_enabled(true);
    for (const auto& [name, set] :
         {std::pair{"min_deg", &v1::ProgressionRule::set_min_tolerance_deg},
          std::pair{"max_deg", &v1::ProgressionRule::set_max_tolerance_deg}}) {
      if (field(name).empty()) continue;
      const auto value = NumberOf(field(name));
      if (!value) return Status::InvalidArgument("The progression's bounds must be numbers.");
      (rule.*set)(*value);
    }
    for (v1::PrescribedRoutine& r : *p.mutable_routines()) *r.mutable_progression() = rule;
  }
  return p;
}

}  // namespace emotion::web

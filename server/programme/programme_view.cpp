#include "server/programme/programme_view.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/time/civil_time.h"
#include "absl/time/time.h"

namespace emotion::server {

namespace {

ApiResult<absl::TimeZone> LoadZone(const std::string& name, const std::string& field) {
  if (name.empty()) return absl::UTCTimeZone();
  // Names as the tz database writes them ("America/Argentina/Buenos_Aires", "Etc/GMT+5"): no
  // path of the server's own may be read as one.
  const bool plain =
      name.size() <= 64 && name.front() != '/' && name.find("..") == std::string::npos &&
      std::all_of(name.begin(), name.end(), [](char c) {
        return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
               c == '/' || c == '_' || c == '-' || c == '+';
      });
  absl::TimeZone zone;
  if (!plain || !absl::LoadTimeZone(name, &zone)) {
    return ApiStatus::InvalidArgument(field + ": '" + name.substr(0, 64) +
                                      "' is not a time zone this server knows (an IANA name "
                                      "such as Europe/Amsterdam; empty for UTC)");
  }
  return zone;
}

Day DayOf(std::int64_t unix_s, const absl::TimeZone& zone) {
  const absl::CivilDay d = absl::ToCivilDay(absl::FromUnixSeconds(unix_s), zone);
  return std::chrono::sys_days(
      std::chrono::year_month_day(std::chrono::year(static_cast<int>(d.year())),
                                  std::chrono::month(static_cast<unsigned>(d.month())),
                                  std::chrono::day(static_cast<unsigned>(d.day()))));
}

// The scores of `routine_id`'s sessions under `version`, oldest first; a session ended early
// has none (NaN), which the progression reads as neither good nor bad.
std::vector<double> ScoresUnder(const std::vector<SessionOutcome>& newest_first,
                                std::uint32_t version, const std::string& routine_id) {
  std::vector<double> scores;
  for (auto it = newest_first.rbegin(); it != newest_first.rend(); ++it) {
    if (it->gate.prescription_version != version || it->routine_id != routine_id) continue;
    if (!IsOver(it->state)) continue;
    scores.push_back(it->state == SessionState::kFinished && it->score
                         ? *it->score
                         : std::numeric_limits<double>::quiet_NaN());
  }
  return scores;
}

}  // namespace

ApiStatus CheckTimeZone(const std::string& time_zone, const std::string& field) {
  auto zone = LoadZone(time_zone, field);
  return zone.ok() ? ApiStatus::Ok() : zone.status();
}

ApiResult<ProgrammeView> ViewProgramme(Store& store, std::int64_t patient_id) {
  ProgrammeView view;
  auto current = store.programmes().Current(patient_id);
  if (!current.ok()) return current.status();
  view.current = std::move(*current);
  auto zone = LoadZone(view.current ? view.current->time_zone : "", "time_zone");
  if (!zone.ok()) return ApiStatus::Internal("stored " + zone.status().message());
  view.today = DayOf(store.Now(), *zone);
  auto outcomes = store.programmes().Outcomes(patient_id, 0);
  if (!outcomes.ok()) return outcomes.status();
  for (const SessionOutcome& o : *outcomes) {
    if (view.recent.size() == ProgrammeView::kRecent) break;
    view.recent.push_back(o);
    view.recent_days.push_back(DayOf(o.started_unix, *zone));
  }
  if (!view.current) return view;
  const Prescription& p = view.current->prescription;
  view.in_programme = p.from <= view.today && view.today <= p.until;
  std::vector<Day> done;
  for (const SessionOutcome& o : *outcomes) {
    const bool prescribed = std::any_of(p.routines.begin(), p.routines.end(), [&](const auto& r) {
      return r.routine_id == o.routine_id;
    });
    if (prescribed && o.state == SessionState::kFinished)
      done.push_back(DayOf(o.started_unix, *zone));
  }
  view.adherence = ComputeAdherence(p, done, view.today);
  view.weeks = WeeklyAdherence(p, done, view.today, ProgrammeView::kChartWeeks);
  for (const PrescribedRoutine& r : p.routines) {
    const std::vector<double> scores = ScoresUnder(*outcomes, view.current->version, r.routine_id);
    view.routines.push_back(
        {r.routine_id, NextToleranceDeg(r, scores), r.hold_s, static_cast<int>(scores.size())});
  }
  return view;
}

ApiResult<PrescribedGate> PrescribedGateFor(Store& store, std::int64_t patient_id,
                                            const std::string& routine_id) {
  auto view = ViewProgramme(store, patient_id);
  if (!view.ok()) return view.status();
  PrescribedGate gate;
  if (!view->current) return gate;
  for (const RoutineNext& r : view->routines) {
    if (r.routine_id != routine_id) continue;
    gate.prescription_version = view->current->version;
    gate.tolerance_deg = r.tolerance_deg;
    gate.hold_s = r.hold_s;
  }
  return gate;
}

}  // namespace emotion::server

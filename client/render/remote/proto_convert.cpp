#include "remote/proto_convert.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "emotion/v1/codec.h"

namespace emotion::render {
namespace {

std::string Bounded(const std::string& text, std::size_t max) { return text.substr(0, max); }

int Rating(std::uint32_t value) { return value <= 10 ? static_cast<int>(value) : -1; }

}  // namespace

std::vector<SensorRow> SensorsFromProto(const v1::SensorStatusReport& report) {
  std::vector<SensorRow> rows;
  for (const SensorStatus& s : v1::SensorReportForDisplay(report)) {
    if (rows.size() == kMaxSensorRows) break;
    SensorRow r;
    r.segment = std::string(SegmentName(s.segment));
    r.sensor = s.sensor;
    r.rate_hz = s.rate_hz;
    r.battery = s.battery;
    r.signal_dbm = s.signal_dbm;
    r.latency_ms = s.latency_ms;
    // The agent sends both 0 for a sensor it does not ping; a pinged one has a round trip or a
    // loss.
    const bool pinged = s.latency_ms > 0 || s.packet_loss > 0;
    r.packet_loss = s.packet_loss >= 0 && pinged ? s.packet_loss : -1.0f;
    r.dropped = s.dropped;
    r.silent = s.silent;
    rows.push_back(std::move(r));
  }
  return rows;
}

TodayView TodayFromProto(const v1::Programme& programme, const v1::ListRoutinesResponse& listed) {
  std::map<std::string, std::string> titles;
  for (const v1::Routine& r : listed.routines()) titles[r.id()] = Bounded(r.title(), 200);
  auto title_of = [&](const std::string& id) {
    auto it = titles.find(id);
    return it != titles.end() && !it->second.empty() ? it->second : id;
  };
  TodayView v;
  v.prescribed = programme.has_current();
  v.today = Bounded(programme.today(), 10);
  v.in_programme = programme.in_programme();
  v.due_today = programme.due_today();
  v.due_this_week = static_cast<int>(std::min<std::uint32_t>(programme.due_this_week(), 14));
  v.done_this_week = static_cast<int>(std::min<std::uint32_t>(programme.done_this_week(), 14));
  v.left_this_week = static_cast<int>(std::min<std::uint32_t>(programme.left_this_week(), 14));
  auto percent = [](double p) { return std::isfinite(p) ? std::clamp(p, 0.0, 100.0) : 0.0; };
  v.week_percent = percent(programme.week_percent());
  v.four_weeks_percent = percent(programme.four_weeks_percent());
  v.streak_weeks = static_cast<int>(std::min<std::uint32_t>(programme.streak_weeks(), 1000));
  if (v.prescribed) {
    const v1::Prescription& p = programme.current().prescription();
    v.from = Bounded(p.from(), 10);
    v.until = Bounded(p.until(), 10);
    v.note = Bounded(p.note(), 2000);
    for (const v1::RoutineToday& r : programme.routines()) {
      if (v.routines.size() == kMaxTodayRoutines) break;
      TodayRoutine t;
      t.routine_id = Bounded(r.routine_id(), 64);
      t.title = title_of(t.routine_id);
      t.tolerance_deg = std::isfinite(r.next_tolerance_deg()) ? r.next_tolerance_deg() : 0;
      t.hold_s = std::isfinite(r.hold_s()) ? r.hold_s() : 0;
      t.sessions = r.sessions_this_version();
      v.routines.push_back(std::move(t));
    }
  } else {
    for (const v1::Routine& r : listed.routines()) {
      if (v.routines.size() == kMaxTodayRoutines) break;
      TodayRoutine t;
      t.routine_id = Bounded(r.id(), 64);
      t.title = title_of(t.routine_id);
      v.routines.push_back(std::move(t));
    }
  }
  for (const v1::SessionOutcome& o : programme.recent()) {
    if (v.recent.size() == kMaxTodaySessions) break;
    TodaySession s;
    s.id = o.session_id();
    s.started_unix = o.started_unix();
    s.day = Bounded(o.day(), 10);
    s.routine_id = Bounded(o.routine_id(), 64);
    s.over = o.state() == v1::SESSION_STATE_FINISHED || o.state() == v1::SESSION_STATE_ENDED;
    if (o.state() == v1::SESSION_STATE_FINISHED && std::isfinite(o.score()) && o.score() >= 0 &&
        o.score() <= 100) {
      s.score = o.score();
    }
    if (o.rated()) {
      s.exertion = Rating(o.exertion());
      s.pain = Rating(o.pain());
    }
    v.recent.push_back(std::move(s));
  }
  return v;
}

}  // namespace emotion::render

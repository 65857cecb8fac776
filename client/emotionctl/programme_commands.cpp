// The home programme from the command line (docs/programme.md): `programme show`, `programme
// history` and `programme set` for the therapist's prescription, `session rate` for the
// patient's word on a session. The server checks every rule and names the field that breaks one;
// these commands only turn words into the request.
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "emotion/client/report_source.h"
#include "emotion/v1/names.h"
#include "remote.h"

namespace emotion::ctl {

namespace {

std::vector<std::string> Split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(text);
  while (std::getline(in, part, sep)) parts.push_back(part);
  if (!text.empty() && text.back() == sep) parts.emplace_back();
  return parts;
}

// "--days mon,wed,fri": ISO day numbers (1 Monday).
bool ParseDays(const std::string& text, v1::Prescription* p, std::string* error) {
  for (const std::string& word : Split(text, ',')) {
    bool known = false;
    for (std::uint32_t i = 0; i < 7; ++i) {
      if (word == v1::kDayFlags[i]) {
        p->add_days(i + 1);
        known = true;
      }
    }
    if (!known) {
      *error = "--days: '" + word + "' is not a day (mon, tue, wed, thu, fri, sat, sun)";
      return false;
    }
  }
  return true;
}

// "--routines reach:20:1.5,sun-salutation": each routine with its tolerance and hold.
bool ParseRoutines(const std::string& text, v1::Prescription* p, std::string* error) {
  for (const std::string& item : Split(text, ',')) {
    const std::vector<std::string> parts = Split(item, ':');
    if (parts.empty() || parts.size() > 3 || parts[0].empty()) {
      *error = "--routines: '" + item + "' is not ROUTINE[:TOLERANCE_DEG[:HOLD_S]]";
      return false;
    }
    v1::PrescribedRoutine* r = p->add_routines();
    r->set_routine_id(parts[0]);
    r->set_tolerance_deg(15);
    r->set_hold_s(1);
    for (std::size_t i = 1; i < parts.size(); ++i) {
      const auto value = ParseNumber(parts[i]);
      if (!value) {
        *error = "--routines: '" + parts[i] + "' in '" + item + "' is not a number";
        return false;
      }
      i == 1 ? r->set_tolerance_deg(*value) : r->set_hold_s(*value);
    }
  }
  return true;
}

// --progression, --step and --bounds MIN:MAX, for every routine.
bool ParseProgression(Args& args, v1::Prescription* p, std::string* error) {
  if (!args.Has("--progression")) {
    if (args.Option("--step") || args.Option("--bounds")) {
      *error = "--step and --bounds go with --progression";
      return false;
    }
    return true;
  }
  v1::ProgressionRule rule;
  rule.set_enabled(true);  // the fields left 0 take the server's defaults
  if (auto step = args.Option("--step")) {
    const auto value = ParseNumber(*step);
    if (!value) {
      *error = "--step: '" + *step + "' is not a number";
      return false;
    }
    rule.set_step_deg(*value);
  }
  if (auto bounds = args.Option("--bounds")) {
    const std::vector<std::string> parts = Split(*bounds, ':');
    const auto lo = parts.size() == 2 ? ParseNumber(parts[0]) : std::nullopt;
    const auto hi = parts.size() == 2 ? ParseNumber(parts[1]) : std::nullopt;
    if (!lo || !hi) {
      *error = "--bounds: '" + *bounds + "' is not MIN:MAX in degrees";
      return false;
    }
    rule.set_min_tolerance_deg(*lo);
    rule.set_max_tolerance_deg(*hi);
  }
  for (v1::PrescribedRoutine& r : *p->mutable_routines()) *r.mutable_progression() = rule;
  return true;
}

void PrintVersion(std::ostream& out, const v1::PrescriptionVersion& v) {
  const v1::Prescription& p = v.prescription();
  out << "version " << v.version() << ", prescribed " << client::DateText(v.created_unix()) << ": "
      << v1::FrequencyText(p, v1::DayWords::kFlags) << ", " << p.from() << " to " << p.until()
      << " (" << (p.time_zone().empty() ? "UTC" : p.time_zone()) << ")\n";
  for (const v1::PrescribedRoutine& r : p.routines()) {
    out << "  " << r.routine_id() << ": tolerance " << r.tolerance_deg() << " deg, hold "
        << r.hold_s() << " s";
    if (r.progression().enabled()) {
      const v1::ProgressionRule& g = r.progression();
      out << "; progression " << g.step_deg() << " deg after " << g.tighten_after() << " over "
          << g.tighten_above() << " or " << g.loosen_after() << " under " << g.loosen_below()
          << ", within " << g.min_tolerance_deg() << " to " << g.max_tolerance_deg() << " deg";
    }
    out << "\n";
  }
  if (!p.note().empty()) out << "  note: " << p.note() << "\n";
}

int Show(Remote& r, std::int64_t patient) {
  v1::GetProgrammeRequest req;
  req.set_patient_id(patient);
  v1::Programme m;
  auto ctx = r.Ctx();
  if (grpc::Status s = r.programmes()->GetProgramme(ctx.get(), req, &m); !s.ok()) {
    return r.Failed(s);
  }
  std::ostream& out = r.out();
  if (!m.has_current()) {
    out << "nothing prescribed\n";
  } else {
    PrintVersion(out, m.current());
    for (const v1::RoutineToday& t : m.routines()) {
      out << "  " << t.routine_id() << " next: tolerance " << t.next_tolerance_deg()
          << " deg, hold " << t.hold_s() << " s (" << t.sessions_this_version()
          << " sessions under this version)\n";
    }
    out << "today " << m.today() << ": "
        << (!m.in_programme() ? "outside the programme"
                              : (m.due_today() ? "a session is due" : "nothing more due"))
        << "\n"
        << "this week: " << m.done_this_week() << " of " << m.due_this_week() << " done, "
        << m.left_this_week() << " left\n"
        << std::fixed << std::setprecision(0) << "adherence: " << m.week_percent()
        << "% this week, " << m.four_weeks_percent() << "% over four weeks; streak "
        << m.streak_weeks() << (m.streak_weeks() == 1 ? " week" : " weeks") << "\n";
  }
  if (m.recent_size() == 0) return kExitOk;
  out << std::left << std::setw(8) << "ID" << std::setw(12) << "DAY" << std::setw(18) << "ROUTINE"
      << std::setw(12) << "STATE" << std::setw(7) << "SCORE" << std::setw(9) << "VERSION"
      << std::setw(8) << "EFFORT" << std::setw(6) << "PAIN"
      << "SKIPPED\n";
  for (const v1::SessionOutcome& o : m.recent()) {
    out << std::left << std::setw(8) << o.session_id() << std::setw(12) << o.day() << std::setw(18)
        << o.routine_id() << std::setw(12) << v1::SessionStateName(o.state()) << std::setw(7)
        << std::setprecision(1) << o.score() << std::setw(9) << o.prescription_version()
        << std::setw(8) << (o.rated() ? std::to_string(o.exertion()) : "-") << std::setw(6)
        << (o.rated() ? std::to_string(o.pain()) : "-") << o.skipped_poses() << "\n";
  }
  return kExitOk;
}

int History(Remote& r, std::int64_t patient) {
  v1::ListPrescriptionsRequest req;
  req.set_patient_id(patient);
  v1::ListPrescriptionsResponse resp;
  auto ctx = r.Ctx();
  if (grpc::Status s = r.programmes()->ListPrescriptions(ctx.get(), req, &resp); !s.ok()) {
    return r.Failed(s);
  }
  if (resp.versions_size() == 0) r.out() << "nothing prescribed\n";
  for (const v1::PrescriptionVersion& v : resp.versions()) PrintVersion(r.out(), v);
  return kExitOk;
}

int Set(Remote& r, std::int64_t patient) {
  Args& args = r.args();
  v1::PrescribeRequest req;
  req.set_patient_id(patient);
  v1::Prescription* p = req.mutable_prescription();
  std::string error;
  const auto routines = args.Option("--routines");
  const auto from = args.Option("--from");
  const auto until = args.Option("--until");
  if (!routines || !from || !until) {
    return UsageError(r.err(), "programme set needs --routines, --from and --until", kRemoteUsage);
  }
  if (!ParseRoutines(*routines, p, &error)) return UsageError(r.err(), error, kRemoteUsage);
  if (auto times = args.Option("--times-per-week")) {
    const auto value = ParseNumber(*times);
    if (!value || *value < 0 || *value > 1000 || *value != static_cast<std::uint32_t>(*value)) {
      return UsageError(r.err(), "--times-per-week: '" + *times + "' is not a whole number",
                        kRemoteUsage);
    }
    p->set_times_per_week(static_cast<std::uint32_t>(*value));
  }
  if (auto days = args.Option("--days"); days && !ParseDays(*days, p, &error)) {
    return UsageError(r.err(), error, kRemoteUsage);
  }
  if (!ParseProgression(args, p, &error)) return UsageError(r.err(), error, kRemoteUsage);
  p->set_from(*from);
  p->set_until(*until);
  p->set_time_zone(args.Option("--time-zone").value_or(""));
  p->set_note(args.Option("--note").value_or(""));
  v1::PrescriptionVersion stored;
  auto ctx = r.Ctx();
  if (grpc::Status s = r.programmes()->Prescribe(ctx.get(), req, &stored); !s.ok()) {
    return r.Failed(s);
  }
  r.out() << "prescribed ";
  PrintVersion(r.out(), stored);
  return kExitOk;
}

}  // namespace

int ProgrammeCommand(Remote& r) {
  auto sub = r.args().Next();
  const bool named_verb = sub && (*sub == "show" || *sub == "history" || *sub == "set");
  const std::string verb = named_verb ? *sub : "show";
  // `programme PATIENT` is `programme show PATIENT`; a player's own needs no name.
  auto who = named_verb ? r.args().Next() : sub;
  std::int64_t patient = 0;
  if (who) {
    int code = kExitFailure;
    auto id = r.Patient(*who, &code);
    if (!id) return code;
    patient = *id;
  } else if (verb != "show") {
    return UsageError(r.err(), "programme " + verb + " needs a PATIENT", kRemoteUsage);
  }
  if (verb == "history") return History(r, patient);
  if (verb == "set") return Set(r, patient);
  return Show(r, patient);
}

int RateSession(Remote& r, std::int64_t session_id) {
  v1::RateSessionRequest req;
  req.set_session_id(session_id);
  for (const char* flag : {"--exertion", "--pain"}) {
    const auto text = r.args().Option(flag);
    const auto value = text ? ParseNumber(*text) : std::nullopt;
    if (!value || *value < 0 || *value > 1000 || *value != static_cast<std::uint32_t>(*value)) {
      return UsageError(r.err(),
                        std::string("session rate needs ") + flag + " as a whole number, 0 to 10",
                        kRemoteUsage);
    }
    std::string(flag) == "--pain" ? req.set_pain(static_cast<std::uint32_t>(*value))
                                  : req.set_exertion(static_cast<std::uint32_t>(*value));
  }
  v1::RateSessionResponse resp;
  auto ctx = r.Ctx();
  if (grpc::Status s = r.programmes()->RateSession(ctx.get(), req, &resp); !s.ok()) {
    return r.Failed(s);
  }
  r.out() << "session " << session_id << " rated: exertion " << req.exertion() << ", pain "
          << req.pain() << "\n";
  return kExitOk;
}

}  // namespace emotion::ctl

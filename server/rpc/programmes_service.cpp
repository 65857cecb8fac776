// Programmes (proto/emotion/v1/programme.proto; docs/programme.md): prescriptions in versions,
// the programme today, and the patient's rating of a session. The messages become domain values
// here and nowhere else; the rules are emotion/programme.h's.
#include <set>
#include <string>

#include "server/programme/programme_view.h"
#include "server/rpc/access.h"
#include "server/rpc/grpc_status.h"
#include "server/rpc/services.h"

namespace emotion::server {

namespace {

constexpr std::size_t kMaxRoutines = 20;
constexpr std::size_t kMaxNoteBytes = 2000;
constexpr std::uint32_t kMaxScale = 10;  // Borg CR10 and the pain scale both end at 10
// ListPatientOverviews: patients a call, and finished sessions' scores an overview.
// A Programme is at most about 10 KB (a 2000-byte note, 20 routines, 20 recent sessions): 200 of
// them stay under gRPC's default 4 MiB message.
constexpr int kMaxOverviewPatients = 200;
constexpr std::size_t kOverviewScores = 20;

ApiResult<Day> DayField(const std::string& text, const char* field) {
  auto day = ParseDay(text);
  if (!day.ok())
    return ApiStatus::InvalidArgument(std::string(field) + ": " + day.status().message());
  return *day;
}

// A progression as asked: a field left 0 takes its default (docs/programme.md), so that
// `enabled` alone is the example.
Progression ProgressionOf(const v1::ProgressionRule& m) {
  Progression g;
  g.enabled = m.enabled();
  if (!g.enabled) return g;
  if (m.step_deg() != 0) g.step_deg = m.step_deg();
  if (m.tighten_after() != 0)
    g.tighten_after = static_cast<int>(std::min(m.tighten_after(), 1000u));
  if (m.tighten_above() != 0) g.tighten_above = m.tighten_above();
  if (m.loosen_after() != 0) g.loosen_after = static_cast<int>(std::min(m.loosen_after(), 1000u));
  if (m.loosen_below() != 0) g.loosen_below = m.loosen_below();
  if (m.min_tolerance_deg() != 0) g.min_tolerance_deg = m.min_tolerance_deg();
  if (m.max_tolerance_deg() != 0) g.max_tolerance_deg = m.max_tolerance_deg();
  return g;
}

// The request's prescription as the rules' one, or what is wrong with it, naming the field.
ApiResult<PrescriptionRecord> RecordOf(const v1::Prescription& m) {
  PrescriptionRecord r;
  if (m.routines_size() == 0) return ApiStatus::InvalidArgument("routines: none given");
  if (static_cast<std::size_t>(m.routines_size()) > kMaxRoutines) {
    return ApiStatus::InvalidArgument("routines: at most " + std::to_string(kMaxRoutines));
  }
  for (const v1::PrescribedRoutine& pr : m.routines()) {
    PrescribedRoutine& out = r.prescription.routines.emplace_back();
    out.routine_id = pr.routine_id().substr(0, 65);  // CheckPrescription refuses what is longer
    out.tolerance_deg = pr.tolerance_deg();
    out.hold_s = pr.hold_s();
    out.progression = ProgressionOf(pr.progression());
  }
  Frequency& f = r.prescription.frequency;
  f.times_per_week = static_cast<int>(std::min(m.times_per_week(), 1000u));
  if (m.days_size() > 7) return ApiStatus::InvalidArgument("days: at most seven");
  for (int i = 0; i < m.days_size(); ++i) {
    const std::uint32_t d = m.days(i);
    if (d < 1 || d > 7) {
      return ApiStatus::InvalidArgument("days[" + std::to_string(i) + "]: " + std::to_string(d) +
                                        " is not a day of the week (1 Monday to 7 Sunday)");
    }
    f.days.emplace_back(d == 7 ? 0 : d);  // std::chrono::weekday(0) is Sunday
  }
  auto from = DayField(m.from(), "from");
  if (!from.ok()) return from.status();
  auto until = DayField(m.until(), "until");
  if (!until.ok()) return until.status();
  r.prescription.from = *from;
  r.prescription.until = *until;
  if (Status s = CheckPrescription(r.prescription); !s.ok()) {
    return ApiStatus::InvalidArgument(s.message());
  }
  if (ApiStatus s = CheckTimeZone(m.time_zone(), "time_zone"); !s.ok()) return s;
  r.time_zone = m.time_zone();
  if (m.note().size() > kMaxNoteBytes) {
    return ApiStatus::InvalidArgument("note: longer than " + std::to_string(kMaxNoteBytes) +
                                      " bytes");
  }
  r.note = m.note();
  return r;
}

void ToProto(const PrescriptionRecord& r, v1::PrescriptionVersion* out) {
  out->set_patient_id(r.patient_id);
  out->set_version(r.version);
  out->set_created_unix(r.created_unix);
  out->set_created_by(r.created_by);
  v1::Prescription* m = out->mutable_prescription();
  for (const PrescribedRoutine& pr : r.prescription.routines) {
    v1::PrescribedRoutine* o = m->add_routines();
    o->set_routine_id(pr.routine_id);
    o->set_tolerance_deg(pr.tolerance_deg);
    o->set_hold_s(pr.hold_s);
    const Progression& g = pr.progression;
    v1::ProgressionRule* rule = o->mutable_progression();
    rule->set_enabled(g.enabled);
    rule->set_step_deg(g.step_deg);
    rule->set_tighten_after(static_cast<std::uint32_t>(g.tighten_after));
    rule->set_tighten_above(g.tighten_above);
    rule->set_loosen_after(static_cast<std::uint32_t>(g.loosen_after));
    rule->set_loosen_below(g.loosen_below);
    rule->set_min_tolerance_deg(g.min_tolerance_deg);
    rule->set_max_tolerance_deg(g.max_tolerance_deg);
  }
  m->set_times_per_week(static_cast<std::uint32_t>(r.prescription.frequency.times_per_week));
  for (std::chrono::weekday d : r.prescription.frequency.days) m->add_days(d.iso_encoding());
  m->set_from(DayText(r.prescription.from));
  m->set_until(DayText(r.prescription.until));
  m->set_time_zone(r.time_zone);
  m->set_note(r.note);
}

void ToProto(const SessionOutcome& o, Day day, v1::SessionOutcome* out) {
  out->set_session_id(o.session_id);
  out->set_started_unix(o.started_unix);
  out->set_day(DayText(day));
  out->set_routine_id(o.routine_id);
  out->set_state(static_cast<v1::SessionState>(o.state));
  out->set_score(o.score.value_or(0));
  out->set_prescription_version(o.gate.prescription_version);
  out->set_gate_tolerance_deg(o.gate.tolerance_deg.value_or(0));
  out->set_rated(o.exertion.has_value());
  out->set_exertion(static_cast<std::uint32_t>(o.exertion.value_or(0)));
  out->set_pain(static_cast<std::uint32_t>(o.pain.value_or(0)));
  out->set_skipped_poses(static_cast<std::uint32_t>(o.skipped_poses));
  out->set_poses(static_cast<std::uint32_t>(o.poses));
}

void ToProto(const ProgrammeView& view, v1::Programme* out) {
  if (view.current) ToProto(*view.current, out->mutable_current());
  out->set_today(DayText(view.today));
  out->set_in_programme(view.in_programme);
  const Adherence& a = view.adherence;
  out->set_due_this_week(static_cast<std::uint32_t>(a.due_this_week));
  out->set_done_this_week(static_cast<std::uint32_t>(a.done_this_week));
  out->set_left_this_week(static_cast<std::uint32_t>(a.left_this_week));
  out->set_due_today(a.due_today);
  out->set_week_percent(a.week_percent);
  out->set_four_weeks_percent(a.four_weeks_percent);
  out->set_streak_weeks(static_cast<std::uint32_t>(a.streak_weeks));
  for (const RoutineNext& r : view.routines) {
    v1::RoutineToday* o = out->add_routines();
    o->set_routine_id(r.routine_id);
    o->set_next_tolerance_deg(r.tolerance_deg);
    o->set_hold_s(r.hold_s);
    o->set_sessions_this_version(static_cast<std::uint32_t>(r.sessions));
  }
  for (const WeekTally& w : view.weeks) {
    v1::WeekAdherence* o = out->add_weeks();
    o->set_monday(DayText(w.monday));
    o->set_due(static_cast<std::uint32_t>(w.due));
    o->set_done(static_cast<std::uint32_t>(w.done));
  }
  for (std::size_t i = 0; i < view.recent.size(); ++i) {
    ToProto(view.recent[i], view.recent_days[i], out->add_recent());
  }
}

ApiStatus Prescribe(Store& store, const Caller& caller, const v1::PrescribeRequest& req,
                    v1::PrescriptionVersion* out) {
  if (ApiStatus s = RequireRole(caller, {Role::kTherapist, Role::kAdmin}, "prescribe"); !s.ok()) {
    return s;
  }
  if (req.patient_id() <= 0) return ApiStatus::InvalidArgument("patient_id must be positive");
  auto patient = PatientFor(store, caller, req.patient_id());
  if (!patient.ok()) return patient.status();
  auto record = RecordOf(req.prescription());
  if (!record.ok()) return record.status();
  for (std::size_t i = 0; i < record->prescription.routines.size(); ++i) {
    const std::string& id = record->prescription.routines[i].routine_id;
    if (ApiStatus s = store.routines().CheckExists(id); !s.ok()) {
      return s.WithContext("routines[" + std::to_string(i) + "].routine_id");
    }
  }
  // What is prescribed is the patient's to see and start.
  for (const PrescribedRoutine& r : record->prescription.routines) {
    if (ApiStatus s = store.routines().AssignRoutine(*patient, r.routine_id, caller.id()); !s.ok())
      return s;
  }
  record->patient_id = *patient;
  record->created_by = caller.id();
  auto stored = store.programmes().AddVersion(std::move(*record));
  if (!stored.ok()) return stored.status();
  ToProto(*stored, out);
  return ApiStatus::Ok();
}

ApiStatus GetProgramme(Store& store, const Caller& caller, const v1::GetProgrammeRequest& req,
                       v1::Programme* out) {
  auto patient = PatientFor(store, caller, req.patient_id());
  if (!patient.ok()) return patient.status();
  auto view = ViewProgramme(store, *patient);
  if (!view.ok()) return view.status();
  ToProto(*view, out);
  return ApiStatus::Ok();
}

ApiStatus ListPrescriptions(Store& store, const Caller& caller,
                            const v1::ListPrescriptionsRequest& req,
                            v1::ListPrescriptionsResponse* out) {
  auto patient = PatientFor(store, caller, req.patient_id());
  if (!patient.ok()) return patient.status();
  auto versions = store.programmes().Versions(*patient);
  if (!versions.ok()) return versions.status();
  for (const PrescriptionRecord& v : *versions) ToProto(v, out->add_versions());
  return ApiStatus::Ok();
}

ApiStatus RateSession(Store& store, const Caller& caller, const v1::RateSessionRequest& req) {
  if (req.exertion() > kMaxScale) {
    return ApiStatus::InvalidArgument("exertion: " + std::to_string(req.exertion()) +
                                      " is past the Borg CR10 scale (0 to 10)");
  }
  if (req.pain() > kMaxScale) {
    return ApiStatus::InvalidArgument("pain: " + std::to_string(req.pain()) +
                                      " is past the scale (0 to 10)");
  }
  auto session = SessionFor(store, caller, req.session_id());
  if (!session.ok()) return session.status();
  if (session->kind != SessionKind::kPatient || session->mode != SessionMode::kLive) {
    return ApiStatus::FailedPrecondition("only a patient's live session is rated");
  }
  if (!IsOver(session->state)) {
    return ApiStatus::FailedPrecondition("session " + std::to_string(session->id) +
                                         " is not over yet; rate it when it is");
  }
  return store.programmes().Rate(session->id, static_cast<int>(req.exertion()),
                                 static_cast<int>(req.pain()), caller.id());
}

}  // namespace

// One patient's figures for the patients' list: their sessions in brief and their programme.
ApiStatus Overview(Store& store, std::int64_t patient, std::int64_t since_unix,
                   v1::PatientOverview* out) {
  auto summary = store.sessions().SummaryOf(patient, since_unix, kOverviewScores);
  if (!summary.ok()) return summary.status();
  out->set_patient_id(patient);
  out->set_sessions(static_cast<std::uint32_t>(summary->sessions));
  out->set_sessions_since(static_cast<std::uint32_t>(summary->sessions_since));
  if (summary->newest_state) {
    out->set_newest_started_unix(summary->newest_started_unix);
    out->set_newest_state(static_cast<v1::SessionState>(static_cast<int>(*summary->newest_state)));
  }
  for (double score : summary->recent_scores) out->add_recent_scores(score);
  auto view = ViewProgramme(store, patient);
  if (!view.ok()) return view.status();
  ToProto(*view, out->mutable_programme());
  return ApiStatus::Ok();
}

ApiStatus ListPatientOverviews(Store& store, const Caller& caller,
                               const v1::ListPatientOverviewsRequest& req,
                               v1::ListPatientOverviewsResponse* out) {
  if (ApiStatus s = RequireRole(caller, {Role::kTherapist, Role::kAdmin}, "list patients");
      !s.ok()) {
    return s;
  }
  if (req.patient_ids().empty()) return ApiStatus::InvalidArgument("patient_ids is empty");
  if (req.patient_ids_size() > kMaxOverviewPatients) {
    return ApiStatus::InvalidArgument("patient_ids has " + std::to_string(req.patient_ids_size()) +
                                      " ids; a call takes at most " +
                                      std::to_string(kMaxOverviewPatients));
  }
  std::set<std::int64_t> seen;
  for (int i = 0; i < req.patient_ids_size(); ++i) {
    const std::int64_t id = req.patient_ids(i);
    const std::string field = "patient_ids[" + std::to_string(i) + "]";
    if (id <= 0) return ApiStatus::InvalidArgument(field + " must be positive");
    if (!seen.insert(id).second) {
      return ApiStatus::InvalidArgument(field + ": patient " + std::to_string(id) +
                                        " is asked for twice");
    }
    auto patient = PatientFor(store, caller, id);
    if (!patient.ok()) return patient.status().WithContext(field);
    if (ApiStatus s = Overview(store, *patient, req.since_unix(), out->add_patients()); !s.ok())
      return s.WithContext(field);
  }
  return ApiStatus::Ok();
}

grpc::Status ProgrammesService::Prescribe(grpc::ServerContext* ctx, const v1::PrescribeRequest* req,
                                          v1::PrescriptionVersion* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(server::Prescribe(store_, *caller, *req, out));
}

grpc::Status ProgrammesService::GetProgramme(grpc::ServerContext* ctx,
                                             const v1::GetProgrammeRequest* req,
                                             v1::Programme* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(server::GetProgramme(store_, *caller, *req, out));
}

grpc::Status ProgrammesService::ListPrescriptions(grpc::ServerContext* ctx,
                                                  const v1::ListPrescriptionsRequest* req,
                                                  v1::ListPrescriptionsResponse* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(server::ListPrescriptions(store_, *caller, *req, out));
}

grpc::Status ProgrammesService::RateSession(grpc::ServerContext* ctx,
                                            const v1::RateSessionRequest* req,
                                            v1::RateSessionResponse*) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(server::RateSession(store_, *caller, *req));
}

grpc::Status ProgrammesService::ListPatientOverviews(grpc::ServerContext* ctx,
                                                     const v1::ListPatientOverviewsRequest* req,
                                                     v1::ListPatientOverviewsResponse* out) {
  auto caller = Authenticate(store_, *ctx);
  if (!caller.ok()) return ToGrpcStatus(caller.status());
  return ToGrpcStatus(server::ListPatientOverviews(store_, *caller, *req, out));
}

}  // namespace emotion::server

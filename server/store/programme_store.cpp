#include "server/store/programme_store.h"

#include <cmath>

#include "server/storage/pool.h"
#include "server/store/store_sql.h"

namespace emotion::server {

using storage::Statement;
using storage::Transaction;

namespace {

// The days of the week as the database holds them: bit 0 Monday to bit 6 Sunday.
std::int64_t DayBits(const std::vector<std::chrono::weekday>& days) {
  std::int64_t bits = 0;
  for (std::chrono::weekday d : days) bits |= std::int64_t{1} << (d.iso_encoding() - 1);
  return bits;
}

std::vector<std::chrono::weekday> DaysOfBits(std::int64_t bits) {
  std::vector<std::chrono::weekday> days;
  for (unsigned i = 0; i < 7; ++i) {
    if ((bits >> i) & 1) days.emplace_back(i + 1 == 7 ? 0 : i + 1);  // weekday(0) is Sunday
  }
  return days;
}

constexpr std::string_view kVersionColumns =
    "SELECT version, times_per_week, days, from_day, until_day, time_zone, note, "
    "COALESCE(created_by, 0), created_unix FROM prescriptions WHERE patient_id = ?1 ";

ApiResult<PrescriptionRecord> VersionFromRow(const Statement& st, std::int64_t patient_id) {
  PrescriptionRecord r;
  r.patient_id = patient_id;
  r.version = static_cast<std::uint32_t>(st.ColumnInt(0));
  r.prescription.frequency.times_per_week = static_cast<int>(st.ColumnInt(1));
  r.prescription.frequency.days = DaysOfBits(st.ColumnInt(2));
  auto from = ParseDay(st.ColumnText(3));
  auto until = ParseDay(st.ColumnText(4));
  if (!from.ok() || !until.ok()) {
    return ApiStatus::Internal("prescription version " + std::to_string(r.version) +
                               " has a day that is not a date");
  }
  r.prescription.from = *from;
  r.prescription.until = *until;
  r.time_zone = st.ColumnText(5);
  r.note = st.ColumnText(6);
  r.created_by = st.ColumnInt(7);
  r.created_unix = st.ColumnInt(8);
  return r;
}

PrescribedRoutine RoutineFromRow(const Statement& st) {
  PrescribedRoutine r;
  r.routine_id = st.ColumnText(0);
  r.tolerance_deg = st.ColumnDouble(1);
  r.hold_s = st.ColumnDouble(2);
  Progression& g = r.progression;
  g.enabled = st.ColumnInt(3) != 0;
  g.step_deg = st.ColumnDouble(4);
  g.tighten_after = static_cast<int>(st.ColumnInt(5));
  g.tighten_above = st.ColumnDouble(6);
  g.loosen_after = static_cast<int>(st.ColumnInt(7));
  g.loosen_below = st.ColumnDouble(8);
  g.min_tolerance_deg = st.ColumnDouble(9);
  g.max_tolerance_deg = st.ColumnDouble(10);
  return r;
}

ApiStatus InsertRoutines(storage::Database& db, const PrescriptionRecord& r) {
  auto st = db.Prepare(
      "INSERT INTO prescription_routines (patient_id, version, position, routine_id, "
      "tolerance_deg, hold_s, progression, step_deg, tighten_after, tighten_above, loosen_after, "
      "loosen_below, min_tolerance_deg, max_tolerance_deg) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, "
      "?8, ?9, ?10, ?11, ?12, ?13, ?14)");
  if (!st.ok()) return Db(st.status());
  for (std::size_t i = 0; i < r.prescription.routines.size(); ++i) {
    const PrescribedRoutine& p = r.prescription.routines[i];
    const Progression& g = p.progression;
    st->Reset();
    st->Bind(1, r.patient_id)
        .Bind(2, static_cast<std::int64_t>(r.version))
        .Bind(3, static_cast<std::int64_t>(i))
        .Bind(4, std::string_view(p.routine_id))
        .Bind(5, p.tolerance_deg)
        .Bind(6, p.hold_s)
        .Bind(7, std::int64_t{g.enabled ? 1 : 0})
        .Bind(8, g.step_deg)
        .Bind(9, std::int64_t{g.tighten_after})
        .Bind(10, g.tighten_above)
        .Bind(11, std::int64_t{g.loosen_after})
        .Bind(12, g.loosen_below)
        .Bind(13, g.min_tolerance_deg)
        .Bind(14, g.max_tolerance_deg);
    if (Status s = st->Run(); !s.ok()) return Db(s);
  }
  return ApiStatus::Ok();
}

}  // namespace

ApiResult<PrescriptionRecord> ProgrammeStore::AddVersion(PrescriptionRecord record) {
  for (const auto& [text, what] :
       {std::pair{&record.time_zone, "time_zone"}, std::pair{&record.note, "note"}}) {
    if (ApiStatus s = NoNul(*text, what); !s.ok()) return s;
  }
  auto db = pool_.Acquire();
  auto txn = Transaction::Begin(*db);
  if (!txn.ok()) return Db(txn.status());
  auto next =
      db->Prepare("SELECT COALESCE(MAX(version), 0) + 1 FROM prescriptions WHERE patient_id = ?1");
  if (!next.ok()) return Db(next.status());
  next->Bind(1, record.patient_id);
  auto row = HasRow(*next);
  if (!row.ok()) return row.status();
  if (!*row) return ApiStatus::Internal("database: no next prescription version");
  record.version = static_cast<std::uint32_t>(next->ColumnInt(0));
  record.created_unix = clock_();
  auto insert = db->Prepare(
      "INSERT INTO prescriptions (patient_id, version, times_per_week, days, from_day, "
      "until_day, time_zone, note, created_by, created_unix) VALUES (?1, ?2, ?3, ?4, ?5, ?6, "
      "?7, ?8, ?9, ?10)");
  if (!insert.ok()) return Db(insert.status());
  const Frequency& f = record.prescription.frequency;
  insert->Bind(1, record.patient_id)
      .Bind(2, static_cast<std::int64_t>(record.version))
      .Bind(3, std::int64_t{f.times_per_week})
      .Bind(4, DayBits(f.days))
      .Bind(5, std::string_view(DayText(record.prescription.from)))
      .Bind(6, std::string_view(DayText(record.prescription.until)))
      .Bind(7, std::string_view(record.time_zone))
      .Bind(8, std::string_view(record.note))
      .Bind(9, record.created_by)
      .Bind(10, record.created_unix);
  if (Status s = insert->Run(); !s.ok()) {
    // Two therapists saving at the same moment: the second finds its version taken.
    if (s.code() == ErrorCode::kFailedPrecondition) {
      return ApiStatus::Unavailable(
          "another version of this prescription was saved at the same "
          "time; read it and try again");
    }
    return Db(s);
  }
  if (ApiStatus s = InsertRoutines(*db, record); !s.ok()) return s;
  if (Status s = (*txn)->Commit(); !s.ok()) return Db(s);
  return record;
}

ApiResult<std::vector<PrescriptionRecord>> ProgrammeStore::Read(std::int64_t patient_id,
                                                                bool newest_only) {
  auto db = pool_.Acquire();
  auto st = db->Prepare(std::string(kVersionColumns) + "ORDER BY version DESC" +
                        (newest_only ? " LIMIT 1" : ""));
  if (!st.ok()) return Db(st.status());
  st->Bind(1, patient_id);
  auto versions = AllRows<PrescriptionRecord>(
      *st, [&](const Statement& row) { return VersionFromRow(row, patient_id); });
  if (!versions.ok()) return versions.status();
  auto routines = db->Prepare(
      "SELECT routine_id, tolerance_deg, hold_s, progression, step_deg, tighten_after, "
      "tighten_above, loosen_after, loosen_below, min_tolerance_deg, max_tolerance_deg FROM "
      "prescription_routines WHERE patient_id = ?1 AND version = ?2 ORDER BY position");
  if (!routines.ok()) return Db(routines.status());
  for (PrescriptionRecord& v : *versions) {
    routines->Reset();
    routines->Bind(1, patient_id).Bind(2, static_cast<std::int64_t>(v.version));
    auto read = AllRows<PrescribedRoutine>(
        *routines,
        [](const Statement& row) -> ApiResult<PrescribedRoutine> { return RoutineFromRow(row); });
    if (!read.ok()) return read.status();
    v.prescription.routines = std::move(*read);
  }
  return versions;
}

ApiResult<std::optional<PrescriptionRecord>> ProgrammeStore::Current(std::int64_t patient_id) {
  auto newest = Read(patient_id, true);
  if (!newest.ok()) return newest.status();
  if (newest->empty()) return std::optional<PrescriptionRecord>();
  return std::optional<PrescriptionRecord>(std::move(newest->front()));
}

ApiResult<std::vector<PrescriptionRecord>> ProgrammeStore::Versions(std::int64_t patient_id) {
  return Read(patient_id, false);
}

ApiResult<std::vector<SessionOutcome>> ProgrammeStore::Outcomes(std::int64_t patient_id,
                                                                std::int64_t since_unix) {
  auto db = pool_.Acquire();
  auto st = db->Prepare(
      "SELECT s.id, s.started_unix, s.routine_id, s.state, f.score, s.prescription_version, "
      "s.gate_tolerance_deg, s.gate_hold_s, r.exertion, r.pain, (SELECT COUNT(*) FROM "
      "session_gates g WHERE g.session_id = s.id AND g.skipped = 1), (SELECT COUNT(*) FROM "
      "session_gates g WHERE g.session_id = s.id) FROM sessions s LEFT JOIN "
      "feedback f ON f.session_id = s.id LEFT JOIN session_ratings r ON r.session_id = s.id "
      "WHERE s.patient_id = ?1 AND s.mode = ?2 AND s.kind = ?3 AND s.started_unix >= ?4 "
      "ORDER BY s.started_unix DESC, s.id DESC LIMIT ?5");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, patient_id)
      .Bind(2, static_cast<std::int64_t>(SessionMode::kLive))
      .Bind(3, static_cast<std::int64_t>(SessionKind::kPatient))
      .Bind(4, since_unix)
      .Bind(5, std::int64_t{kMaxOutcomes});
  return AllRows<SessionOutcome>(*st, [](const Statement& row) -> ApiResult<SessionOutcome> {
    SessionOutcome o;
    o.session_id = row.ColumnInt(0);
    o.started_unix = row.ColumnInt(1);
    o.routine_id = row.ColumnText(2);
    auto state = SessionStateFrom(row.ColumnInt(3));
    if (!state) {
      return ApiStatus::Internal("session " + std::to_string(o.session_id) +
                                 " has an unknown state");
    }
    o.state = *state;
    o.score = OptionalDouble(row, 4);
    o.gate.prescription_version = static_cast<std::uint32_t>(row.ColumnInt(5));
    o.gate.tolerance_deg = OptionalDouble(row, 6);
    o.gate.hold_s = OptionalDouble(row, 7);
    if (!row.ColumnIsNull(8)) o.exertion = static_cast<int>(row.ColumnInt(8));
    if (!row.ColumnIsNull(9)) o.pain = static_cast<int>(row.ColumnInt(9));
    o.skipped_poses = static_cast<int>(row.ColumnInt(10));
    o.poses = static_cast<int>(row.ColumnInt(11));
    return o;
  });
}

ApiStatus ProgrammeStore::Rate(std::int64_t session_id, int exertion, int pain,
                               std::int64_t rated_by) {
  auto db = pool_.Acquire();
  auto st = db->Prepare(
      "INSERT INTO session_ratings (session_id, exertion, pain, rated_by, rated_unix) VALUES "
      "(?1, ?2, ?3, ?4, ?5) ON CONFLICT (session_id) DO UPDATE SET exertion = excluded.exertion, "
      "pain = excluded.pain, rated_by = excluded.rated_by, rated_unix = excluded.rated_unix");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, session_id)
      .Bind(2, std::int64_t{exertion})
      .Bind(3, std::int64_t{pain})
      .Bind(4, rated_by)
      .Bind(5, clock_());
  if (Status s = st->Run(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

}  // namespace emotion::server

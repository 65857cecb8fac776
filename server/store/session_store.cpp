#include "server/store/session_store.h"

#include "server/storage/pool.h"
#include "server/store/store_sql.h"

namespace emotion::server {

using storage::Statement;
using storage::Transaction;

namespace {

constexpr const char* kSessionColumns =
    "SELECT s.id, s.patient_id, s.routine_id, s.mode, s.state, COALESCE(s.started_by, 0), "
    "COALESCE(s.source_session_id, 0), s.started_unix, s.ended_unix, s.durable_sequence, "
    "s.frame_count, s.last_time_s, s.milestones_completed, COALESCE(f.score, 0), s.worn_segments, "
    "s.kind, s.prescription_version, s.gate_tolerance_deg, s.gate_hold_s "
    "FROM sessions s LEFT JOIN feedback f ON f.session_id = s.id ";

ApiResult<SessionRecord> SessionFromRow(const Statement& st) {
  SessionRecord s;
  s.id = st.ColumnInt(0);
  s.patient_id = st.ColumnInt(1);
  s.routine_id = st.ColumnText(2);
  auto mode = SessionModeFrom(st.ColumnInt(3));
  auto state = SessionStateFrom(st.ColumnInt(4));
  if (!mode || !state) {
    return ApiStatus::Internal("session " + std::to_string(s.id) + " has an unknown mode or state");
  }
  s.mode = *mode;
  s.state = *state;
  s.started_by = st.ColumnInt(5);
  s.source_session_id = st.ColumnInt(6);
  s.started_unix = st.ColumnInt(7);
  s.ended_unix = st.ColumnInt(8);
  s.durable_sequence = static_cast<std::uint64_t>(st.ColumnInt(9));
  s.frame_count = static_cast<std::uint64_t>(st.ColumnInt(10));
  s.last_time_s = st.ColumnDouble(11);
  s.milestones_completed = static_cast<std::uint32_t>(st.ColumnInt(12));
  s.score = st.ColumnDouble(13);
  // The column's CHECK keeps it within the ten segments, the pelvis's bit set.
  const auto worn = SegmentSet::FromBits(static_cast<std::uint32_t>(st.ColumnInt(14)));
  if (!worn || !worn->Has(Segment::kPelvis)) {
    return ApiStatus::Internal("session " + std::to_string(s.id) + " has worn segments " +
                               std::to_string(st.ColumnInt(14)) +
                               ", not a set of segments with the pelvis");
  }
  s.worn = *worn;
  const auto kind = SessionKindFrom(st.ColumnInt(15));
  if (!kind) return ApiStatus::Internal("session " + std::to_string(s.id) + " has an unknown kind");
  s.kind = *kind;
  s.gate.prescription_version = static_cast<std::uint32_t>(st.ColumnInt(16));
  s.gate.tolerance_deg = OptionalDouble(st, 17);
  s.gate.hold_s = OptionalDouble(st, 18);
  return s;
}

constexpr std::string_view kDeleteGateRecords = "DELETE FROM session_gates WHERE session_id = ?1";
constexpr std::string_view kInsertGateRecord =
    "INSERT INTO session_gates (session_id, milestone, waited_s, required_hold_s, tolerance_deg, "
    "skipped) VALUES (?1, ?2, ?3, ?4, ?5, ?6)";
constexpr std::string_view kSelectGateRecords =
    "SELECT milestone, waited_s, required_hold_s, tolerance_deg, skipped FROM session_gates "
    "WHERE session_id = ?1 ORDER BY milestone";

// The session's gate records, in place of any it had, inside the caller's transaction.
ApiStatus PutGateRecords(storage::Database& db, std::int64_t session_id,
                         const std::vector<GateRecord>& records) {
  auto del = db.Prepare(kDeleteGateRecords);
  if (!del.ok()) return Db(del.status());
  del->Bind(1, session_id);
  if (Status s = del->Run(); !s.ok()) return Db(s);
  if (records.empty()) return ApiStatus::Ok();
  auto insert = db.Prepare(kInsertGateRecord);
  if (!insert.ok()) return Db(insert.status());
  for (const GateRecord& r : records) {
    insert->Reset();
    insert->Bind(1, session_id)
        .Bind(2, static_cast<std::int64_t>(r.milestone))
        .Bind(3, r.waited_s)
        .Bind(4, r.required_hold_s)
        .Bind(5, r.tolerance_deg)
        .Bind(6, static_cast<std::int64_t>(r.skipped ? 1 : 0));
    if (Status s = insert->Run(); !s.ok()) return Db(s);
  }
  return ApiStatus::Ok();
}

}  // namespace

ApiResult<SessionRecord> SessionStore::CreateSession(const NewSession& session) {
  // One open session per patient, whichever server starts it: in one transaction the patient's
  // open sessions end and the new one begins. The unique index sessions_one_open (migration 2)
  // makes a transaction that raced another for the same patient fail at its insert (on
  // PostgreSQL; SQLite's write lock lets them run one after the other); it is tried again, and
  // then ends the session the other one began.
  constexpr int kTries = 5;
  for (int attempt = 1;; ++attempt) {
    bool raced = false;
    auto id = TryCreateSession(session, &raced);
    if (id.ok()) return GetSession(*id);
    if (!raced || attempt == kTries) return id.status();
  }
}

ApiResult<std::int64_t> SessionStore::TryCreateSession(const NewSession& session, bool* raced) {
  auto db = pool_.Acquire();
  auto txn = Transaction::Begin(*db);
  if (!txn.ok()) return Db(txn.status());
  const std::int64_t now = clock_();
  auto end = db->Prepare(
      "UPDATE sessions SET state = ?2, ended_unix = ?3 WHERE patient_id = ?1 AND state IN (?4, "
      "?5)");
  if (!end.ok()) return Db(end.status());
  end->Bind(1, session.patient_id)
      .Bind(2, Bound(SessionState::kEnded))
      .Bind(3, now)
      .Bind(4, Bound(SessionState::kActive))
      .Bind(5, Bound(SessionState::kInterrupted));
  if (Status s = end->Run(); !s.ok()) return Db(s);
  auto st = db->Prepare(
      "INSERT INTO sessions (patient_id, routine_id, mode, state, started_by, "
      "source_session_id, started_unix, kind, prescription_version, gate_tolerance_deg, "
      "gate_hold_s) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11) RETURNING id");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, session.patient_id)
      .Bind(2, std::string_view(session.routine_id))
      .Bind(3, static_cast<std::int64_t>(session.mode))
      .Bind(4, Bound(SessionState::kActive))
      .Bind(5, session.started_by)
      .Bind(7, now)
      .Bind(8, static_cast<std::int64_t>(session.kind))
      .Bind(9, static_cast<std::int64_t>(session.gate.prescription_version));
  if (session.source_session_id != 0) {
    st->Bind(6, session.source_session_id);
  } else {
    st->BindNull(6);
  }
  BindOptional(*st, 10, session.gate.tolerance_deg);
  BindOptional(*st, 11, session.gate.hold_s);
  // Stepped here, not through InsertReturning: a broken constraint is the race above.
  auto row = st->Step();
  if (!row.ok()) {
    *raced = row.status().code() == ErrorCode::kFailedPrecondition;
    return Db(row.status());
  }
  if (*row != storage::Statement::StepResult::kRow) {
    return ApiStatus::Internal("database: a new session has no id");
  }
  const std::int64_t id = st->ColumnInt(0);
  if (auto more = st->Step(); !more.ok()) return Db(more.status());
  if (Status s = (*txn)->Commit(); !s.ok()) return Db(s);
  return id;
}

ApiResult<SessionRecord> SessionStore::GetSession(std::int64_t id) {
  auto db = pool_.Acquire();
  auto st = db->Prepare(std::string(kSessionColumns) + "WHERE s.id = ?1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, id);
  auto row = HasRow(*st);
  if (!row.ok()) return row.status();
  if (!*row) return ApiStatus::NotFound("session " + std::to_string(id) + " not found");
  return SessionFromRow(*st);
}

ApiResult<SessionRecord> SessionStore::CurrentSession(std::int64_t patient_id) {
  auto db = pool_.Acquire();
  auto st = db->Prepare(std::string(kSessionColumns) +
                        "WHERE s.patient_id = ?1 AND s.state IN (?2, ?3) "
                        "ORDER BY s.id DESC LIMIT 1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, patient_id)
      .Bind(2, Bound(SessionState::kActive))
      .Bind(3, Bound(SessionState::kInterrupted));
  auto row = HasRow(*st);
  if (!row.ok()) return row.status();
  if (!*row) {
    return ApiStatus::NotFound("no active or interrupted session for patient " +
                               std::to_string(patient_id));
  }
  return SessionFromRow(*st);
}

ApiResult<SessionStore::PatientUsage> SessionStore::UsageOf(std::int64_t patient_id,
                                                            std::int64_t since_unix) {
  auto db = pool_.Acquire();
  auto st = db->Prepare(
      "SELECT count(*) FILTER (WHERE started_unix >= ?2), COALESCE(sum(frame_count), 0) "
      "FROM sessions WHERE patient_id = ?1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, patient_id).Bind(2, since_unix);
  auto row = HasRow(*st);
  if (!row.ok()) return row.status();
  PatientUsage usage;
  usage.sessions_since = st->ColumnInt(0);
  usage.stored_frames = st->ColumnInt(1);
  return usage;
}

ApiResult<SessionStore::SessionSummary> SessionStore::SummaryOf(std::int64_t patient_id,
                                                                std::int64_t since_unix,
                                                                std::size_t scores) {
  auto db = pool_.Acquire();
  SessionSummary summary;
  auto counts = db->Prepare(
      "SELECT count(*), count(*) FILTER (WHERE started_unix >= ?2) FROM sessions "
      "WHERE patient_id = ?1");
  if (!counts.ok()) return Db(counts.status());
  counts->Bind(1, patient_id).Bind(2, since_unix);
  auto row = HasRow(*counts);
  if (!row.ok()) return row.status();
  summary.sessions = counts->ColumnInt(0);
  summary.sessions_since = counts->ColumnInt(1);
  if (summary.sessions == 0) return summary;

  auto newest = db->Prepare(
      "SELECT started_unix, state FROM sessions WHERE patient_id = ?1 "
      "ORDER BY started_unix DESC, id LIMIT 1");
  if (!newest.ok()) return Db(newest.status());
  newest->Bind(1, patient_id);
  row = HasRow(*newest);
  if (!row.ok()) return row.status();
  if (*row) {
    summary.newest_started_unix = newest->ColumnInt(0);
    summary.newest_state = SessionStateFrom(newest->ColumnInt(1));
    if (!summary.newest_state) {
      return ApiStatus::Internal("a session of patient " + std::to_string(patient_id) +
                                 " has an unknown state");
    }
  }

  auto finished = db->Prepare(
      "SELECT COALESCE(f.score, 0) FROM sessions s LEFT JOIN feedback f ON f.session_id = s.id "
      "WHERE s.patient_id = ?1 AND s.state = ?2 ORDER BY s.started_unix DESC, s.id DESC LIMIT ?3");
  if (!finished.ok()) return Db(finished.status());
  finished->Bind(1, patient_id)
      .Bind(2, Bound(SessionState::kFinished))
      .Bind(3, static_cast<std::int64_t>(scores));
  auto newest_first = AllRows<double>(
      *finished, [](const Statement& st) -> ApiResult<double> { return st.ColumnDouble(0); });
  if (!newest_first.ok()) return newest_first.status();
  summary.recent_scores.assign(newest_first->rbegin(), newest_first->rend());
  return summary;
}

ApiResult<std::vector<SessionRecord>> SessionStore::ListSessions(std::int64_t patient_id) {
  auto db = pool_.Acquire();
  auto st = db->Prepare(std::string(kSessionColumns) + "WHERE s.patient_id = ?1 ORDER BY s.id");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, patient_id);
  return AllRows<SessionRecord>(*st, SessionFromRow);
}

ApiStatus SessionStore::SetSessionState(std::int64_t id, SessionState state) {
  auto db = pool_.Acquire();
  // A session that is over stays over: another server may have ended it (a new session for the
  // patient) while this one still held it.
  auto st = db->Prepare(
      "UPDATE sessions SET state = ?2, ended_unix = ?3 WHERE id = ?1 AND state IN (?4, ?5)");
  if (!st.ok()) return Db(st.status());
  const bool over = IsOver(state);
  st->Bind(1, id)
      .Bind(2, Bound(state))
      .Bind(3, over ? clock_() : std::int64_t{0})
      .Bind(4, Bound(SessionState::kActive))
      .Bind(5, Bound(SessionState::kInterrupted));
  if (Status s = st->Run(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

ApiStatus SessionStore::SetWorn(std::int64_t id, SegmentSet worn) {
  auto db = pool_.Acquire();
  // Only before the first frame: the frames stored were worn as they were.
  auto st = db->Prepare("UPDATE sessions SET worn_segments = ?2 WHERE id = ?1 AND frame_count = 0");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, id).Bind(2, static_cast<std::int64_t>(worn.bits()));
  if (Status s = st->Run(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

ApiStatus SessionStore::FinishSession(std::int64_t id, const FeedbackRecord& f,
                                      const std::string& owner) {
  auto db = pool_.Acquire();
  auto txn = Transaction::Begin(*db);
  if (!txn.ok()) return Db(txn.status());
  // Only an open session finishes (one ended meanwhile stays ended), and with leases only on the
  // replica that holds it: another may have taken it over from frames this one never stored.
  const std::string finish =
      "UPDATE sessions SET state = ?3, ended_unix = ?2 WHERE id = ?1 AND state IN (?4, ?5)" +
      std::string(owner.empty() ? "" : " AND owner = ?6") + " RETURNING id";
  auto update = db->Prepare(finish);
  if (!update.ok()) return Db(update.status());
  const std::int64_t now = clock_();
  update->Bind(1, id)
      .Bind(2, now)
      .Bind(3, Bound(SessionState::kFinished))
      .Bind(4, Bound(SessionState::kActive))
      .Bind(5, Bound(SessionState::kInterrupted));
  if (!owner.empty()) update->Bind(6, std::string_view(owner));
  auto finished = InsertReturning(*update);
  if (!finished.ok()) return finished.status();
  if (!finished->has_value()) {
    return ApiStatus::FailedPrecondition("session " + std::to_string(id) +
                                         " is over, or runs on another replica now");
  }
  auto insert = db->Prepare(
      "INSERT INTO feedback (session_id, json, table_text, score, pose_score, timing_score, "
      "smoothness_score, created_unix) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8) "
      "ON CONFLICT (session_id) DO UPDATE SET json = excluded.json, "
      "table_text = excluded.table_text, score = excluded.score, "
      "pose_score = excluded.pose_score, timing_score = excluded.timing_score, "
      "smoothness_score = excluded.smoothness_score, created_unix = excluded.created_unix");
  if (!insert.ok()) return Db(insert.status());
  insert->Bind(1, id)
      .Bind(2, std::string_view(f.json))
      .Bind(3, std::string_view(f.table))
      .Bind(4, f.score)
      .Bind(5, f.pose_score)
      .Bind(6, f.timing_score)
      .Bind(7, f.smoothness_score)
      .Bind(8, now);
  if (Status s = insert->Run(); !s.ok()) return Db(s);
  if (ApiStatus s = PutGateRecords(*db, id, f.gate); !s.ok()) return s;
  if (Status s = (*txn)->Commit(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

ApiResult<FeedbackRecord> FeedbackStore::GetFeedback(std::int64_t session_id) {
  auto db = pool_.Acquire();
  auto st = db->Prepare(
      "SELECT json, table_text, score, pose_score, timing_score, smoothness_score FROM feedback "
      "WHERE session_id = ?1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, session_id);
  auto row = HasRow(*st);
  if (!row.ok()) return row.status();
  if (!*row) {
    return ApiStatus::NotFound("session " + std::to_string(session_id) +
                               " has no feedback (it is not finished)");
  }
  FeedbackRecord f;
  f.json = st->ColumnText(0);
  f.table = st->ColumnText(1);
  f.score = st->ColumnDouble(2);
  f.pose_score = st->ColumnDouble(3);
  f.timing_score = st->ColumnDouble(4);
  f.smoothness_score = st->ColumnDouble(5);
  return f;
}

ApiResult<std::vector<GateRecord>> FeedbackStore::GateRecords(std::int64_t session_id) {
  auto db = pool_.Acquire();
  auto st = db->Prepare(kSelectGateRecords);
  if (!st.ok()) return Db(st.status());
  st->Bind(1, session_id);
  return AllRows<GateRecord>(*st, [session_id](const Statement& row) -> ApiResult<GateRecord> {
    const std::int64_t milestone = row.ColumnInt(0);
    const std::int64_t skipped = row.ColumnInt(4);
    // The table's CHECKs hold these; a row that breaks them was not written by this server.
    if (milestone < 1 || milestone > kMaxMilestones || (skipped != 0 && skipped != 1)) {
      return ApiStatus::Internal("session " + std::to_string(session_id) +
                                 ": stored gate record of milestone " + std::to_string(milestone) +
                                 " is out of bounds");
    }
    GateRecord r;
    r.milestone = static_cast<std::uint32_t>(milestone);
    r.waited_s = row.ColumnDouble(1);
    r.required_hold_s = row.ColumnDouble(2);
    r.tolerance_deg = row.ColumnDouble(3);
    r.skipped = skipped == 1;
    return r;
  });
}

ApiResult<std::vector<ProgressRecord>> FeedbackStore::Progress(std::int64_t patient_id,
                                                               const std::string& routine_id) {
  if (ApiStatus s = NoNul(routine_id, "routine id"); !s.ok()) return s;
  auto db = pool_.Acquire();
  auto st = db->Prepare(
      "SELECT s.id, s.started_unix, s.routine_id, f.score, f.pose_score, f.timing_score, "
      "f.smoothness_score FROM sessions s JOIN feedback f ON f.session_id = s.id "
      "WHERE s.patient_id = ?1 AND (?2 = '' OR s.routine_id = ?2) ORDER BY s.started_unix, s.id");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, patient_id).Bind(2, std::string_view(routine_id));
  return AllRows<ProgressRecord>(*st, [](const Statement& row) -> ApiResult<ProgressRecord> {
    ProgressRecord p;
    p.session_id = row.ColumnInt(0);
    p.started_unix = row.ColumnInt(1);
    p.routine_id = row.ColumnText(2);
    p.feedback.score = row.ColumnDouble(3);
    p.feedback.pose_score = row.ColumnDouble(4);
    p.feedback.timing_score = row.ColumnDouble(5);
    p.feedback.smoothness_score = row.ColumnDouble(6);
    return p;
  });
}

}  // namespace emotion::server

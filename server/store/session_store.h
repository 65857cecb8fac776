// Sessions (one performance each) and the coach's feedback on them. Thread-safe; every call
// borrows a connection from the pool. A session's frames are the TakeStore's (take_store.h), its
// durable progress columns the IngestWriter's (ingest_writer.h).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "emotion/take.h"
#include "server/model/api_status.h"
#include "server/model/model.h"

namespace emotion::storage {
class Pool;
}

namespace emotion::server {

struct FeedbackRecord {
  std::string json;
  std::string table;
  double score = 0, pose_score = 0, timing_score = 0, smoothness_score = 0;
  // What the gate did at each milestone of the take the feedback rates (TakeInfo::gate): stored
  // with it by FinishSession, read back by FeedbackStore::GateRecords, not by GetFeedback.
  std::vector<GateRecord> gate;
};

struct ProgressRecord {
  std::int64_t session_id = 0;
  std::int64_t started_unix = 0;
  std::string routine_id;
  FeedbackRecord feedback;  // json and table left empty
};

// A session to begin. An expert recording's patient_id is its author.
struct NewSession {
  std::int64_t patient_id = 0;
  std::string routine_id;
  SessionMode mode = SessionMode::kLive;
  std::int64_t started_by = 0;
  std::int64_t source_session_id = 0;  // player playback: the session replayed
  SessionKind kind = SessionKind::kPatient;
  PrescribedGate gate = {};
};

class SessionStore {
 public:
  SessionStore(storage::Pool& pool, Clock clock) : pool_(pool), clock_(std::move(clock)) {}

  // Ends the patient's open (active or interrupted) sessions and begins the new one, at once.
  ApiResult<SessionRecord> CreateSession(const NewSession& session);
  ApiResult<SessionRecord> GetSession(std::int64_t id);
  // The patient's newest session that is active or interrupted.
  ApiResult<SessionRecord> CurrentSession(std::int64_t patient_id);
  ApiResult<std::vector<SessionRecord>> ListSessions(std::int64_t patient_id);
  // What a patient holds in storage, for the quotas (SessionsService): sessions started at or
  // after `since_unix`, and frames stored over all sessions.
  struct PatientUsage {
    std::int64_t sessions_since = 0;
    std::int64_t stored_frames = 0;
  };
  ApiResult<PatientUsage> UsageOf(std::int64_t patient_id, std::int64_t since_unix);
  // The patients' list's figures of a patient's sessions (Programmes.ListPatientOverviews),
  // read without reading every session: how many, how many started at or after `since_unix`,
  // the newest (by start, the first made among equals), and the overall scores of the last
  // `scores` finished sessions (by start, then id), oldest first.
  struct SessionSummary {
    std::int64_t sessions = 0;
    std::int64_t sessions_since = 0;
    std::optional<SessionState> newest_state;  // none: no session yet
    std::int64_t newest_started_unix = 0;
    std::vector<double> recent_scores;
  };
  ApiResult<SessionSummary> SummaryOf(std::int64_t patient_id, std::int64_t since_unix,
                                      std::size_t scores);
  ApiStatus SetSessionState(std::int64_t id, SessionState state);
  // The segments the session's player wears (docs/conventions.md §11); changes nothing once the
  // session has a stored frame.
  ApiStatus SetWorn(std::int64_t id, SegmentSet worn);
  // Stores the feedback with its gate records and marks the session finished, in one
  // transaction. FAILED_PRECONDITION (nothing stored) when the session is no longer open or, with
  // `owner`, no longer its.
  ApiStatus FinishSession(std::int64_t id, const FeedbackRecord& feedback,
                          const std::string& owner = "");

 private:
  ApiResult<std::int64_t> TryCreateSession(const NewSession& session, bool* raced);
  storage::Pool& pool_;
  const Clock clock_;
};

// The feedback of finished sessions, one at a time or as a patient's progress.
class FeedbackStore {
 public:
  explicit FeedbackStore(storage::Pool& pool) : pool_(pool) {}
  ApiResult<FeedbackRecord> GetFeedback(std::int64_t session_id);
  // The gate records stored with a finished session's feedback, in milestone order; none for a
  // session that is not finished, or was finished before schema version 4. A stored row out of
  // bounds is INTERNAL.
  ApiResult<std::vector<GateRecord>> GateRecords(std::int64_t session_id);
  ApiResult<std::vector<ProgressRecord>> Progress(std::int64_t patient_id,
                                                  const std::string& routine_id);

 private:
  storage::Pool& pool_;
};

}  // namespace emotion::server

// The home programme's records (docs/programme.md): each patient's prescription in versions
// that never change, the live sessions done under them, and the patient's rating of each
// session. Thread-safe; every call borrows a connection from the pool. The rules that turn these
// into what is due and how far the patient keeps to it are emotion/programme.h's.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "emotion/programme.h"
#include "server/model/api_status.h"
#include "server/model/model.h"

namespace emotion::storage {
class Pool;
}

namespace emotion::server {

// One version of a patient's prescription.
struct PrescriptionRecord {
  std::int64_t patient_id = 0;
  std::uint32_t version = 0;
  Prescription prescription;
  std::string time_zone;        // IANA name; days are counted there
  std::string note;             // to the patient
  std::int64_t created_by = 0;  // 0 once that account is gone
  std::int64_t created_unix = 0;
};

// A patient's live session as the programme sees it.
struct SessionOutcome {
  std::int64_t session_id = 0;
  std::int64_t started_unix = 0;
  std::string routine_id;
  SessionState state = SessionState::kActive;
  std::optional<double> score;  // when finished
  PrescribedGate gate;
  std::optional<int> exertion;  // Borg CR10, when rated
  std::optional<int> pain;
  int skipped_poses = 0;
  int poses = 0;  // gate records: the milestones of a finished session
};

class ProgrammeStore {
 public:
  // The most sessions Outcomes reads, newest first: more than two years of daily sessions.
  static constexpr int kMaxOutcomes = 1000;

  ProgrammeStore(storage::Pool& pool, Clock clock) : pool_(pool), clock_(std::move(clock)) {}

  // Stores `record` (checked by the caller; its version and time are set here) as the patient's
  // next version and returns it as stored. UNAVAILABLE (try again) when another version was stored
  // at the same moment.
  ApiResult<PrescriptionRecord> AddVersion(PrescriptionRecord record);
  // The newest version, or none.
  ApiResult<std::optional<PrescriptionRecord>> Current(std::int64_t patient_id);
  // Every version, newest first.
  ApiResult<std::vector<PrescriptionRecord>> Versions(std::int64_t patient_id);
  // The patient's live patient sessions started at or after `since_unix`, newest first, at most
  // kMaxOutcomes.
  ApiResult<std::vector<SessionOutcome>> Outcomes(std::int64_t patient_id, std::int64_t since_unix);
  // Stores (or replaces) the rating of a session; the caller has checked who may.
  ApiStatus Rate(std::int64_t session_id, int exertion, int pain, std::int64_t rated_by);

 private:
  ApiResult<std::vector<PrescriptionRecord>> Read(std::int64_t patient_id, bool newest_only);

  storage::Pool& pool_;
  const Clock clock_;
};

}  // namespace emotion::server

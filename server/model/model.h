// What the server stores, as plain structs: accounts, routines, sessions. The numbers of the enums
// are those of emotion.v1 (proto/emotion/v1/types.proto) and of the database columns; a stored
// integer goes through the From* functions, which refuse unknown values, before it becomes one.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "emotion/skeleton.h"

namespace emotion::server {

enum class Role : int { kPlayer = 1, kTherapist = 2, kAdmin = 3 };
enum class SessionMode : int {
  kCalibrate = 1,
  kExpertPlayback = 2,
  kLive = 3,
  kPlayerPlayback = 4
};
enum class SessionState : int { kActive = 1, kInterrupted = 2, kFinished = 3, kEnded = 4 };
// Finished or ended: nothing more is recorded in it, and its patient may rate it.
inline bool IsOver(SessionState s) {
  return s == SessionState::kFinished || s == SessionState::kEnded;
}
// Whose take a session records: a patient's, or an expert's (a therapist recording a take that
// may become a routine's expert; docs/server.md, "Expert recordings").
enum class SessionKind : int { kPatient = 1, kExpertRecording = 2 };

std::optional<Role> RoleFrom(std::int64_t value);
std::optional<SessionMode> SessionModeFrom(std::int64_t value);
std::optional<SessionState> SessionStateFrom(std::int64_t value);
std::optional<SessionKind> SessionKindFrom(std::int64_t value);
const char* RoleName(Role role);  // "player", "therapist", "admin"

struct Account {
  std::int64_t id = 0;
  std::string name;
  Role role = Role::kPlayer;
  std::string display_name;
  std::int64_t created_unix = 0;
};

// Who is calling: the account behind the request's bearer token.
struct Caller {
  Account account;
  std::string token_hash;  // of the token this request carried
  std::int64_t id() const { return account.id; }
  Role role() const { return account.role; }
};

// The version of the patient's prescription a live session runs under (0: none) and the gate it
// prescribes for the session's routine: every milestone's tolerance and hold (none: the
// routine's own). Set when the session starts (docs/programme.md).
struct PrescribedGate {
  std::uint32_t prescription_version = 0;
  std::optional<double> tolerance_deg;
  std::optional<double> hold_s;
  bool operator==(const PrescribedGate&) const = default;
};

struct SessionRecord {
  std::int64_t id = 0;
  std::int64_t patient_id = 0;
  std::string routine_id;
  SessionMode mode = SessionMode::kLive;
  SessionState state = SessionState::kActive;
  std::int64_t started_by = 0;
  std::int64_t source_session_id = 0;
  std::int64_t started_unix = 0;
  std::int64_t ended_unix = 0;
  std::uint64_t durable_sequence = 0;
  std::uint64_t frame_count = 0;
  double last_time_s = 0;
  std::uint32_t milestones_completed = 0;
  double score = 0;  // from the feedback, when there is one
  // The segments the player wears sensors on (docs/conventions.md §11): the agent's hello sets
  // them before the first frame.
  SegmentSet worn = SegmentSet::All();
  // An expert recording's patient_id is its author.
  SessionKind kind = SessionKind::kPatient;
  // The prescription it runs under and the gate prescribed for it (docs/programme.md).
  PrescribedGate gate;
};

// The clock the stores and the hub read (Unix seconds); tests pass one they set.
using Clock = std::function<std::int64_t()>;

}  // namespace emotion::server

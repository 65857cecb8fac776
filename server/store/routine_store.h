// Routines (the routine file and its expert take) and which player has which. Thread-safe; every
// call borrows a connection from the pool. Routines are never changed once stored (an upload
// needs a new id), so replicas may cache them (routine_cache.h).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "server/model/api_status.h"
#include "server/model/model.h"

namespace emotion::storage {
class Pool;
}

namespace emotion::server {

class AccountStore;

struct RoutineRecord {
  std::string id;
  std::string title;
  std::string source_text;  // empty in lists
  std::string expert_take;  // binary take file; empty in lists
};

class RoutineStore {
 public:
  RoutineStore(storage::Pool& pool, AccountStore& accounts, Clock clock)
      : pool_(pool), accounts_(accounts), clock_(std::move(clock)) {}

  // Puts in the built-in routines that are missing, and brings those an older server put in up to
  // this program's (their text, title and expert take): built-in routines come with the program,
  // so an upgrade brings its mended poses. Uploaded routines are never touched.
  ApiStatus SeedBuiltins();
  ApiResult<std::vector<RoutineRecord>> ListRoutines(std::optional<std::int64_t> patient_id);
  ApiResult<RoutineRecord> GetRoutine(const std::string& id);
  // NOT_FOUND unless a routine has this id; reads none of it.
  ApiStatus CheckExists(const std::string& id);
  ApiStatus AddRoutine(const RoutineRecord& routine, std::optional<std::int64_t> uploaded_by);
  ApiStatus AssignRoutine(std::int64_t patient_id, const std::string& routine_id,
                          std::int64_t assigned_by);

 private:
  // The built-in row of `routine.id`, rewritten when it differs.
  ApiStatus RefreshBuiltin(const RoutineRecord& routine);

  storage::Pool& pool_;
  AccountStore& accounts_;
  const Clock clock_;
};

}  // namespace emotion::server

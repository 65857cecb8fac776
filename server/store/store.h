// The server's records, by aggregate: accounts (with tokens and the log-in delay), routines,
// sessions, feedback, the frames of stored takes, the leases of live sessions and the home
// programme. Each store is thread-safe and borrows connections from one pool; the engine is
// SQLite (a file) or PostgreSQL (a URL), chosen by --db (docs/storage.md). Take frames are
// written by the IngestWriter on its own connection (ingest_writer.h); the stores only read them.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "server/model/api_status.h"
#include "server/storage/database.h"
#include "server/store/account_store.h"
#include "server/store/lease_store.h"
#include "server/store/programme_store.h"
#include "server/store/routine_store.h"
#include "server/store/session_store.h"
#include "server/store/take_store.h"

namespace emotion::storage {
class Pool;
}

namespace emotion::server {

class Store {
 public:
  struct Options {
    std::string path;  // an SQLite file, or a PostgreSQL URL or key=value string
    storage::Database::Options database;
    AccountStore::Options accounts;
    std::function<std::int64_t()> clock;  // Unix seconds; empty: the system clock
    int connections = 4;                  // the pool the request paths share
  };

  // Opens the database, applies the migrations, puts in the built-in routines that are missing
  // and marks sessions left active by a run that ended (and that no live replica holds) as
  // interrupted.
  static ApiResult<std::unique_ptr<Store>> Open(const Options& options);
  ~Store();

  std::int64_t Now() const { return clock_(); }
  storage::Engine engine() const;

  AccountStore& accounts() { return *accounts_; }
  RoutineStore& routines() { return *routines_; }
  SessionStore& sessions() { return *sessions_; }
  FeedbackStore& feedback() { return *feedback_; }
  TakeStore& takes() { return *takes_; }
  LeaseStore& leases() { return *leases_; }
  ProgrammeStore& programmes() { return *programmes_; }

 private:
  Store() = default;
  Clock clock_;
  std::unique_ptr<storage::Pool> pool_;
  std::unique_ptr<AccountStore> accounts_;
  std::unique_ptr<RoutineStore> routines_;
  std::unique_ptr<SessionStore> sessions_;
  std::unique_ptr<FeedbackStore> feedback_;
  std::unique_ptr<TakeStore> takes_;
  std::unique_ptr<LeaseStore> leases_;
  std::unique_ptr<ProgrammeStore> programmes_;
};

}  // namespace emotion::server

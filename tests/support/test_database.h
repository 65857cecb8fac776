// The database a test runs on. By default an SQLite file in the test's temporary folder. In the
// run against PostgreSQL (ctest sets EMOTION_TEST_POSTGRES to the conninfo file that
// tests/support/postgres.sh writes) a new database of its own in the run's cluster, dropped when
// the test ends. Without PostgreSQL installed such a test skips: it prints why and exits with 77.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "server/storage/database.h"
#include "temp_dir.h"

namespace emotion::testing {

// The engine this run of the tests is against.
storage::Engine TestEngine();

// A database of its own in a PostgreSQL cluster, dropped (whatever still uses it cut off) when
// this goes: for a test, and for a benchmark's run (tests/bench/load_generator.cpp).
class ScratchPostgres {
 public:
  // Makes database `name` through `admin`, a connection to the cluster's database that
  // `cluster` (a postgresql:// URL) names.
  static Result<std::unique_ptr<ScratchPostgres>> Make(storage::Database& admin,
                                                       const std::string& cluster,
                                                       const std::string& name);
  ~ScratchPostgres();
  ScratchPostgres(const ScratchPostgres&) = delete;
  ScratchPostgres& operator=(const ScratchPostgres&) = delete;

  // The cluster's URL with this database in place of the one it names.
  const std::string& target() const { return target_; }

 private:
  ScratchPostgres(std::string cluster, std::string name, std::string target)
      : cluster_(std::move(cluster)), name_(std::move(name)), target_(std::move(target)) {}
  std::string cluster_, name_, target_;
};

class TestDatabase {
 public:
  // `file`: the SQLite file's name in `dir`.
  explicit TestDatabase(const TempDir& dir, const std::string& file = "emotion.db");
  ~TestDatabase();
  TestDatabase(const TestDatabase&) = delete;
  TestDatabase& operator=(const TestDatabase&) = delete;

  // What --db takes: the file, or the PostgreSQL URL.
  const std::string& target() const { return target_; }
  storage::Engine engine() const { return engine_; }

 private:
  storage::Engine engine_;
  std::string target_;
  std::unique_ptr<ScratchPostgres> scratch_;  // PostgreSQL: this test's database
};

// SQL that makes every later insert into take_chunks fail, as a full disk would, while the row
// of the table `broken` says 1 (`UPDATE broken SET on_ = 0` heals it); only the chunks of
// `session_id` when given.
std::string RefuseChunksSql(storage::Engine engine, std::optional<std::int64_t> session_id = {});

}  // namespace emotion::testing

// The database a test runs on. By default an SQLite file in the test's temporary folder. In the
// run against PostgreSQL (ctest sets EMOTION_TEST_POSTGRES to the conninfo file that
// tests/support/postgres.sh writes) a new database of its own in the run's cluster, dropped when
// the test ends. Without PostgreSQL installed such a test skips: it prints why and exits with 77.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "storage/database.h"
#include "temp_dir.h"

namespace emotion::testing {

// The engine this run of the tests is against.
storage::Engine TestEngine();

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
  std::string admin_;  // PostgreSQL: the cluster's maintenance database
  std::string name_;   // PostgreSQL: this test's database
};

// SQL that makes every later insert into take_chunks fail, as a full disk would, while the row
// of the table `broken` says 1 (`UPDATE broken SET on_ = 0` heals it); only the chunks of
// `session_id` when given.
std::string RefuseChunksSql(storage::Engine engine, std::optional<std::int64_t> session_id = {});

}  // namespace emotion::testing

#include "test_database.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>

namespace emotion::testing {
namespace {

// The run's cluster, or why there is none; read once.
struct Cluster {
  std::string conninfo;
  std::string missing;
};

const Cluster& TheCluster() {
  static const Cluster cluster = [] {
    Cluster c;
    const char* file = std::getenv("EMOTION_TEST_POSTGRES");
    if (file == nullptr || *file == '\0') return c;
    std::ifstream in(file);
    if (!std::getline(in, c.conninfo) || c.conninfo.empty()) {
      const std::string dir = std::string(file).substr(0, std::string(file).rfind('/'));
      std::ifstream why(dir + "/missing");
      if (!std::getline(why, c.missing)) {
        c.missing = std::string("the PostgreSQL test cluster did not start (no ") + file + ")";
      }
    }
    return c;
  }();
  return cluster;
}

[[noreturn]] void Skip(const std::string& why) {
  std::fprintf(stderr, "skipped: this test runs against PostgreSQL, and %s\n", why.c_str());
  std::fflush(stderr);
  std::_Exit(77);  // ctest's SKIP_RETURN_CODE
}

}  // namespace

Result<std::unique_ptr<ScratchPostgres>> ScratchPostgres::Make(storage::Database& admin,
                                                               const std::string& cluster,
                                                               const std::string& name) {
  if (Status s = admin.Execute("CREATE DATABASE " + name); !s.ok()) {
    return s.WithContext("CREATE DATABASE " + name);
  }
  const std::size_t authority = cluster.find("://") + 3;
  const std::size_t path = cluster.find_first_of("/?", authority);
  const std::size_t query = cluster.find('?', authority);
  std::string target = cluster.substr(0, path == std::string::npos ? cluster.size() : path) + "/" +
                       name + (query == std::string::npos ? "" : cluster.substr(query));
  return std::unique_ptr<ScratchPostgres>(new ScratchPostgres(cluster, name, std::move(target)));
}

ScratchPostgres::~ScratchPostgres() {
  auto db = storage::Database::Open(cluster_, {});
  if (db.ok()) (void)(*db)->Execute("DROP DATABASE IF EXISTS " + name_ + " WITH (FORCE)");
}

storage::Engine TestEngine() {
  return std::getenv("EMOTION_TEST_POSTGRES") != nullptr ? storage::Engine::kPostgres
                                                         : storage::Engine::kSqlite;
}

TestDatabase::TestDatabase(const TempDir& dir, const std::string& file) : engine_(TestEngine()) {
  if (engine_ == storage::Engine::kSqlite) {
    target_ = dir.file(file);
    return;
  }
  const Cluster& cluster = TheCluster();
  if (cluster.conninfo.empty()) Skip(cluster.missing);
  static std::atomic<int> count{0};
  const std::string name = "t" + std::to_string(getpid()) + "_" + std::to_string(++count);
  auto admin = storage::Database::Open(cluster.conninfo, {});
  if (!admin.ok()) Skip("its cluster cannot be reached: " + admin.status().message());
  auto scratch = ScratchPostgres::Make(**admin, cluster.conninfo, name);
  if (!scratch.ok()) {
    std::fprintf(stderr, "test database: %s\n", scratch.status().message().c_str());
    std::abort();
  }
  scratch_ = std::move(*scratch);
  target_ = scratch_->target();
}

TestDatabase::~TestDatabase() = default;

std::string RefuseChunksSql(storage::Engine engine, std::optional<std::int64_t> session_id) {
  const std::string only =
      session_id ? "NEW.session_id = " + std::to_string(*session_id) + " AND " : "";
  if (engine == storage::Engine::kPostgres) {
    return "CREATE TABLE broken (on_ INTEGER); INSERT INTO broken VALUES (1); "
           "CREATE FUNCTION refuse_chunk() RETURNS trigger LANGUAGE plpgsql AS $$ BEGIN "
           "IF " +
           only +
           "(SELECT on_ FROM broken) = 1 THEN RAISE EXCEPTION 'disk full'; "
           "END IF; RETURN NEW; END $$; "
           "CREATE TRIGGER refuse BEFORE INSERT ON take_chunks FOR EACH ROW "
           "EXECUTE FUNCTION refuse_chunk();";
  }
  return "CREATE TABLE broken (on_ INTEGER); INSERT INTO broken VALUES (1); "
         "CREATE TRIGGER refuse BEFORE INSERT ON take_chunks WHEN " +
         only + "(SELECT on_ FROM broken) = 1 BEGIN SELECT RAISE(ABORT, 'disk full'); END;";
}

}  // namespace emotion::testing

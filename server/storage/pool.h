// A fixed set of open connections to one database, lent to one thread at a time. The request
// paths of the server share a pool, so a slow query or a PostgreSQL round trip holds up only the
// call that makes it (storage::Database is not thread-safe; a lease is exclusive).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "emotion/mutex.h"
#include "server/storage/database.h"

namespace emotion::storage {

class Pool {
 public:
  // Opens `size` connections (at least 1) to `target` (Database::Open).
  static Result<std::unique_ptr<Pool>> Open(const std::string& target,
                                            const Database::Options& options, int size);
  ~Pool();
  Pool(const Pool&) = delete;
  Pool& operator=(const Pool&) = delete;

  // A connection for as long as the lease lives; returned to the pool by its destructor.
  class Lease {
   public:
    Lease(Lease&& other) noexcept : pool_(other.pool_), db_(other.db_) { other.db_ = nullptr; }
    Lease& operator=(Lease&&) = delete;
    ~Lease();
    Database& operator*() const { return *db_; }
    Database* operator->() const { return db_; }

   private:
    friend class Pool;
    Lease(Pool& pool, Database* db) : pool_(pool), db_(db) {}
    Pool& pool_;
    Database* db_;
  };
  // Waits until a connection is free.
  Lease Acquire() ABSL_LOCKS_EXCLUDED(mu_);

  Engine engine() const { return engine_; }
  const std::string& path() const { return path_; }

 private:
  Pool(std::vector<std::unique_ptr<Database>> connections);
  void Return(Database* db) ABSL_LOCKS_EXCLUDED(mu_);

  const std::vector<std::unique_ptr<Database>> connections_;
  const Engine engine_;
  const std::string path_;
  Mutex mu_;
  CondVar returned_;
  std::vector<Database*> free_ ABSL_GUARDED_BY(mu_);
};

}  // namespace emotion::storage

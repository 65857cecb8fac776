#include "server/storage/pool.h"

#include <algorithm>

namespace emotion::storage {

Result<std::unique_ptr<Pool>> Pool::Open(const std::string& target,
                                         const Database::Options& options, int size) {
  std::vector<std::unique_ptr<Database>> connections;
  for (int i = 0; i < std::max(1, size); ++i) {
    auto db = Database::Open(target, options);
    if (!db.ok()) return db.status();
    connections.push_back(std::move(*db));
  }
  return std::unique_ptr<Pool>(new Pool(std::move(connections)));
}

Pool::Pool(std::vector<std::unique_ptr<Database>> connections)
    : connections_(std::move(connections)),
      engine_(connections_.front()->engine()),
      path_(connections_.front()->path()) {
  MutexLock lock(mu_);
  for (const auto& db : connections_) free_.push_back(db.get());
}

Pool::~Pool() = default;

Pool::Lease Pool::Acquire() {
  MutexLock lock(mu_);
  returned_.Wait(lock, [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return !free_.empty(); });
  Database* db = free_.back();
  free_.pop_back();
  return Lease(*this, db);
}

void Pool::Return(Database* db) {
  {
    MutexLock lock(mu_);
    free_.push_back(db);
  }
  returned_.NotifyOne();
}

Pool::Lease::~Lease() {
  if (db_ != nullptr) pool_.Return(db_);
}

}  // namespace emotion::storage

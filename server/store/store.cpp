#include "server/store/store.h"

#include <chrono>

#include "server/storage/migrations.h"
#include "server/storage/pool.h"

namespace emotion::server {

Store::~Store() = default;

storage::Engine Store::engine() const { return pool_->engine(); }

ApiResult<std::unique_ptr<Store>> Store::Open(const Options& options) {
  auto pool = storage::Pool::Open(options.path, options.database, options.connections);
  if (!pool.ok()) return ApiStatus::Internal(pool.status().message());
  {
    auto db = (*pool)->Acquire();
    if (Status s = storage::ApplyMigrations(*db, storage::BuiltinMigrations(*db)); !s.ok()) {
      return ApiStatus::FailedPrecondition(s.message());
    }
  }
  std::unique_ptr<Store> store(new Store());
  store->clock_ = options.clock;
  if (!store->clock_) {
    store->clock_ = [] {
      return std::chrono::duration_cast<std::chrono::seconds>(
                 std::chrono::system_clock::now().time_since_epoch())
          .count();
    };
  }
  store->pool_ = std::move(*pool);
  storage::Pool& p = *store->pool_;
  auto accounts = AccountStore::Create(p, options.accounts, store->clock_);
  if (!accounts.ok()) return accounts.status();
  store->accounts_ = std::move(*accounts);
  store->routines_ = std::make_unique<RoutineStore>(p, *store->accounts_, store->clock_);
  store->sessions_ = std::make_unique<SessionStore>(p, store->clock_);
  store->feedback_ = std::make_unique<FeedbackStore>(p);
  store->takes_ = std::make_unique<TakeStore>(p);
  store->leases_ = std::make_unique<LeaseStore>(p);
  store->programmes_ = std::make_unique<ProgrammeStore>(p, store->clock_);
  if (ApiStatus s = store->routines_->SeedBuiltins(); !s.ok()) return s;
  // Whatever was active when the last run ended (a crash, kill -9) is now interrupted, unless a
  // live replica holds it.
  if (ApiStatus s = store->leases_->InterruptUnheld("", NowMs()); !s.ok()) return s;
  return store;
}

}  // namespace emotion::server

#include "server/store/lease_store.h"

#include <chrono>
#include <functional>

#include "server/storage/pool.h"
#include "server/store/store_sql.h"

namespace emotion::server {

using storage::Transaction;

std::string LeaseOwner(const std::string& address, const std::string& instance) {
  return address + "#" + instance;
}

std::string LeaseAddress(const std::string& owner) {
  const auto hash = owner.rfind('#');
  return hash == std::string::npos ? std::string() : owner.substr(0, hash);
}

std::int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

namespace {

using Binder = std::function<void(storage::Statement&)>;

// Sets `set` on the rows of `sessions` that `where` picks: the ids of the rows it changed.
// `where` has the parameters ?1 on, which `bind_where` binds; `set` those after, up to
// ?`params`, which `bind_set` binds.
// SQLite locks the whole database, never rows: one statement. PostgreSQL locks rows: one
// statement over many would take their locks in an order of its own, the writer's progress
// update of the same rows (ingest_writer.cpp) in another, and the two deadlock
// (docs/benchmarks.md found it for renewals). One row a statement, each committed alone, holds
// one lock at a time and waits for nothing while it does; `where` is checked again on each row
// as the update finds it. A row another transaction holds for longer than kRowLockWait is left
// as it is and listed in `busy`.
struct Updated {
  std::vector<std::int64_t> changed;
  std::vector<std::int64_t> busy;
};
ApiResult<Updated> UpdateEach(storage::Pool& pool, const std::string& set, const std::string& where,
                              int params, const Binder& bind_where, const Binder& bind_set) {
  const auto ids_of = [](storage::Statement& st) {
    return AllRows<std::int64_t>(
        st, [](storage::Statement& row) -> ApiResult<std::int64_t> { return row.ColumnInt(0); });
  };
  auto db = pool.Acquire();
  if (pool.engine() == storage::Engine::kSqlite) {
    auto st = db->Prepare("UPDATE sessions SET " + set + " WHERE " + where + " RETURNING id");
    if (!st.ok()) return Db(st.status());
    bind_where(*st);
    bind_set(*st);
    auto changed = ids_of(*st);
    if (!changed.ok()) return changed.status();
    return Updated{std::move(*changed), {}};
  }
  auto list = db->Prepare("SELECT id FROM sessions WHERE " + where);
  if (!list.ok()) return Db(list.status());
  bind_where(*list);
  auto ids = ids_of(*list);
  if (!ids.ok()) return ids.status();
  const int id_param = params + 1;
  auto one = db->Prepare("UPDATE sessions SET " + set + " WHERE id = ?" + std::to_string(id_param) +
                         " AND (" + where + ") RETURNING id");
  if (!one.ok()) return Db(one.status());
  Updated out;
  for (const std::int64_t id : *ids) {
    auto txn = Transaction::Begin(*db);
    if (!txn.ok()) return Db(txn.status());
    if (Status s = db->SetLockWait(kRowLockWait); !s.ok()) return Db(s);
    one->Reset();
    bind_where(*one);
    bind_set(*one);
    one->Bind(id_param, id);
    auto step = one->Step();
    if (!step.ok() && step.status().code() == ErrorCode::kBusy) {
      out.busy.push_back(id);  // the transaction rolls back as it goes
      continue;
    }
    if (!step.ok()) return Db(step.status());
    const bool updated = *step == storage::Statement::StepResult::kRow;
    one->Reset();
    if (Status s = (*txn)->Commit(); !s.ok()) {
      if (s.code() == ErrorCode::kBusy) {
        out.busy.push_back(id);
        continue;
      }
      return Db(s);
    }
    if (updated) out.changed.push_back(id);
  }
  return out;
}

}  // namespace

ApiResult<LeaseStore::Taken> LeaseStore::Take(std::int64_t session_id, const std::string& owner,
                                              std::int64_t now_ms, std::int64_t expires_ms) {
  auto db = pool_.Acquire();
  auto txn = Transaction::Begin(*db);
  if (!txn.ok()) return Db(txn.status());
  if (Status s = db->SetLockWait(kTakeLockWait); !s.ok()) return Db(s);
  auto before = db->Prepare("SELECT state, owner FROM sessions WHERE id = ?1");
  if (!before.ok()) return Db(before.status());
  before->Bind(1, session_id);
  auto row = HasRow(*before);
  if (!row.ok()) return row.status();
  if (!*row) return ApiStatus::NotFound("session " + std::to_string(session_id) + " not found");
  const std::int64_t state = before->ColumnInt(0);
  const std::string previous = before->ColumnIsNull(1) ? std::string() : before->ColumnText(1);
  before->Reset();
  Taken out;
  if (state != Bound(SessionState::kActive) && state != Bound(SessionState::kInterrupted)) {
    out.ours = true;  // over: nothing runs, anyone may show it
    return out;
  }
  // The condition is checked again on the row as it is when the update runs: on PostgreSQL an
  // update waits for a transaction that holds the row (another replica taking it, or the owner's
  // writer storing frames) and then looks at the row that transaction left; for kTakeLockWait at
  // most (a stalled transaction must not stall the caller, who holds what renewals need).
  auto take = db->Prepare(
      "UPDATE sessions SET owner = ?2, lease_expires_ms = ?3 "
      "WHERE id = ?1 AND (owner IS NULL OR owner = ?2 OR lease_expires_ms < ?4) RETURNING id");
  if (!take.ok()) return Db(take.status());
  take->Bind(1, session_id).Bind(2, std::string_view(owner)).Bind(3, expires_ms).Bind(4, now_ms);
  auto taken = InsertReturning(*take);
  if (!taken.ok() && taken.status().code() == ApiCode::kUnavailable) {
    return ApiStatus::Unavailable("session " + std::to_string(session_id) +
                                  " is held by another transaction in the database (for over " +
                                  std::to_string(kTakeLockWait.count()) + " ms): try again");
  }
  if (!taken.ok()) return taken.status();
  if (!taken->has_value()) {
    auto holder = db->Prepare("SELECT owner FROM sessions WHERE id = ?1");
    if (!holder.ok()) return Db(holder.status());
    holder->Bind(1, session_id);
    auto held = HasRow(*holder);
    if (!held.ok()) return held.status();
    if (*held && !holder->ColumnIsNull(0)) out.owner = holder->ColumnText(0);
    holder->Reset();
    if (Status s = (*txn)->Commit(); !s.ok()) return Db(s);
    return out;
  }
  out.ours = true;
  out.taken_over = !previous.empty() && previous != owner && state == Bound(SessionState::kActive);
  if (out.taken_over) out.owner = previous;
  // Active, and not run here until now: no agent streams to it here yet. (Also a session that a
  // replica dropped without marking it, when it lost the database.)
  if (previous != owner && state == Bound(SessionState::kActive)) {
    auto interrupt = db->Prepare("UPDATE sessions SET state = ?2 WHERE id = ?1 AND state = ?3");
    if (!interrupt.ok()) return Db(interrupt.status());
    interrupt->Bind(1, session_id)
        .Bind(2, Bound(SessionState::kInterrupted))
        .Bind(3, Bound(SessionState::kActive));
    if (Status s = interrupt->Run(); !s.ok()) return Db(s);
  }
  if (Status s = (*txn)->Commit(); !s.ok()) return Db(s);
  return out;
}

ApiResult<std::string> LeaseStore::Holder(std::int64_t session_id, std::int64_t now_ms) {
  auto db = pool_.Acquire();
  auto st = db->Prepare(
      "SELECT owner FROM sessions WHERE id = ?1 AND owner IS NOT NULL AND lease_expires_ms >= ?2");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, session_id).Bind(2, now_ms);
  auto row = HasRow(*st);
  if (!row.ok()) return row.status();
  return *row ? st->ColumnText(0) : std::string();
}

ApiResult<std::vector<std::int64_t>> LeaseStore::Renew(const std::string& owner,
                                                       std::int64_t expires_ms) {
  auto renewed = UpdateEach(
      pool_, "lease_expires_ms = ?4", "owner = ?1 AND state IN (?2, ?3)", 4,
      [&](storage::Statement& st) {
        st.Bind(1, std::string_view(owner))
            .Bind(2, Bound(SessionState::kActive))
            .Bind(3, Bound(SessionState::kInterrupted));
      },
      [&](storage::Statement& st) { st.Bind(4, expires_ms); });
  if (!renewed.ok()) return renewed.status();
  // A busy row is still ours: whoever holds it cannot take the lease before it expires, and the
  // next round renews it.
  std::vector<std::int64_t> held = std::move(renewed->changed);
  held.insert(held.end(), renewed->busy.begin(), renewed->busy.end());
  return held;
}

ApiStatus LeaseStore::Release(std::int64_t session_id, const std::string& owner) {
  auto db = pool_.Acquire();
  auto st = db->Prepare(
      "UPDATE sessions SET owner = NULL, lease_expires_ms = 0 WHERE id = ?1 AND owner = ?2");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, session_id).Bind(2, std::string_view(owner));
  if (Status s = st->Run(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

ApiStatus LeaseStore::ReleaseAll(const std::string& owner) {
  auto released = UpdateEach(
      pool_, "owner = NULL, lease_expires_ms = 0", "owner = ?1", 1,
      [&](storage::Statement& st) { st.Bind(1, std::string_view(owner)); },
      [](storage::Statement&) {});
  return released.ok() ? ApiStatus::Ok() : released.status();
}

ApiStatus LeaseStore::InterruptUnheld(const std::string& owner, std::int64_t now_ms) {
  auto interrupted = UpdateEach(
      pool_, "state = ?3",
      owner.empty() ? "state = ?1 AND (owner IS NULL OR lease_expires_ms < ?2)"
                    : "state = ?1 AND owner = ?2",
      3,
      [&](storage::Statement& st) {
        st.Bind(1, Bound(SessionState::kActive));
        if (owner.empty()) {
          st.Bind(2, now_ms);
        } else {
          st.Bind(2, std::string_view(owner));
        }
      },
      [](storage::Statement& st) { st.Bind(3, Bound(SessionState::kInterrupted)); });
  return interrupted.ok() ? ApiStatus::Ok() : interrupted.status();
}

}  // namespace emotion::server

#include "lease_store.h"

#include <chrono>

#include "storage/pool.h"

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

ApiResult<LeaseStore::Taken> LeaseStore::Take(std::int64_t session_id, const std::string& owner,
                                              std::int64_t now_ms, std::int64_t expires_ms) {
  auto db = pool_.Acquire();
  auto txn = Transaction::Begin(*db);
  if (!txn.ok()) return Db(txn.status());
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
  // writer storing frames) and then looks at the row that transaction left.
  auto take = db->Prepare(
      "UPDATE sessions SET owner = ?2, lease_expires_ms = ?3 "
      "WHERE id = ?1 AND (owner IS NULL OR owner = ?2 OR lease_expires_ms < ?4) RETURNING id");
  if (!take.ok()) return Db(take.status());
  take->Bind(1, session_id).Bind(2, std::string_view(owner)).Bind(3, expires_ms).Bind(4, now_ms);
  auto taken = InsertReturning(*take);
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
  auto db = pool_.Acquire();
  if (pool_.engine() == storage::Engine::kSqlite) {
    // One statement: SQLite locks the whole database, never rows.
    auto st = db->Prepare(
        "UPDATE sessions SET lease_expires_ms = ?2 WHERE owner = ?1 AND state IN (?3, ?4) "
        "RETURNING id");
    if (!st.ok()) return Db(st.status());
    st->Bind(1, std::string_view(owner))
        .Bind(2, expires_ms)
        .Bind(3, Bound(SessionState::kActive))
        .Bind(4, Bound(SessionState::kInterrupted));
    return AllRows<std::int64_t>(*st, [](storage::Statement& row) -> ApiResult<std::int64_t> {
      return row.ColumnInt(0);
    });
  }
  // PostgreSQL locks rows: one statement over all of them would take their locks in an order of
  // its own, and the writer's update of the same rows (ingest_writer.cpp) in another, and the
  // two deadlock (docs/benchmarks.md found it). One row a statement, each committed alone, holds
  // one lock at a time and waits for nothing while it does.
  auto list = db->Prepare("SELECT id FROM sessions WHERE owner = ?1 AND state IN (?2, ?3)");
  if (!list.ok()) return Db(list.status());
  list->Bind(1, std::string_view(owner))
      .Bind(2, Bound(SessionState::kActive))
      .Bind(3, Bound(SessionState::kInterrupted));
  auto ids = AllRows<std::int64_t>(*list, [](storage::Statement& row) -> ApiResult<std::int64_t> {
    return row.ColumnInt(0);
  });
  if (!ids.ok()) return ids.status();
  auto renew = db->Prepare(
      "UPDATE sessions SET lease_expires_ms = ?3 WHERE id = ?1 AND owner = ?2 AND state IN (?4, ?5) "
      "RETURNING id");
  if (!renew.ok()) return Db(renew.status());
  std::vector<std::int64_t> held;
  for (const std::int64_t id : *ids) {
    renew->Reset();
    renew->Bind(1, id)
        .Bind(2, std::string_view(owner))
        .Bind(3, expires_ms)
        .Bind(4, Bound(SessionState::kActive))
        .Bind(5, Bound(SessionState::kInterrupted));
    auto still = InsertReturning(*renew);
    if (!still.ok()) return still.status();
    if (still->has_value()) held.push_back(id);
  }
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
  auto db = pool_.Acquire();
  if (pool_.engine() == storage::Engine::kSqlite) {
    auto st =
        db->Prepare("UPDATE sessions SET owner = NULL, lease_expires_ms = 0 WHERE owner = ?1");
    if (!st.ok()) return Db(st.status());
    st->Bind(1, std::string_view(owner));
    if (Status s = st->Run(); !s.ok()) return Db(s);
    return ApiStatus::Ok();
  }
  // One row a statement on PostgreSQL, as in Renew: the writer may still be storing frames of
  // these rows.
  auto list = db->Prepare("SELECT id FROM sessions WHERE owner = ?1");
  if (!list.ok()) return Db(list.status());
  list->Bind(1, std::string_view(owner));
  auto ids = AllRows<std::int64_t>(*list, [](storage::Statement& row) -> ApiResult<std::int64_t> {
    return row.ColumnInt(0);
  });
  if (!ids.ok()) return ids.status();
  auto release = db->Prepare(
      "UPDATE sessions SET owner = NULL, lease_expires_ms = 0 WHERE id = ?2 AND owner = ?1");
  if (!release.ok()) return Db(release.status());
  for (const std::int64_t id : *ids) {
    release->Reset();
    release->Bind(1, std::string_view(owner)).Bind(2, id);
    if (Status s = release->Run(); !s.ok()) return Db(s);
  }
  return ApiStatus::Ok();
}

ApiStatus LeaseStore::InterruptUnheld(const std::string& owner, std::int64_t now_ms) {
  // ?1 the active state, ?2 the time or the owner: which sessions.
  const std::string which = owner.empty()
                                ? "state = ?1 AND (owner IS NULL OR lease_expires_ms < ?2)"
                                : "state = ?1 AND owner = ?2";
  const auto bind_which = [&](storage::Statement& st) {
    st.Bind(1, Bound(SessionState::kActive));
    if (owner.empty()) {
      st.Bind(2, now_ms);
    } else {
      st.Bind(2, std::string_view(owner));
    }
  };
  auto db = pool_.Acquire();
  if (pool_.engine() == storage::Engine::kSqlite) {
    auto st = db->Prepare("UPDATE sessions SET state = ?3 WHERE " + which);
    if (!st.ok()) return Db(st.status());
    bind_which(*st);
    st->Bind(3, Bound(SessionState::kInterrupted));
    if (Status s = st->Run(); !s.ok()) return Db(s);
    return ApiStatus::Ok();
  }
  // One row a statement on PostgreSQL, as in Renew: a starting replica must not deadlock with
  // the writer of a replica that still stores frames of an expired session (the condition is
  // checked again on each row as the update finds it).
  auto list = db->Prepare("SELECT id FROM sessions WHERE " + which);
  if (!list.ok()) return Db(list.status());
  bind_which(*list);
  auto ids = AllRows<std::int64_t>(*list, [](storage::Statement& row) -> ApiResult<std::int64_t> {
    return row.ColumnInt(0);
  });
  if (!ids.ok()) return ids.status();
  auto interrupt = db->Prepare("UPDATE sessions SET state = ?3 WHERE id = ?4 AND " + which);
  if (!interrupt.ok()) return Db(interrupt.status());
  for (const std::int64_t id : *ids) {
    interrupt->Reset();
    bind_which(*interrupt);
    interrupt->Bind(3, Bound(SessionState::kInterrupted)).Bind(4, id);
    if (Status s = interrupt->Run(); !s.ok()) return Db(s);
  }
  return ApiStatus::Ok();
}

}  // namespace emotion::server

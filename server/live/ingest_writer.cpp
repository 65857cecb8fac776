#include "server/live/ingest_writer.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <optional>
#include <set>
#include <span>

#include "emotion/take_file.h"
#include "ops/log.h"
#include "server/storage/database.h"

namespace emotion::server {

using storage::Database;
using storage::Transaction;

// Compiled once per row count: a commit runs them for every session in it, and compiling SQL
// costs more than running it. A statement inserts or updates at most kRowsPerStatement rows.
struct IngestWriter::Statements {
  static constexpr std::size_t kRowsPerStatement = 64;
  std::map<std::size_t, storage::Statement> insert_chunks;
  std::map<std::size_t, storage::Statement> update_sessions;
  std::optional<storage::Statement> delete_tail;
  std::optional<storage::Statement> durable;  // DropStored
};

namespace {

// "(?1, ?2, ...), (...), ..." for `rows` rows of `columns` values, each in CAST(? AS type) where
// the type is given (PostgreSQL types the values of a VALUES list from their text otherwise).
std::string Rows(std::size_t rows, const std::vector<const char*>& types) {
  std::string out;
  int n = 0;
  for (std::size_t r = 0; r < rows; ++r) {
    out += r == 0 ? "(" : ", (";
    for (std::size_t c = 0; c < types.size(); ++c) {
      if (c != 0) out += ", ";
      const std::string p = "?" + std::to_string(++n);
      out += types[c] ? "CAST(" + p + " AS " + types[c] + ")" : p;
    }
    out += ")";
  }
  return out;
}

// The statement for `rows` rows, reset; `sql()` writes its text only the first time.
template <typename MakeSql>
Result<storage::Statement*> Cached(std::map<std::size_t, storage::Statement>& cache,
                                   storage::Database& db, std::size_t rows, MakeSql&& sql) {
  auto found = cache.find(rows);
  if (found == cache.end()) {
    auto st = db.Prepare(sql());
    if (!st.ok()) return st.status();
    found = cache.emplace(rows, std::move(*st)).first;
  }
  found->second.Reset();
  return &found->second;
}

}  // namespace

Status IngestWriter::InsertChunks(const std::vector<EncodedChunk>& chunks,
                                  const std::vector<std::int64_t>& sessions) {
  const std::size_t per = Statements::kRowsPerStatement;
  for (std::size_t begin = 0; begin < chunks.size(); begin += per) {
    const std::size_t n = std::min(per, chunks.size() - begin);
    auto st = Cached(statements_->insert_chunks, *db_, n, [n] {
      return "INSERT INTO take_chunks (session_id, first_sequence, last_sequence, frame_count, "
             "sequences, block) VALUES " +
             Rows(n, {nullptr, nullptr, nullptr, nullptr, nullptr, nullptr});
    });
    if (!st.ok()) return st.status();
    for (std::size_t i = begin; i < begin + n; ++i) {
      const EncodedChunk& c = chunks[i];
      const int p = 6 * static_cast<int>(i - begin);  // the row's first parameter, less one
      (*st)
          ->Bind(p + 1, sessions[i])
          .Bind(p + 2, static_cast<std::int64_t>(c.first_sequence))
          .Bind(p + 3, static_cast<std::int64_t>(c.last_sequence))
          .Bind(p + 4, c.frame_count)
          .BindBlob(p + 5, c.sequences)
          .BindBlob(p + 6, c.block);
    }
    if (Status s = (*st)->Run(); !s.ok()) return s;
  }
  return Status::Ok();
}

Status IngestWriter::UpdateSessions(const std::map<std::int64_t, Pending>& batch,
                                    const std::string& owner, std::set<std::int64_t>* updated) {
  const std::size_t per = Statements::kRowsPerStatement;
  const bool fenced = !owner.empty();
  std::vector<std::pair<std::int64_t, const Pending*>> rows;
  for (const auto& [id, pending] : batch) {
    if (!pending.frames.empty()) rows.emplace_back(id, &pending);
  }
  auto it = rows.begin();
  while (it != rows.end()) {
    const std::size_t n =
        std::min<std::size_t>(per, static_cast<std::size_t>(std::distance(it, rows.end())));
    // SQLite and PostgreSQL both name a VALUES list's columns column1, column2, ... With leases
    // only the rows that name this replica as owner change (lease_store.h): on PostgreSQL a
    // replica taking a session over waits for this transaction, and then sees the frames.
    // And only where the frames come after what is stored: a session loaded again while a
    // commit of its frames was being retried gets those frames once more from its agent, and
    // they must not be stored twice (the session is then dropped, as a lost one, and resumes).
    auto st = Cached(statements_->update_sessions, *db_, 2 * n + (fenced ? 1 : 0), [n, fenced] {
      return "UPDATE sessions SET durable_sequence = v.column2, "
             "frame_count = sessions.frame_count + v.column3, last_time_s = v.column4, "
             "milestones_completed = v.column5 FROM (VALUES " +
             Rows(n, {"BIGINT", "BIGINT", "BIGINT", "DOUBLE PRECISION", "BIGINT", "BIGINT"}) +
             ") AS v WHERE sessions.id = v.column1 AND sessions.durable_sequence < v.column6" +
             (fenced ? " AND sessions.owner = ?" + std::to_string(6 * n + 1) : std::string()) +
             " RETURNING id";
    });
    if (!st.ok()) return st.status();
    for (std::size_t i = 0; i < n; ++i, ++it) {
      const Pending& pending = *it->second;
      const int p = 6 * static_cast<int>(i);
      (*st)
          ->Bind(p + 1, it->first)
          .Bind(p + 2, static_cast<std::int64_t>(pending.sequences.back()))
          .Bind(p + 3, static_cast<std::int64_t>(pending.frames.size()))
          .Bind(p + 4, pending.frames.back().time_s)
          .Bind(p + 5, static_cast<std::int64_t>(pending.milestones_completed))
          .Bind(p + 6, static_cast<std::int64_t>(pending.sequences.front()));
    }
    if (fenced) (*st)->Bind(static_cast<int>(6 * n + 1), std::string_view(owner));
    for (;;) {
      auto row = (*st)->Step();
      if (!row.ok()) return row.status();
      if (*row != storage::Statement::StepResult::kRow) break;
      updated->insert((*st)->ColumnInt(0));
    }
  }
  return Status::Ok();
}

std::size_t IngestWriter::TruncateFrom(Pending& p, std::uint64_t sequence) {
  const auto from = std::lower_bound(p.sequences.begin(), p.sequences.end(), sequence);
  const auto kept = static_cast<std::size_t>(from - p.sequences.begin());
  const std::size_t removed = p.sequences.size() - kept;
  p.sequences.resize(kept);
  p.frames.resize(kept);
  return removed;
}

ApiResult<std::unique_ptr<IngestWriter>> IngestWriter::Start(const Options& options,
                                                             DurableCallback on_durable) {
  auto db = Database::Open(options.path, options.database);
  if (!db.ok()) return ApiStatus::Internal(db.status().message());
  std::unique_ptr<IngestWriter> writer(
      new IngestWriter(std::move(*db), options, std::move(on_durable)));
  writer->statements_ = std::make_unique<Statements>();
  writer->thread_ = std::thread([w = writer.get()] { w->Run(); });
  return writer;
}

IngestWriter::IngestWriter(std::unique_ptr<Database> db, Options options, DurableCallback cb)
    : db_(std::move(db)), options_(std::move(options)), on_durable_(std::move(cb)) {}

IngestWriter::~IngestWriter() { Stop(); }

void IngestWriter::Append(std::int64_t session_id, std::uint64_t load, std::uint64_t sequence,
                          const Frame& frame, std::uint32_t milestones_completed) {
  MutexLock lock(mu_);
  if (auto it = given_up_.find(session_id); it != given_up_.end()) {
    if (load <= it->second) return;  // on its way out of the hub, unacked
    given_up_.erase(it);
  }
  Pending& p = pending_[session_id];
  // A session's frames come in increasing sequences, except when it was loaded again (dropped,
  // then resumed) while some of its frames still waited here: those are sent once more, and the
  // new ones replace them.
  if (!p.sequences.empty() && sequence <= p.sequences.back()) {
    unstored_.fetch_sub(TruncateFrom(p, sequence), std::memory_order_relaxed);
  }
  p.sequences.push_back(sequence);
  p.frames.push_back(frame);
  p.milestones_completed = milestones_completed;
  p.load = std::max(p.load, load);
  ++appended_;
  unstored_.fetch_add(1, std::memory_order_relaxed);
  // Only the first frame of a batch wakes the writer; the rest wait for the commit it makes.
  if (appended_ == batch_start_ + 1) wake_.NotifyOne();
}

ApiStatus IngestWriter::Flush() {
  MutexLock lock(mu_);
  const std::uint64_t target = appended_;
  committed_.Wait(lock, [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return committed_through_ >= target || (stopping_ && failed_) ||
           (!thread_.joinable() && stopping_) || (stop_waiting_on_failure_ && last_commit_failed_);
  });
  if (committed_through_ >= target) return ApiStatus::Ok();
  return ApiStatus::Internal("frames could not be stored (see the server's log)");
}

void IngestWriter::StopWaitingOnFailure() {
  MutexLock lock(mu_);
  stop_waiting_on_failure_ = true;
  committed_.NotifyAll();
}

void IngestWriter::Lead(std::string owner) {
  MutexLock lock(mu_);
  owner_ = std::move(owner);
}

void IngestWriter::Stop() {
  {
    MutexLock lock(mu_);
    stopping_ = true;
    wake_.NotifyOne();
  }
  if (thread_.joinable()) thread_.join();
  MutexLock lock(mu_);
  committed_.NotifyAll();
}

std::uint64_t IngestWriter::commits() const {
  MutexLock lock(mu_);
  return commits_;
}

bool IngestWriter::Full() const {
  return unstored_.load(std::memory_order_relaxed) >= options_.max_unstored_frames;
}

std::uint64_t IngestWriter::failed_commits() const {
  MutexLock lock(mu_);
  return failed_commits_;
}

std::uint64_t IngestWriter::frames_committed() const {
  MutexLock lock(mu_);
  return frames_committed_;
}

void IngestWriter::Run() {
  // Durability is not in a hurry (the agents keep what is unacked); the frames on their way to
  // watchers are: a commit's burst of work must not take their processor time
  // (docs/benchmarks.md, "Server"). Nice applies per thread on Linux.
  (void)setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 10);
  auto last_commit = std::chrono::steady_clock::now() - options_.min_interval;
  MutexLock lock(mu_);
  for (;;) {
    wake_.Wait(lock,
               [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopping_ || !pending_.empty(); });
    if (pending_.empty() && stopping_) return;
    // Let frames of other sessions join this commit, unless we are draining for a stop.
    if (!stopping_) {
      const auto next = last_commit + options_.min_interval;
      wake_.WaitUntil(lock, next, [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopping_; });
    }
    std::map<std::int64_t, Pending> batch;
    batch.swap(pending_);
    std::uint64_t through = appended_;
    batch_start_ = appended_;
    std::size_t frames = 0;
    for (const auto& [id, p] : batch) frames += p.frames.size();
    const std::string owner = owner_;
    lock.Unlock();
    last_commit = std::chrono::steady_clock::now();
    std::vector<std::pair<std::int64_t, std::uint64_t>> lost;
    std::size_t lost_frames = 0;
    ApiStatus s = Commit(batch, owner, &lost, &lost_frames);
    if (options_.metrics)
      options_.metrics->Commit(std::chrono::steady_clock::now() - last_commit, s.ok());
    if (!lost.empty()) {
      // Whether or not the commit went through, those frames are no longer this writer's.
      unstored_.fetch_sub(lost_frames, std::memory_order_relaxed);
      frames -= lost_frames;
      lock.Lock();
      GiveUp(lost);
      if (pending_.empty()) {
        // What came since was all given up: this commit covers every frame appended, and the
        // next one appended wakes the writer.
        through = appended_;
        batch_start_ = appended_;
      }
      lock.Unlock();
      // Without mu_: the hub's drop takes the session's lock, under which frames are appended.
      for (const auto& [id, load] : lost) {
        if (options_.on_lost_lease) options_.on_lost_lease(id);
      }
    }
    lock.Lock();
    if (!s.ok()) {
      ++failed_commits_;
      const bool first_failure = !last_commit_failed_;
      last_commit_failed_ = true;
      committed_.NotifyAll();  // a Flush that no longer waits on failure returns
      // Retried ten times a second: said when it starts, then once a minute, not every time.
      const auto now = std::chrono::steady_clock::now();
      if (first_failure || now - last_failure_said_ >= std::chrono::minutes(1)) {
        ops::Log(
            ops::Severity::kError, "store_failed",
            "storing frames failed" +
                (first_failure ? std::string()
                               : " again, " + std::to_string(failed_commits_) + " tries so far") +
                ": " + s.message() + " (frames wait, unacked; retrying)",
            {{"tries", std::to_string(failed_commits_)}, {"frames", std::to_string(frames)}});
        last_failure_said_ = now;
      }
      // Put the frames back in front of newer ones and try again shortly; none was acked.
      for (auto& [id, p] : pending_) {
        Pending& older = batch[id];
        // Sent again meanwhile (the session was loaded anew): the newer frames replace them.
        unstored_.fetch_sub(TruncateFrom(older, p.sequences.front()), std::memory_order_relaxed);
        older.sequences.insert(older.sequences.end(), p.sequences.begin(), p.sequences.end());
        older.frames.insert(older.frames.end(), p.frames.begin(), p.frames.end());
        older.milestones_completed = p.milestones_completed;
        older.load = std::max(older.load, p.load);
      }
      pending_.swap(batch);
      batch_start_ = committed_through_;
      if (stopping_) {
        failed_ = true;
        committed_.NotifyAll();
        return;
      }
      wake_.WaitFor(lock, std::chrono::milliseconds(100),
                    [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopping_; });
      continue;
    }
    committed_through_ = through;
    frames += dropped_before_;  // stored by a commit that seemed to fail
    dropped_before_ = 0;
    unstored_.fetch_sub(frames, std::memory_order_relaxed);
    if (last_commit_failed_) {
      ops::Log(ops::Severity::kNotice, "store_recovered", "storing frames works again",
               {{"tries", std::to_string(failed_commits_)}});
    }
    last_commit_failed_ = false;
    ++commits_;
    frames_committed_ += frames;
    if (options_.metrics) options_.metrics->FramesStored(frames);
    committed_.NotifyAll();
    lock.Unlock();
    for (const auto& [id, p] : batch) {
      on_durable_(id, p.sequences.empty() ? p.stored_through : p.sequences.back());
    }
    lock.Lock();
  }
}

void IngestWriter::GiveUp(const std::vector<std::pair<std::int64_t, std::uint64_t>>& lost) {
  for (const auto& [id, load] : lost) {
    std::uint64_t& given_up = given_up_[id];
    given_up = std::max(given_up, load);
    // Appended while the commit ran, after the frames it left out: stored, they would follow a
    // gap. The hub drops the session; its agent sends them again when it is loaded anew.
    if (auto it = pending_.find(id); it != pending_.end() && it->second.load <= given_up) {
      unstored_.fetch_sub(it->second.frames.size(), std::memory_order_relaxed);
      pending_.erase(it);
    }
  }
}

ApiStatus IngestWriter::Commit(std::map<std::int64_t, Pending>& batch, const std::string& owner,
                               std::vector<std::pair<std::int64_t, std::uint64_t>>* lost,
                               std::size_t* lost_frames) {
  auto txn = Transaction::Begin(*db_);
  if (!txn.ok()) return txn.status();
  std::size_t dropped = 0;
  Status failed = check_stored_ ? DropStored(batch, &dropped) : Status::Ok();
  // The tails grow as the commit is built. A statement or the commit that fails rolls the
  // transaction back, and the tails must go back with it: kept, the retry of the same frames
  // would append them twice, and the next compaction would store a chunk that cannot be read.
  std::vector<std::pair<std::int64_t, std::size_t>> before;  // session, its tail's length
  std::vector<std::int64_t> compacted;
  // Every session's progress and every session's new frames as small rows: one statement each
  // for the whole commit (a round trip apiece on PostgreSQL), then the tails long enough
  // rewritten as one row. The progress first: with leases it says which sessions are still this
  // replica's, and the frames of the others are not stored here (their agents send them again
  // to the new owner, as nothing of them was acked).
  std::set<std::int64_t> updated;
  if (failed.ok()) failed = UpdateSessions(batch, owner, &updated);
  if (failed.ok()) {
    for (auto it = batch.begin(); it != batch.end();) {
      if (it->second.frames.empty() || updated.contains(it->first)) {
        ++it;
        continue;
      }
      lost->emplace_back(it->first, it->second.load);
      *lost_frames += it->second.frames.size();
      tails_.erase(it->first);
      it = batch.erase(it);
    }
    std::vector<EncodedChunk> chunks;
    std::vector<std::int64_t> owners;
    for (const auto& [session_id, p] : batch) {
      if (p.frames.empty()) continue;  // all stored already (DropStored)
      const auto it = tails_.find(session_id);
      before.emplace_back(session_id, it == tails_.end() ? 0 : it->second.frames.size());
      EncodeChunks(p.sequences, p.frames, &chunks);
      owners.resize(chunks.size(), session_id);
      GrowTail(session_id, p);
    }
    failed = InsertChunks(chunks, owners);
  }
  if (failed.ok()) failed = CompactTails(batch, &compacted);
  if (failed.ok()) failed = (*txn)->Commit();
  if (failed.ok() && options_.lose_commit_answer && options_.lose_commit_answer()) {
    failed = Status::Io("the answer to COMMIT was lost (a test's fault)");
  }
  check_stored_ = !failed.ok();
  if (!failed.ok()) {
    dropped_before_ += dropped;  // stored, and no longer in any batch: counted at the next success
    for (const auto& [id, length] : before) {
      if (length == 0) {
        tails_.erase(id);
        continue;
      }
      Tail& tail = tails_[id];
      tail.sequences.resize(length);
      tail.frames.resize(length);
    }
    return failed;
  }
  for (std::int64_t id : compacted) tails_.erase(id);
  // A session with nothing in this commit has stopped streaming, for now or for good: its small
  // chunks stay as they are, and a new tail starts if it comes back. So tails_ holds only the
  // sessions that stream.
  std::erase_if(tails_, [&](const auto& entry) { return !batch.contains(entry.first); });
  return ApiStatus::Ok();
}

void IngestWriter::GrowTail(std::int64_t session_id, const Pending& p) {
  Tail& tail = tails_[session_id];
  if (tail.sequences.empty()) {
    tail.first_sequence = p.sequences.front();
    // Filled a commit at a time up to kCompactFrames and a commit's worth beyond: grown once.
    tail.sequences.reserve(kCompactFrames + p.sequences.size());
    tail.frames.reserve(kCompactFrames + p.frames.size());
  }
  tail.sequences.insert(tail.sequences.end(), p.sequences.begin(), p.sequences.end());
  tail.frames.insert(tail.frames.end(), p.frames.begin(), p.frames.end());
}

Status IngestWriter::DropStored(std::map<std::int64_t, Pending>& batch, std::size_t* dropped) {
  if (!statements_->durable) {
    auto st = db_->Prepare("SELECT durable_sequence FROM sessions WHERE id = ?1");
    if (!st.ok()) return st.status();
    statements_->durable.emplace(std::move(*st));
  }
  storage::Statement& st = *statements_->durable;
  for (auto& [session_id, p] : batch) {
    st.Reset();
    st.Bind(1, session_id);
    auto row = st.Step();
    if (!row.ok()) return row.status();
    if (*row != storage::Statement::StepResult::kRow) continue;  // the session is gone
    const auto durable = static_cast<std::uint64_t>(st.ColumnInt(0));
    std::size_t stored = 0;
    while (stored < p.sequences.size() && p.sequences[stored] <= durable) ++stored;
    if (stored == 0) continue;
    p.sequences.erase(p.sequences.begin(), p.sequences.begin() + static_cast<long>(stored));
    p.frames.erase(p.frames.begin(), p.frames.begin() + static_cast<long>(stored));
    p.stored_through = durable;
    *dropped += stored;
    // Its small chunks stay as the commit left them; a new tail starts with what follows.
    tails_.erase(session_id);
  }
  st.Reset();
  return Status::Ok();
}

Status IngestWriter::CompactTails(const std::map<std::int64_t, Pending>& batch,
                                  std::vector<std::int64_t>* compacted) {
  std::vector<EncodedChunk> chunks;
  std::vector<std::int64_t> owners;
  for (const auto& [session_id, p] : batch) {
    if (p.frames.empty()) continue;
    const Tail& tail = tails_[session_id];
    if (tail.frames.size() < kCompactFrames) continue;
    if (!statements_->delete_tail) {
      auto del =
          db_->Prepare("DELETE FROM take_chunks WHERE session_id = ?1 AND first_sequence >= ?2");
      if (!del.ok()) return del.status();
      statements_->delete_tail.emplace(std::move(*del));
    }
    storage::Statement& del = *statements_->delete_tail;
    del.Reset();
    del.Bind(1, session_id).Bind(2, static_cast<std::int64_t>(tail.first_sequence));
    if (Status s = del.Run(); !s.ok()) return s;
    EncodeChunks(tail.sequences, tail.frames, &chunks);
    owners.resize(chunks.size(), session_id);
    compacted->push_back(session_id);
  }
  return InsertChunks(chunks, owners);
}

}  // namespace emotion::server

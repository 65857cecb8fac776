#include "ingest_writer.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <span>

#include "emotion/take_file.h"
#include "storage/database.h"

namespace emotion::server {

using storage::Database;
using storage::Transaction;

namespace {

std::string PackSequences(const std::vector<std::uint64_t>& sequences) {
  std::string out(sequences.size() * 8, '\0');
  for (std::size_t i = 0; i < sequences.size(); ++i) {
    for (int b = 0; b < 8; ++b) {
      out[i * 8 + static_cast<std::size_t>(b)] = static_cast<char>((sequences[i] >> (8 * b)) & 0xff);
    }
  }
  return out;
}

// One chunk row per at most kChunkFrames frames.
constexpr std::size_t kChunkFrames = 1000;

}  // namespace

// Compiled once: a commit runs them for every session in it, and compiling SQL costs more than
// running these.
struct IngestWriter::Statements {
  storage::Statement insert_chunk;
  storage::Statement update_session;
  storage::Statement delete_tail;
};

namespace {

Status InsertChunk(storage::Statement& st, std::int64_t session_id,
                   const std::vector<std::uint64_t>& seqs, const std::vector<Frame>& frames) {
  for (std::size_t begin = 0; begin < frames.size(); begin += kChunkFrames) {
    const std::size_t end = std::min(frames.size(), begin + kChunkFrames);
    const std::vector<std::uint64_t> part(seqs.begin() + static_cast<long>(begin),
                                          seqs.begin() + static_cast<long>(end));
    st.Reset();
    st.Bind(1, session_id)
        .Bind(2, static_cast<std::int64_t>(part.front()))
        .Bind(3, static_cast<std::int64_t>(part.back()))
        .Bind(4, static_cast<std::int64_t>(part.size()))
        .BindBlob(5, PackSequences(part))
        .BindBlob(6, EncodeFrameBlock(std::span<const Frame>(frames).subspan(begin, end - begin)));
    if (Status s = st.Run(); !s.ok()) return s;
  }
  return Status::Ok();
}

}  // namespace

ApiResult<std::unique_ptr<IngestWriter>> IngestWriter::Start(const Options& options,
                                                             DurableCallback on_durable) {
  Database::Options db_options;
  db_options.synchronous_full = options.synchronous_full;
  db_options.max_bytes = options.max_db_bytes;
  auto db = Database::Open(options.path, db_options);
  if (!db.ok()) return ApiStatus::Internal(db.status().message());
  auto insert = (*db)->Prepare(
      "INSERT INTO take_chunks (session_id, first_sequence, last_sequence, frame_count, "
      "sequences, block) VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
  if (!insert.ok()) return ApiStatus::Internal(insert.status().message());
  auto update = (*db)->Prepare(
      "UPDATE sessions SET durable_sequence = ?2, frame_count = frame_count + ?3, "
      "last_time_s = ?4, milestones_completed = ?5 WHERE id = ?1");
  if (!update.ok()) return ApiStatus::Internal(update.status().message());
  auto del = (*db)->Prepare(
      "DELETE FROM take_chunks WHERE session_id = ?1 AND first_sequence >= ?2");
  if (!del.ok()) return ApiStatus::Internal(del.status().message());
  auto statements = std::make_unique<Statements>(
      Statements{std::move(*insert), std::move(*update), std::move(*del)});
  std::unique_ptr<IngestWriter> writer(
      new IngestWriter(std::move(*db), options, std::move(on_durable)));
  writer->statements_ = std::move(statements);
  writer->thread_ = std::thread([w = writer.get()] { w->Run(); });
  return writer;
}

IngestWriter::IngestWriter(std::unique_ptr<Database> db, Options options, DurableCallback cb)
    : db_(std::move(db)), options_(std::move(options)), on_durable_(std::move(cb)) {}

IngestWriter::~IngestWriter() { Stop(); }

void IngestWriter::Append(std::int64_t session_id, std::uint64_t sequence, const Frame& frame,
                          std::uint32_t milestones_completed) {
  MutexLock lock(mu_);
  Pending& p = pending_[session_id];
  p.sequences.push_back(sequence);
  p.frames.push_back(frame);
  p.milestones_completed = milestones_completed;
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
    wake_.Wait(lock, [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
      return stopping_ || !pending_.empty();
    });
    if (pending_.empty() && stopping_) return;
    // Let frames of other sessions join this commit, unless we are draining for a stop.
    if (!stopping_) {
      const auto next = last_commit + options_.min_interval;
      wake_.WaitUntil(lock, next, [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopping_; });
    }
    std::map<std::int64_t, Pending> batch;
    batch.swap(pending_);
    const std::uint64_t through = appended_;
    batch_start_ = appended_;
    std::size_t frames = 0;
    for (const auto& [id, p] : batch) frames += p.frames.size();
    lock.Unlock();
    last_commit = std::chrono::steady_clock::now();
    ApiStatus s = Commit(batch);
    lock.Lock();
    if (!s.ok()) {
      ++failed_commits_;
      const bool first_failure = !last_commit_failed_;
      last_commit_failed_ = true;
      committed_.NotifyAll();  // a Flush that no longer waits on failure returns
      // Retried ten times a second: said when it starts, then once a minute, not every time.
      const auto now = std::chrono::steady_clock::now();
      if (first_failure || now - last_failure_said_ >= std::chrono::minutes(1)) {
        std::fprintf(stderr, "emotion-server: storing frames failed%s: %s (frames wait, unacked; retrying)\n",
                     first_failure ? "" : (" again, " + std::to_string(failed_commits_) + " tries so far").c_str(),
                     s.message().c_str());
        last_failure_said_ = now;
      }
      // Put the frames back in front of newer ones and try again shortly; none was acked.
      for (auto& [id, p] : pending_) {
        Pending& older = batch[id];
        older.sequences.insert(older.sequences.end(), p.sequences.begin(), p.sequences.end());
        older.frames.insert(older.frames.end(), p.frames.begin(), p.frames.end());
        older.milestones_completed = p.milestones_completed;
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
    unstored_.fetch_sub(frames, std::memory_order_relaxed);
    if (last_commit_failed_) std::fprintf(stderr, "emotion-server: storing frames works again\n");
    last_commit_failed_ = false;
    ++commits_;
    frames_committed_ += frames;
    committed_.NotifyAll();
    lock.Unlock();
    for (const auto& [id, p] : batch) on_durable_(id, p.sequences.back());
    lock.Lock();
  }
}

ApiStatus IngestWriter::Commit(std::map<std::int64_t, Pending>& batch) {
  auto txn = Transaction::Begin(*db_);
  if (!txn.ok()) return txn.status();
  // The tails grow as the statements run. A statement or the commit that fails rolls the
  // transaction back, and the tails must go back with it: kept, the retry of the same frames
  // would append them twice, and the next compaction would store a chunk that cannot be read.
  std::vector<std::pair<std::int64_t, std::size_t>> before;  // session, its tail's length
  std::vector<std::int64_t> compacted;
  Status failed = Status::Ok();
  for (const auto& [session_id, p] : batch) {
    const auto it = tails_.find(session_id);
    before.emplace_back(session_id, it == tails_.end() ? 0 : it->second.frames.size());
    failed = StoreSession(session_id, p, &compacted);
    if (!failed.ok()) break;
  }
  if (failed.ok()) failed = (*txn)->Commit();
  if (!failed.ok()) {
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

Status IngestWriter::StoreSession(std::int64_t session_id, const Pending& p,
                                  std::vector<std::int64_t>* compacted) {
  Statements& st = *statements_;
  if (Status s = InsertChunk(st.insert_chunk, session_id, p.sequences, p.frames); !s.ok()) {
    return s;
  }
  storage::Statement& update = st.update_session;
  update.Reset();
  update.Bind(1, session_id)
      .Bind(2, static_cast<std::int64_t>(p.sequences.back()))
      .Bind(3, static_cast<std::int64_t>(p.frames.size()))
      .Bind(4, p.frames.back().time_s)
      .Bind(5, static_cast<std::int64_t>(p.milestones_completed));
  if (Status s = update.Run(); !s.ok()) return s;

  Tail& tail = tails_[session_id];
  if (tail.sequences.empty()) {
    tail.first_sequence = p.sequences.front();
    // Filled a commit at a time up to kCompactFrames and a commit's worth beyond: grown once.
    tail.sequences.reserve(kCompactFrames + p.sequences.size());
    tail.frames.reserve(kCompactFrames + p.frames.size());
  }
  tail.sequences.insert(tail.sequences.end(), p.sequences.begin(), p.sequences.end());
  tail.frames.insert(tail.frames.end(), p.frames.begin(), p.frames.end());
  if (tail.frames.size() < kCompactFrames) return Status::Ok();
  storage::Statement& del = st.delete_tail;
  del.Reset();
  del.Bind(1, session_id).Bind(2, static_cast<std::int64_t>(tail.first_sequence));
  if (Status s = del.Run(); !s.ok()) return s;
  if (Status s = InsertChunk(st.insert_chunk, session_id, tail.sequences, tail.frames); !s.ok()) {
    return s;
  }
  compacted->push_back(session_id);
  return Status::Ok();
}

}  // namespace emotion::server

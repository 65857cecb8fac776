#include "capture-agent/upload/spool.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace emotion::agent {
namespace {

constexpr std::size_t kBacklogChunk = 10000;
constexpr const char* kStateMagic = "emotion-agent spool 1";

std::string StatePath(const std::string& path) { return path + ".state"; }

}  // namespace

Result<SpoolState> ReadSpoolState(const std::string& path) {
  std::ifstream f(path);
  if (!f) return SpoolState{};
  std::string magic;
  std::getline(f, magic);
  if (magic != kStateMagic)
    return Status::Corrupt(path + ": not a spool state file (first line '" + magic.substr(0, 40) +
                           "')");
  SpoolState s;
  std::string key;
  long long value;
  int seen = 0;
  while (f >> key >> value) {
    if (value < 0) return Status::Corrupt(path + ": " + key + " is negative");
    if (key == "session")
      s.session_id = value, seen |= 1;
    else if (key == "offset")
      s.offset = static_cast<std::uint64_t>(value), seen |= 2;
    else if (key == "acked")
      s.acked = static_cast<std::uint64_t>(value), seen |= 4;
    else if (key == "skipped" && s.skipped.size() < Spool::kMaxSkipped)
      s.skipped.insert(static_cast<std::uint64_t>(value));
    else if (key == "skipped")
      return Status::Corrupt(path + ": more than " + std::to_string(Spool::kMaxSkipped) +
                             " skipped frames");
    else
      return Status::Corrupt(path + ": unknown key '" + key.substr(0, 40) + "'");
  }
  if (seen != 7) return Status::Corrupt(path + ": session, offset and acked must all be present");
  return s;
}

Spool::Spool(std::string path, TakeInfo info) : path_(std::move(path)), info_(std::move(info)) {}

Spool::~Spool() {
  MutexLock lock(mu_);
  if (writer_) (void)writer_->Close();
  (void)SaveStateLocked();
}

Result<std::unique_ptr<Spool>> Spool::Open(const std::string& path, const TakeInfo& info,
                                           std::string* notice) {
  std::unique_ptr<Spool> spool(new Spool(path, info));
  Result<SpoolState> state = ReadSpoolState(StatePath(path));
  if (!state.ok()) return state.status();
  MutexLock lock(spool->mu_);
  spool->state_ = *state;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    if (Status s = spool->StartFreshLocked(); !s.ok()) return s;
    // A state without its file: keep the session, so that Attach continues numbering after
    // what the server has instead of sending sequences it already stored.
    spool->state_.session_id = state->session_id;
    if (Status s = spool->SaveStateLocked(); !s.ok()) return s;
    return spool;
  }
  TakeReadReport report;
  Result<std::unique_ptr<TakeWriter>> writer = TakeWriter::OpenForAppend(path, &report);
  if (!writer.ok()) return writer.status().WithContext("spool");
  spool->writer_ = std::move(*writer);
  spool->frames_in_file_ = spool->writer_->frames_written();
  spool->last_time_s_ = spool->writer_->last_time_s();
  std::set<std::uint64_t>& skipped = spool->state_.skipped;
  skipped.erase(skipped.upper_bound(spool->state_.offset + spool->frames_in_file_), skipped.end());
  if (notice && report.truncated()) {
    *notice = "spool " + path + ": the last " + std::to_string(report.truncated_bytes) +
              " bytes were a torn block from a crash and were cut off";
  }
  if (Status s = spool->ReloadFromFileLocked(spool->state_.acked); !s.ok()) return s;
  return spool;
}

Status Spool::StartFreshLocked() {
  Result<std::unique_ptr<TakeWriter>> writer = TakeWriter::Create(path_, info_);
  if (!writer.ok()) return writer.status().WithContext("spool");
  writer_ = std::move(*writer);
  frames_in_file_ = 0;
  last_time_s_ = 0;
  pending_.clear();
  state_ = SpoolState{};
  return SaveStateLocked();
}

Status Spool::WriteState(const std::string& path, const SpoolState& state) {
  const std::string tmp = StatePath(path) + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    f << kStateMagic << "\nsession " << state.session_id << "\noffset " << state.offset
      << "\nacked " << state.acked << "\n";
    for (std::uint64_t seq : state.skipped) f << "skipped " << seq << "\n";
    if (!f.flush()) return Status::Io("cannot write " + tmp);
  }
  if (std::rename(tmp.c_str(), StatePath(path).c_str()) != 0)
    return Status::Io("cannot replace " + StatePath(path));
  return Status::Ok();
}

Status Spool::SaveStateLocked() {
  MutexLock file_lock(state_file_mu_);
  last_state_save_ = std::chrono::steady_clock::now();
  return WriteState(path_, state_);
}

// Loads frames with sequence in (after, after + kBacklogChunk] from the file into pending_ when
// pending_ does not already start there.
Status Spool::ReloadFromFileLocked(std::uint64_t after) {
  const std::uint64_t last = state_.offset + frames_in_file_;
  if (after >= last) {
    pending_.clear();
    return Status::Ok();
  }
  if (!pending_.empty() && pending_.front().sequence <= after + 1) return Status::Ok();
  Result<Take> take = ReadTakeFile(path_);
  if (!take.ok()) return take.status().WithContext("spool");
  std::deque<SequencedFrame> loaded;
  const std::uint64_t first =
      std::max(after, state_.offset);  // sequences at or below offset are not in the file
  const std::uint64_t upto = std::min<std::uint64_t>(
      last, first + std::max<std::size_t>(kBacklogChunk, pending_.size() + kBacklogChunk));
  for (std::uint64_t seq = first + 1; seq <= upto && seq - state_.offset - 1 < take->frames.size();
       ++seq) {
    loaded.push_back({seq, take->frames[seq - state_.offset - 1]});
  }
  // Keep the newer in-memory frames when they continue the loaded ones.
  if (!pending_.empty() && !loaded.empty() &&
      pending_.front().sequence <= loaded.back().sequence + 1) {
    while (!pending_.empty() && pending_.front().sequence <= loaded.back().sequence)
      pending_.pop_front();
    loaded.insert(loaded.end(), pending_.begin(), pending_.end());
  }
  pending_ = std::move(loaded);
  return Status::Ok();
}

Result<std::uint64_t> Spool::Append(const Frame& frame) {
  std::uint64_t seq;
  {
    MutexLock lock(mu_);
    if (Status s = writer_->Append(frame); !s.ok()) return s.WithContext("spool");
    if (Status s = writer_->Flush(); !s.ok()) return s.WithContext("spool " + path_);
    ++frames_in_file_;
    last_time_s_ = frame.time_s;
    seq = state_.offset + frames_in_file_;
    // pending_ is a contiguous run; when it was cut short it is refilled from the file on demand.
    if (pending_.empty() ? seq == state_.acked + 1 : pending_.back().sequence + 1 == seq) {
      pending_.push_back({seq, frame});
      if (pending_.size() > kMaxInMemory) pending_.pop_front();
    }
  }
  cv_.NotifyAll();
  return seq;
}

std::vector<SequencedFrame> Spool::After(std::uint64_t after, std::size_t max) {
  MutexLock lock(mu_);
  std::vector<SequencedFrame> out;
  if (pending_.empty() || pending_.front().sequence > after + 1) {
    if (!ReloadFromFileLocked(after).ok()) return out;
  }
  if (pending_.empty() || pending_.front().sequence > after + 1) return out;
  const std::size_t start = static_cast<std::size_t>(after + 1 - pending_.front().sequence);
  for (std::size_t i = start; i < pending_.size() && out.size() < max; ++i) {
    if (!state_.skipped.count(pending_[i].sequence)) out.push_back(pending_[i]);
  }
  return out;
}

bool Spool::WaitForFrameAfter(std::uint64_t after, std::chrono::steady_clock::time_point deadline) {
  MutexLock lock(mu_);
  return cv_.WaitUntil(lock, deadline, [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return state_.offset + frames_in_file_ > after;
  });
}

void Spool::WakeWaiters() { cv_.NotifyAll(); }

Status Spool::Acknowledge(std::uint64_t durable) {
  SpoolState snapshot;
  {
    MutexLock lock(mu_);
    if (durable <= state_.acked) return Status::Ok();
    SetAckedLocked(durable);
    const auto now = std::chrono::steady_clock::now();
    if (now - last_state_save_ < kStateSaveInterval &&
        state_.acked < state_.offset + frames_in_file_) {
      return Status::Ok();  // saved soon by a later ack; the last ack of a drain is always saved
    }
    last_state_save_ = now;
    snapshot = state_;
  }
  MutexLock file_lock(state_file_mu_);
  return WriteState(path_, snapshot);
}

Status Spool::Attach(std::int64_t session_id, std::uint64_t durable, std::string* notice) {
  MutexLock lock(mu_);
  if (state_.session_id != 0 && state_.session_id != session_id) {
    const std::uint64_t last = state_.offset + frames_in_file_;
    const std::string aside = path_ + "." + std::to_string(state_.session_id);
    if (writer_) (void)writer_->Close();
    writer_.reset();
    std::error_code ec;
    std::filesystem::rename(path_, aside, ec);
    if (ec) return Status::Io("cannot move the old spool aside to " + aside + ": " + ec.message());
    std::filesystem::rename(StatePath(path_), StatePath(aside), ec);
    if (notice) {
      *notice = "spool of session " + std::to_string(state_.session_id) + " moved to " + aside +
                (last > state_.acked
                     ? " with " + std::to_string(last - state_.acked) + " frames never uploaded"
                     : "") +
                "; recording for session " + std::to_string(session_id);
    }
    const double keep_time = last_time_s_;
    if (Status s = StartFreshLocked(); !s.ok()) return s;
    last_time_s_ = keep_time;  // sensor time stays monotonic across the agent's run
  }
  state_.session_id = session_id;
  const std::uint64_t last = state_.offset + frames_in_file_;
  if (durable > last) {
    // The server has frames this file lacks: continue numbering after them.
    if (notice)
      *notice += (notice->empty() ? "" : "; ") + std::string("the server already has ") +
                 std::to_string(durable - last) +
                 " frames more than the spool; numbering continues after them";
    state_.offset += durable - last;
    state_.skipped.clear();  // they were numbered before the server's frames
    pending_.clear();
  }
  // May go down if the server lost frames: they are sent again from the file.
  SetAckedLocked(durable);
  return SaveStateLocked();
}

// Sets the ack to the server's `durable` (capped at what was recorded) and on over the skipped
// frames right after it, which the server will never have; forgets what is acknowledged. Skipped
// frames are forgotten only once the server's own durable sequence passes them: a reconnect may
// report a durable sequence below them again.
void Spool::SetAckedLocked(std::uint64_t durable) {
  const std::uint64_t last = state_.offset + frames_in_file_;
  state_.acked = std::min(durable, last);
  state_.skipped.erase(state_.skipped.begin(), state_.skipped.upper_bound(state_.acked));
  while (state_.skipped.count(state_.acked + 1) && state_.acked < last) ++state_.acked;
  while (!pending_.empty() && pending_.front().sequence <= state_.acked) pending_.pop_front();
}

Status Spool::Skip(std::uint64_t sequence) {
  MutexLock lock(mu_);
  const std::uint64_t last = state_.offset + frames_in_file_;
  if (sequence <= state_.acked || sequence > last) {
    return Status::InvalidArgument(
        "frame " + std::to_string(sequence) + " is not waiting for upload (acknowledged up to " +
        std::to_string(state_.acked) + ", recorded up to " + std::to_string(last) + ")");
  }
  if (state_.skipped.size() >= kMaxSkipped) {
    return Status::FailedPrecondition(
        "spool " + path_ + ": " + std::to_string(kMaxSkipped) +
        " refused frames are already waiting for the server to pass them");
  }
  state_.skipped.insert(sequence);
  while (state_.skipped.count(state_.acked + 1) && state_.acked < last) ++state_.acked;
  while (!pending_.empty() && pending_.front().sequence <= state_.acked) pending_.pop_front();
  return SaveStateLocked();
}

SpoolState Spool::state() {
  MutexLock lock(mu_);
  return state_;
}
std::uint64_t Spool::last_sequence() {
  MutexLock lock(mu_);
  return state_.offset + frames_in_file_;
}
double Spool::last_time_s() {
  MutexLock lock(mu_);
  return last_time_s_;
}
std::uint64_t Spool::unacknowledged() {
  MutexLock lock(mu_);
  const std::uint64_t last = state_.offset + frames_in_file_;
  const std::uint64_t waiting = last > state_.acked ? last - state_.acked : 0;
  const auto skipped = static_cast<std::uint64_t>(
      std::distance(state_.skipped.upper_bound(state_.acked), state_.skipped.end()));
  return waiting - std::min(waiting, skipped);
}

}  // namespace emotion::agent

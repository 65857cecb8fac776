#include "capture-agent/agent.h"

#include <cmath>
#include <cstdio>

namespace emotion::agent {
using Clock = std::chrono::steady_clock;

Result<std::unique_ptr<Agent>> Agent::Create(AgentOptions options, std::unique_ptr<Source> source,
                                             SensorMap map) {
  TakeInfo info;
  info.routine = options.routine;
  info.rate_hz = options.rate_hz;
  info.player = options.player;
  info.recorded_at = UtcNowIso8601();
  info.source = source->Describe().substr(0, kMaxInfoStringBytes);
  info.worn = options.worn;
  if (Status s = ValidateInfo(info); !s.ok()) return s;
  if (options.upload) options.upload->worn = options.worn;
  std::string notice;
  Result<std::unique_ptr<Spool>> spool = Spool::Open(options.spool_path, info, &notice);
  if (!spool.ok()) return spool.status();
  std::unique_ptr<Agent> agent(
      new Agent(std::move(options), std::move(source), std::move(map), std::move(*spool)));
  if (!notice.empty()) agent->Say(notice);
  return agent;
}

Agent::Agent(AgentOptions options, std::unique_ptr<Source> source, SensorMap map,
             std::unique_ptr<Spool> spool)
    : options_(std::move(options)),
      source_(std::move(source)),
      spool_(std::move(spool)),
      assembler_(std::move(map), 1.0, options_.worn),
      take_clock_(1.0 / options_.rate_hz, source_->clock_speed()) {
  // Sensor time continues from the spool, so a restarted agent never goes back in time.
  if (spool_->last_sequence() > 0) take_clock_.Continue(spool_->last_time_s());
  if (options_.upload) {
    Uploader::Callbacks callbacks;
    callbacks.coach = [this](const CoachEvent& e) { source_->OnCoachEvent(e); };
    callbacks.calibration = [this](const CalibrationCommand& c) { Calibrate(c); };
    callbacks.notice = [this](const std::string& text) { Say(text); };
    callbacks.attached = [this](double server_last_time_s) {
      MutexLock lock(mu_);
      if (!std::isfinite(server_last_time_s) || server_last_time_s <= take_clock_.last_s()) return;
      // The server holds later frames than the spool (the spool was replaced): continue after them.
      take_clock_.Continue(server_last_time_s);
    };
    callbacks.drift = [this](const std::array<double, kSegmentCount>& turn) {
      MutexLock lock(mu_);
      assembler_.CorrectDrift(turn);
      ++drift_corrections_;
    };
    callbacks.sensors = [this] {
      MutexLock lock(mu_);
      return last_report_;
    };
    uploader_ = std::make_unique<Uploader>(*options_.upload, *spool_, std::move(callbacks));
  }
}

Agent::~Agent() { Stop(); }

void Agent::Say(const std::string& text) {
  if (options_.notice) options_.notice(text);
}

Status Agent::Start() {
  {
    MutexLock lock(mu_);
    take_clock_.Start(Clock::now());
    stop_ = false;
  }
  if (options_.local_pose) {
    LocalPoseOptions local = *options_.local_pose;
    if (!local.session_id && uploader_)
      local.session_id = [this] { return uploader_->session_id(); };
    Result<std::unique_ptr<LocalPoseServer>> server =
        LocalPoseServer::Start(std::move(local), pose_tap_);
    if (server.ok()) {
      local_pose_ = std::move(server).value();
      const std::string& listen = options_.local_pose->listen;
      Say("the client on this PC draws the avatar from this agent: local pose stream on " +
          listen.substr(0, listen.rfind(':') + 1) + std::to_string(local_pose_->port()));
    } else if (options_.local_pose_optional) {
      Say(server.status().message() + "; the client beside the agent shows the server's frames");
    } else {
      return server.status();
    }
  }
  if (Status s = source_->Start(*this); !s.ok()) return s;
  if (uploader_) uploader_->Start();
  timer_ = std::thread([this] { TimerLoop(); });
  return Status::Ok();
}

void Agent::Stop() {
  source_->Stop();
  pose_tap_.Close();
  local_pose_.reset();
  if (uploader_) uploader_->Stop();
  {
    MutexLock lock(mu_);
    stop_ = true;
  }
  timer_cv_.NotifyAll();
  if (timer_.joinable()) timer_.join();
}

bool Agent::Drain(std::chrono::milliseconds timeout) {
  source_->Stop();
  if (!uploader_) return false;
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    if (spool_->unacknowledged() == 0) return true;
    const LinkState link = uploader_->state();
    // The upload has stopped; a new log-in would take longer than a drain should wait.
    if (link == LinkState::kRefused || link == LinkState::kAwaitingLogIn) return false;
    // Acks arrive on the uploader's thread; they are few, so a short poll is enough here.
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return spool_->unacknowledged() == 0;
}

void Agent::OnSamples(std::span<const SensorSample> samples, bool complete) {
  std::vector<std::string> notices;
  std::optional<SequencedFrame> recorded;
  {
    MutexLock lock(mu_);
    std::optional<AssembledFrame> assembled = assembler_.Add(samples, complete, notices);
    if (assembled) {
      Frame frame;
      frame.time_s =
          take_clock_.Map(assembled->source_time_s, assembled->clock_epoch, assembled->arrival);
      frame.pose = assembled->relative;
      Result<std::uint64_t> seq = spool_->Append(frame);
      if (seq.ok()) {
        ++frames_;
        recorded = SequencedFrame{*seq, frame};
      } else if (spool_errors_++ == 0) {
        notices.push_back(seq.status().message());
      }
    }
  }
  // The client beside the agent sees the frame now; the server once the upload sends it.
  if (recorded) pose_tap_.Publish(recorded->sequence, recorded->frame);
  for (const std::string& n : notices) Say(n);
}

void Agent::OnDropped(const std::string& sensor, const std::string&) {
  MutexLock lock(mu_);
  assembler_.Dropped(sensor);
}

void Agent::OnHealth(const SensorHealth& health) {
  MutexLock lock(mu_);
  assembler_.Health(health);
}

void Agent::OnNotice(const std::string& text) { Say(text); }

void Agent::Calibrate(const CalibrationCommand& command) {
  {
    MutexLock lock(mu_);
    calibration_ = command;
    calibration_due_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(command.countdown_s));
  }
  if (!command.heading_only) {
    source_->OnCoachEvent({CoachEvent::Kind::kCalibrationCountdown, 0, command.countdown_s});
  }
  char text[128];
  std::snprintf(
      text, sizeof text, "%s in %.0f s: %s", command.heading_only ? "heading reset" : "full reset",
      command.countdown_s,
      command.heading_only ? "face forward" : "stand upright, arms out level, looking ahead");
  Say(text);
  timer_cv_.NotifyAll();
}

void Agent::TimerLoop() {
  auto next_report = Clock::now() + std::chrono::seconds(1);
  int last_countdown_said = -1;
  MutexLock lock(mu_);
  while (!stop_) {
    auto wake = std::min(next_report, Clock::now() + std::chrono::milliseconds(100));
    if (calibration_) wake = std::min(wake, calibration_due_);
    timer_cv_.WaitUntil(lock, wake, [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stop_; });
    if (stop_) break;
    const auto now = Clock::now();
    std::vector<std::string> notices;
    if (calibration_) {
      const double left = std::chrono::duration<double>(calibration_due_ - now).count();
      if (left <= 0) {
        if (calibration_->heading_only)
          assembler_.HeadingReset();
        else
          assembler_.FullReset();
        notices.push_back(calibration_->heading_only ? "heading reset done" : "full reset done");
        calibration_.reset();
        ++calibrations_;
        last_countdown_said = -1;
      } else if (static_cast<int>(std::ceil(left)) != last_countdown_said) {
        last_countdown_said = static_cast<int>(std::ceil(left));
        notices.push_back(std::to_string(last_countdown_said) + "...");
      }
    }
    std::string line;
    if (now >= next_report) {
      next_report = now + std::chrono::seconds(1);
      last_report_ = assembler_.Report(now, notices);
      line = "1";  // compose outside the lock
    }
    lock.Unlock();
    for (const std::string& n : notices) Say(n);
    if (!line.empty() && options_.status_line) options_.status_line(StatusLine());
    lock.Lock();
  }
}

std::string Agent::StatusLine() {
  std::vector<SensorStatus> report;
  std::uint64_t dropped;
  {
    MutexLock lock(mu_);
    report = last_report_;
    dropped = assembler_.dropped_total();
  }
  static constexpr const char* kShort[kSegmentCount] = {"pel", "che", "ual", "fal", "uar",
                                                        "far", "thl", "shl", "thr", "shr"};
  std::string line = source_->Describe();
  if (const std::string trouble = source_->Trouble(); !trouble.empty())
    line += " (" + trouble + ")";
  line += " |";
  for (const SensorStatus& r : report) {
    char cell[48];
    if (r.silent)
      std::snprintf(cell, sizeof cell, " %s --", kShort[Index(r.segment)]);
    else
      std::snprintf(cell, sizeof cell, " %s %.0f", kShort[Index(r.segment)], r.rate_hz);
    line += cell;
    if (r.battery >= 0) {
      std::snprintf(cell, sizeof cell, "(%.0f%%)", r.battery * 100);
      line += cell;
    }
  }
  const std::uint64_t last = spool_->last_sequence();
  char tail[200];
  if (uploader_) {
    const std::uint64_t lag = spool_->unacknowledged();
    const std::uint64_t refused = uploader_->refused_frames();
    std::snprintf(
        tail, sizeof tail, " | dropped %llu | %s%s | upload lag %llu frames (%.1f s)%s",
        static_cast<unsigned long long>(dropped), LinkStateName(uploader_->state()),
        uploader_->session_id() ? (" session " + std::to_string(uploader_->session_id())).c_str()
                                : "",
        static_cast<unsigned long long>(lag), static_cast<double>(lag) / options_.rate_hz,
        refused ? (" | " + std::to_string(refused) + " refused by the server, skipped").c_str()
                : "");
  } else {
    std::snprintf(tail, sizeof tail, " | dropped %llu | recording only, %llu frames",
                  static_cast<unsigned long long>(dropped), static_cast<unsigned long long>(last));
  }
  return line + tail;
}

std::uint64_t Agent::frames_recorded() {
  MutexLock lock(mu_);
  return frames_;
}

std::uint64_t Agent::drift_corrections() {
  MutexLock lock(mu_);
  return drift_corrections_;
}

Pose Agent::drift() {
  MutexLock lock(mu_);
  return assembler_.calibration().drift();
}

std::uint64_t Agent::calibrations_done() {
  MutexLock lock(mu_);
  return calibrations_;
}

}  // namespace emotion::agent

// The capture agent: one source, the pose assembler with its calibration, the spool and the
// uploader, wired together. Sensors are read and frames recorded from Start() on, whether or not
// the server is reachable; calibration runs with a countdown on request (keyboard or server).
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "capture-agent/local/local_pose.h"
#include "capture-agent/pose/pose_assembler.h"
#include "capture-agent/pose/sensor_map.h"
#include "capture-agent/sources/sensor_time.h"
#include "capture-agent/sources/source.h"
#include "capture-agent/upload/spool.h"
#include "capture-agent/upload/uploader.h"
#include "emotion/mutex.h"

namespace emotion::agent {

struct AgentOptions {
  std::string spool_path;
  std::optional<UploaderOptions> upload;   // none: record only
  std::string routine = "sun-salutation";  // written into the spool's take header
  std::string player;
  double rate_hz = 100;
  // The segments the player wears sensors on (docs/conventions.md §11): frames hold the identity
  // elsewhere, and the server's session is told (IngestHello.worn_segments).
  SegmentSet worn = SegmentSet::All();
  // Where notices go (stderr in the program). Called from any of the agent's threads.
  std::function<void(const std::string&)> notice;
  // Called once a second with the status line (the program prints it when stderr is a tty).
  std::function<void(const std::string&)> status_line;
  // The local pose stream for the client beside the agent (local_pose.h); none: not served. Its
  // session_id is the upload's unless set. When it cannot listen, Start fails, or with
  // local_pose_optional only says so.
  std::optional<LocalPoseOptions> local_pose;
  bool local_pose_optional = false;
};

class Agent final : public SampleSink {
 public:
  static Result<std::unique_ptr<Agent>> Create(AgentOptions options, std::unique_ptr<Source> source,
                                               SensorMap map);
  ~Agent() override;

  // Starts the source (failing as it does), the uploader and the status timer.
  Status Start();
  void Stop();
  // Stops the sensors and waits, up to `timeout`, until the server has every recorded frame.
  // True when it has. The uploader keeps running; Stop() ends it.
  bool Drain(std::chrono::milliseconds timeout);

  // Full or heading reset after a countdown; replaces a countdown already running.
  void Calibrate(const CalibrationCommand& command);
  Status ResetDeviceHeading() { return source_->ResetDeviceHeading(); }

  std::string StatusLine();
  Spool& spool() { return *spool_; }
  // The port the local pose stream listens on; 0 when it is not served.
  int local_pose_port() const { return local_pose_ ? local_pose_->port() : 0; }
  Source& source() { return *source_; }
  std::uint64_t frames_recorded();
  std::uint64_t calibrations_done();
  // Drift corrections received from the server, and the turn they add up to per segment.
  std::uint64_t drift_corrections();
  Pose drift();

  // SampleSink
  void OnSamples(std::span<const SensorSample> samples, bool complete) override;
  void OnDropped(const std::string& sensor, const std::string& why) override;
  void OnHealth(const SensorHealth& health) override;
  void OnNotice(const std::string& text) override;

 private:
  Agent(AgentOptions options, std::unique_ptr<Source> source, SensorMap map,
        std::unique_ptr<Spool> spool);
  void Say(const std::string& text);
  void TimerLoop();

  AgentOptions options_;
  std::unique_ptr<Source> source_;
  std::unique_ptr<Spool> spool_;
  std::unique_ptr<Uploader> uploader_;
  PoseTap pose_tap_;
  std::unique_ptr<LocalPoseServer> local_pose_;  // after the tap it reads

  Mutex mu_;
  PoseAssembler assembler_ ABSL_GUARDED_BY(mu_);
  TakeClock take_clock_ ABSL_GUARDED_BY(mu_);  // continues the spool's time, and the server's
  std::uint64_t frames_ ABSL_GUARDED_BY(mu_) = 0;
  std::uint64_t spool_errors_ ABSL_GUARDED_BY(mu_) = 0;
  std::vector<SensorStatus> last_report_ ABSL_GUARDED_BY(mu_);
  std::optional<CalibrationCommand> calibration_ ABSL_GUARDED_BY(mu_);
  SteadyTime calibration_due_ ABSL_GUARDED_BY(mu_){};
  std::uint64_t calibrations_ ABSL_GUARDED_BY(mu_) = 0;
  std::uint64_t drift_corrections_ ABSL_GUARDED_BY(mu_) = 0;

  CondVar timer_cv_;
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::thread timer_;
};

}  // namespace emotion::agent

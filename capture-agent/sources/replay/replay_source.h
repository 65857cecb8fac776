// A take file played back as if its frames came from sensors: each frame's relative pose becomes
// global sensor orientations with identity mounting, so with no calibration reset the agent sends
// the recorded pose unchanged. At the take's own pace, or `speed` times faster; each sample's
// source time is its frame's time in the take.
#pragma once

#include <string>

#include "capture-agent/sources/paced_thread.h"
#include "capture-agent/sources/source.h"
#include "emotion/take.h"

namespace emotion::agent {

class ReplaySource final : public Source {
 public:
  // Reads and checks the whole take file up front; fails naming the file.
  static Result<std::unique_ptr<ReplaySource>> Open(const std::string& path, double speed);
  ~ReplaySource() override;

  std::string Describe() const override { return "replay:" + path_; }
  Status Start(SampleSink& sink) override;
  void Stop() override;
  double clock_speed() const override { return speed_; }

  const Take& take() const { return take_; }

 private:
  ReplaySource(std::string path, Take take, double speed);
  std::string path_;
  Take take_;
  double speed_;
  PacedThread player_;
};

}  // namespace emotion::agent

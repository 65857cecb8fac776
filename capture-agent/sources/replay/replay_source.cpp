#include "capture-agent/sources/replay/replay_source.h"

#include <array>
#include <chrono>

#include "emotion/take_file.h"

namespace emotion::agent {

Result<std::unique_ptr<ReplaySource>> ReplaySource::Open(const std::string& path, double speed) {
  if (!(speed >= 0.1 && speed <= 100))
    return Status::InvalidArgument("replay: speed must be 0.1..100");
  TakeReadReport report;
  Result<Take> take = ReadTakeFile(path, &report);
  if (!take.ok()) return take.status().WithContext("replay");
  if (take->frames.empty()) return Status::InvalidArgument("replay: " + path + " has no frames");
  return std::unique_ptr<ReplaySource>(new ReplaySource(path, std::move(*take), speed));
}

ReplaySource::ReplaySource(std::string path, Take take, double speed)
    : path_(std::move(path)), take_(std::move(take)), speed_(speed) {}

ReplaySource::~ReplaySource() { Stop(); }

Status ReplaySource::Start(SampleSink& sink) {
  player_.Start(speed_, [this, &sink](PacedThread& player) {
    const double t0 = take_.frames.front().time_s;
    for (const Frame& frame : take_.frames) {
      if (!player.WaitUntil(frame.time_s - t0)) return;
      const Pose global = ToGlobal(frame.pose);
      std::array<SensorSample, kSegmentCount> samples;
      const auto arrival = std::chrono::steady_clock::now();
      for (std::size_t i = 0; i < kSegmentCount; ++i) {
        samples[i].sensor = "replay:" + std::string(SegmentName(kAllSegments[i]));
        samples[i].orientation = global[i];
        samples[i].arrival = arrival;
        samples[i].source_time_s = frame.time_s;
      }
      sink.OnSamples(samples, true);
    }
    sink.OnNotice(Describe() + ": finished (" + std::to_string(take_.frames.size()) + " frames)");
  });
  return Status::Ok();
}

void ReplaySource::Stop() { player_.Stop(); }

}  // namespace emotion::agent

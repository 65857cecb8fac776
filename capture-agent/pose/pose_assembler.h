// From sensor samples to calibrated pose frames: resolves each sample's segment through the
// sensor map, keeps the newest orientation of every segment, applies the body calibration and
// says when a frame is complete. Keeps the per-sensor counts behind the status line. Not
// thread-safe: the agent calls it under its own lock.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "capture-agent/pose/sensor_map.h"
#include "capture-agent/sources/source.h"
#include "emotion/calibration.h"
#include "emotion/sensor_status.h"

namespace emotion::agent {

struct AssembledFrame {
  Pose relative = IdentityPose();  // docs/conventions.md §3
  // Of the newest sample in it (the last one of the latest arrival): source.h, SensorSample.
  SteadyTime arrival{};
  double source_time_s = kNoSourceTime;
  std::uint32_t clock_epoch = 0;
};

class PoseAssembler {
 public:
  // `worn`: the segments the player wears sensors on (docs/conventions.md §11). Samples for any
  // other are ignored (a notice says so once a sensor), and frames hold the identity there.
  explicit PoseAssembler(SensorMap map, double silence_s = 1.0,
                         SegmentSet worn = SegmentSet::All());

  // Adds one set of samples. Returns a frame when the set is complete (the source says so), or
  // when every segment heard from in the last `silence_s` has a new sample since the previous
  // frame, or when the oldest unsent sample is older than `max_wait`. Messages worth telling the
  // person running the agent (a sensor assigned to a segment, one not in the map) go to `notices`.
  std::optional<AssembledFrame> Add(std::span<const SensorSample> samples, bool complete,
                                    std::vector<std::string>& notices);
  void Dropped(const std::string& sensor);
  void Health(const SensorHealth& health);

  void FullReset() { calibration_.FullReset(sensors_); }
  void HeadingReset() { calibration_.HeadingReset(sensors_); }
  // The server's drift correction from a passed milestone hold (docs/coach.md, "Drift").
  void CorrectDrift(const std::array<double, kSegmentCount>& turn_deg) {
    calibration_.CorrectDrift(turn_deg);
  }
  const BodyCalibration& calibration() const { return calibration_; }
  const Pose& sensors() const { return sensors_; }

  // One entry per worn segment in canonical order; rates are over the time since the previous call.
  // Segments that have just gone silent are named in `notices`.
  std::vector<SensorStatus> Report(SteadyTime now, std::vector<std::string>& notices);
  std::uint64_t dropped_total() const { return dropped_total_; }

  std::chrono::milliseconds max_wait{15};

 private:
  struct PerSegment {
    std::string sensor;
    SteadyTime last{};
    bool seen = false;
    bool fresh = false;  // a sample since the last frame
    bool reported_silent = false;
    std::uint64_t count = 0;  // since the last report
    std::uint64_t dropped = 0;
    float battery = -1;
    int signal_dbm = 0;
    float latency_ms = 0;
    float packet_loss = 0;
  };
  SensorMap map_;
  double silence_s_;
  SegmentSet worn_;
  BodyCalibration calibration_;
  Pose sensors_ = IdentityPose();
  std::array<PerSegment, kSegmentCount> seg_;
  std::vector<std::string> unmapped_reported_;
  std::uint64_t dropped_total_ = 0;
  std::uint64_t dropped_unattributed_ = 0;
  SteadyTime oldest_fresh_{};
  SteadyTime last_report_{};
};

}  // namespace emotion::agent

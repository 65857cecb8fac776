#include "remote/proto_convert.h"

#include <cmath>

namespace emotion::render {
namespace {

constexpr std::size_t kMaxNameBytes = 64;
constexpr int kMaxSensorRows = 32;

std::string Bounded(const std::string& s) { return s.substr(0, kMaxNameBytes); }

}  // namespace

Result<Pose> PoseFromProto(const v1::PoseFrame& frame) {
  if (frame.segments_size() != static_cast<int>(kSegmentCount)) {
    return Status::InvalidArgument("pose frame " + std::to_string(frame.sequence()) + " has " +
                                   std::to_string(frame.segments_size()) + " segments, not 10");
  }
  Pose pose;
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    const v1::Quaternion& q = frame.segments(static_cast<int>(i));
    Result<Quat> unit = CheckedUnit(Quat(q.w(), q.x(), q.y(), q.z()));
    if (!unit.ok()) {
      return unit.status().WithContext("pose frame " + std::to_string(frame.sequence()) + ": segment " +
                                       std::string(SegmentName(kAllSegments[i])));
    }
    pose[i] = *unit;
  }
  return pose;
}

Result<std::array<SegmentError, kSegmentCount>> ErrorsFromProto(const v1::GateState& gate) {
  if (gate.segments_size() != static_cast<int>(kSegmentCount)) {
    return Status::InvalidArgument("gate state has " + std::to_string(gate.segments_size()) +
                                   " segments, not 10");
  }
  std::array<SegmentError, kSegmentCount> errors{};
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    const v1::SegmentError& e = gate.segments(static_cast<int>(i));
    if (!std::isfinite(e.error_deg()) || e.error_deg() < 0 || e.error_deg() > 180.0f) {
      return Status::InvalidArgument("gate state: segment " + std::string(SegmentName(kAllSegments[i])) +
                                     " error " + std::to_string(e.error_deg()) + " is not within 0..180 degrees");
    }
    errors[i].error_deg = e.error_deg();
    errors[i].within = e.within();
    errors[i].weighed = e.weighed();
  }
  return errors;
}

std::vector<SensorRow> SensorsFromProto(const v1::SensorStatusReport& report) {
  std::vector<SensorRow> rows;
  for (int i = 0; i < report.sensors_size() && i < kMaxSensorRows; ++i) {
    const v1::SensorStatus& s = report.sensors(i);
    SensorRow r;
    r.segment = Bounded(s.segment());
    r.sensor = Bounded(s.sensor());
    r.rate_hz = std::isfinite(s.rate_hz()) && s.rate_hz() >= 0 && s.rate_hz() < 10000 ? s.rate_hz() : 0.0f;
    r.battery = std::isfinite(s.battery()) && s.battery() >= 0 && s.battery() <= 1 ? s.battery() : -1.0f;
    r.signal_dbm = s.signal_dbm() >= -150 && s.signal_dbm() <= 50 ? s.signal_dbm() : 0;
    r.dropped = s.dropped();
    r.silent = s.silent();
    rows.push_back(std::move(r));
  }
  return rows;
}

}  // namespace emotion::render

#include "remote/proto_convert.h"

#include <algorithm>
#include <cmath>

namespace emotion::render {
namespace {

constexpr std::size_t kMaxNameBytes = 64;
// Longer than a name: the longest hint the coach makes is about 55 bytes.
constexpr std::size_t kMaxHintBytes = 160;
constexpr int kMaxSensorRows = 32;
// What the server lets through (CheckSensorReport): a ping that took longer is no link at all.
constexpr float kMaxLatencyMs = 60000;

std::string Bounded(const std::string& s) { return s.substr(0, kMaxNameBytes); }

}  // namespace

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

Result<GateState> GateStateFromProto(const v1::GateState& gate) {
  Result<std::array<SegmentError, kSegmentCount>> errors = ErrorsFromProto(gate);
  if (!errors.ok()) return errors.status();
  auto seconds = [](float s) { return std::isfinite(s) && s >= 0 ? static_cast<double>(s) : 0.0; };
  GateState g;
  g.milestone = gate.milestone();
  g.segments = *errors;
  g.all_within = gate.all_within();
  g.held_s = seconds(gate.held_s());
  g.hold_progress = std::isfinite(gate.hold_progress()) ? std::clamp<double>(gate.hold_progress(), 0, 1) : 0.0;
  g.tried_s = seconds(gate.tried_s());
  const float tolerance = gate.tolerance_deg();
  g.tolerance_deg = std::isfinite(tolerance) && tolerance > 0 && tolerance <= 180.0f ? tolerance : 0.0;
  g.hint = HintFromProto(gate.hint());
  return g;
}

std::string HintFromProto(const std::string& hint) {
  if (hint.size() <= kMaxHintBytes) return hint;
  std::size_t end = kMaxHintBytes;
  // Not inside a UTF-8 sequence: back off continuation bytes (10xxxxxx) to the lead byte.
  while (end > 0 && (static_cast<unsigned char>(hint[end]) & 0xC0) == 0x80) --end;
  return hint.substr(0, end);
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
    const bool latency_ok = std::isfinite(s.latency_ms()) && s.latency_ms() > 0 && s.latency_ms() <= kMaxLatencyMs;
    const bool loss_ok = std::isfinite(s.packet_loss()) && s.packet_loss() >= 0 && s.packet_loss() <= 1;
    r.latency_ms = latency_ok ? s.latency_ms() : 0.0f;
    // The agent sends both 0 for a sensor it does not ping; a pinged one has a round trip or a loss.
    r.packet_loss = loss_ok && (latency_ok || s.packet_loss() > 0) ? s.packet_loss() : -1.0f;
    r.dropped = s.dropped();
    r.silent = s.silent();
    rows.push_back(std::move(r));
  }
  return rows;
}

}  // namespace emotion::render

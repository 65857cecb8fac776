#include "remote/proto_convert.h"

#include <cmath>

namespace emotion::render {
namespace {

constexpr std::size_t kMaxNameBytes = 64;
constexpr int kMaxSensorRows = 32;
// What the server lets through (CheckSensorReport): a ping that took longer is no link at all.
constexpr float kMaxLatencyMs = 60000;

std::string Bounded(const std::string& s) { return s.substr(0, kMaxNameBytes); }

}  // namespace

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

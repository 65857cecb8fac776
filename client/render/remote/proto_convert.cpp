#include "remote/proto_convert.h"

#include "emotion/v1/codec.h"

namespace emotion::render {

std::vector<SensorRow> SensorsFromProto(const v1::SensorStatusReport& report) {
  std::vector<SensorRow> rows;
  for (const SensorStatus& s : v1::SensorReportForDisplay(report)) {
    if (rows.size() == kMaxSensorRows) break;
    SensorRow r;
    r.segment = std::string(SegmentName(s.segment));
    r.sensor = s.sensor;
    r.rate_hz = s.rate_hz;
    r.battery = s.battery;
    r.signal_dbm = s.signal_dbm;
    r.latency_ms = s.latency_ms;
    // The agent sends both 0 for a sensor it does not ping; a pinged one has a round trip or a
    // loss.
    const bool pinged = s.latency_ms > 0 || s.packet_loss > 0;
    r.packet_loss = s.packet_loss >= 0 && pinged ? s.packet_loss : -1.0f;
    r.dropped = s.dropped;
    r.silent = s.silent;
    rows.push_back(std::move(r));
  }
  return rows;
}

}  // namespace emotion::render

// What an agent says about the sensor of one body segment, about once a second
// (docs/capture-agent.md, "Sensor status"): the agent makes it, the server checks it and relays it
// to the watchers, the client shows it. One type for all of them; its wire form is
// emotion/v1/codec.h's.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "emotion/skeleton.h"

namespace emotion {

struct SensorStatus {
  Segment segment = Segment::kPelvis;
  std::string sensor;           // its key (device id, MAC, "sim"); empty when none has reported
  float rate_hz = 0;            // samples a second since the report before
  float battery = -1;           // 0..1; negative: unknown
  std::int32_t signal_dbm = 0;  // 0: unknown
  // The link to a sensor the agent pings (SlimeVR trackers): the median round trip of the recent
  // pings that were answered, 0 when unknown (not pinged, or none answered), and the share of
  // pings not answered, 0..1 (0 too when not pinged).
  float latency_ms = 0;
  float packet_loss = 0;
  std::uint64_t dropped = 0;  // samples dropped since the start
  bool silent = true;         // nothing for a while, or never
};

// The bounds a report is checked against.
inline constexpr std::size_t kMaxSensorStatuses = 64;  // entries in one report
inline constexpr std::size_t kMaxSensorKeyBytes = 64;  // a MAC or a device id
inline constexpr float kMaxSensorRateHz = 10000;
inline constexpr float kMaxSensorLatencyMs = 60000;  // a round trip that took longer is no link

}  // namespace emotion

// The sensor rows the server relays, turned into what the client shows; nothing here trusts the
// network. Frames, gate states and coach events are the wire library's (emotion/v1/codec.h).
#pragma once

#include <cstddef>
#include <vector>

#include "emotion/v1/sessions.pb.h"
#include "model/view.h"

namespace emotion::render {

// At most this many rows are shown.
inline constexpr std::size_t kMaxSensorRows = 32;

// Sensor rows as v1::SensorReportForDisplay reads the report (entries of unknown segments left
// out, keys bounded, numbers that make no sense as unknown: a latency outside (0, 60000] ms as
// 0, a loss outside [0, 1] as negative), and the loss of a sensor without a round trip or a loss
// (not pinged) as negative too.
std::vector<SensorRow> SensorsFromProto(const v1::SensorStatusReport& report);

}  // namespace emotion::render

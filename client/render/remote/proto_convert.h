// The sensor rows the server relays, turned into what the client shows; nothing here trusts the
// network. Frames, gate states and coach events are the wire library's (emotion/v1/codec.h).
#pragma once

#include <vector>

#include "emotion/v1/sessions.pb.h"
#include "model/view.h"

namespace emotion::render {

// Sensor rows with bounded strings; numbers that make no sense are shown as unknown: a latency
// outside (0, 60000] ms as 0, a packet loss outside [0, 1], or of a sensor without a round trip
// or a loss (not pinged), as negative.
std::vector<SensorRow> SensorsFromProto(const v1::SensorStatusReport& report);

}  // namespace emotion::render

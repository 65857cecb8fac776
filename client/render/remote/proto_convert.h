// Checking what the server sends and turning it into domain types. Bad values are refused with
// a message that says which field was wrong; nothing here trusts the network.
#pragma once

#include <array>

#include "emotion/gate.h"
#include "emotion/skeleton.h"
#include "emotion/v1/sessions.pb.h"
#include "model/view.h"

namespace emotion::render {

// Poses: client::PoseFromProto (emotion/client/frames.h).
// Exactly ten segments, finite errors in [0, 180].
Result<std::array<SegmentError, kSegmentCount>> ErrorsFromProto(const v1::GateState& gate);
// The whole gate state: the errors as ErrorsFromProto; held_s and tried_s finite and not
// negative, hold_progress clamped to [0, 1] (0 when not finite); tolerance_deg finite within
// (0, 180], else 0 (a server that does not send it: the caller keeps the milestone's); the hint as
// HintFromProto. Fails only where ErrorsFromProto does.
Result<GateState> GateStateFromProto(const v1::GateState& gate);
// A hint as the client shows and speaks it: at most 160 bytes, cut at a character boundary.
std::string HintFromProto(const std::string& hint);
// Sensor rows with bounded strings; numbers that make no sense are shown as unknown: a latency
// outside (0, 60000] ms as 0, a packet loss outside [0, 1], or of a sensor without a round trip
// or a loss (not pinged), as negative.
std::vector<SensorRow> SensorsFromProto(const v1::SensorStatusReport& report);

}  // namespace emotion::render

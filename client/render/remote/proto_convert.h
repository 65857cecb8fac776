// The sensor rows the server relays, turned into what the client shows; nothing here trusts the
// network. Frames, gate states and coach events are the wire library's (emotion/v1/codec.h).
#pragma once

#include <cstddef>
#include <vector>

#include "emotion/v1/programme.pb.h"
#include "emotion/v1/routines.pb.h"
#include "emotion/v1/sessions.pb.h"
#include "model/today.h"
#include "model/view.h"

namespace emotion::render {

// At most this many rows are shown.
inline constexpr std::size_t kMaxSensorRows = 32;

// Sensor rows as v1::SensorReportForDisplay reads the report (entries of unknown segments left
// out, keys bounded, numbers that make no sense as unknown: a latency outside (0, 60000] ms as
// 0, a loss outside [0, 1] as negative), and the loss of a sensor without a round trip or a loss
// (not pinged) as negative too.
std::vector<SensorRow> SensorsFromProto(const v1::SensorStatusReport& report);

// At most this many routines and sessions are shown on the today screen.
inline constexpr std::size_t kMaxTodayRoutines = 20;
inline constexpr std::size_t kMaxTodaySessions = 20;

// The patient's programme (Programmes.GetProgramme) for the today screen, the routines' titles
// from `listed` (Routines.ListRoutines). Without a prescription the routines are the listed
// ones. Lists are cut to the bounds above, strings to what the server allows (a title to 200
// bytes, the note to 2000); a score outside [0, 100] is none, a rating outside 0..10 unrated.
TodayView TodayFromProto(const v1::Programme& programme, const v1::ListRoutinesResponse& listed);

}  // namespace emotion::render

// The motion domain's values on the wire and back, for every end of it: frames
// (emotion.v1.PoseFrame), gate states, coach events (MilestoneEvent), heading corrections and
// sensor status reports.
// Encoding cannot fail; decoding treats the message as untrusted input and refuses, with a
// message that names the field, what the domain would not take. Orientations as
// docs/conventions.md says: unit quaternions (w, x, y, z) relative to the parent segment, ten
// segments in canonical order. Domain types are written emotion::X here, since emotion::v1 has
// messages of the same names.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "emotion/drift.h"
#include "emotion/gate.h"
#include "emotion/playback.h"
#include "emotion/sensor_status.h"
#include "emotion/take.h"
#include "emotion/v1/sessions.pb.h"

namespace emotion::v1 {

void ToProto(std::uint64_t sequence, const emotion::Frame& frame, PoseFrame* out);
// Exactly ten unit quaternions (renormalised within 1e-3, CheckedUnit) and a sensor time from 0
// to kMaxFrameTimeS. Errors begin "frame <sequence>: " and name the segment.
Result<emotion::Frame> FrameFromProto(const PoseFrame& frame);

void ToProto(const emotion::GateState& gate, GateState* out);
// Exactly ten segments, finite errors in [0, 180].
Result<std::array<emotion::SegmentError, kSegmentCount>> ErrorsFromProto(const GateState& gate);
// The whole gate state: the errors as ErrorsFromProto; held_s and tried_s finite and not
// negative (else 0), hold_progress clamped to [0, 1] (0 when not finite); tolerance_deg finite
// within (0, 180], else 0 (a server that does not send it: the caller keeps the milestone's); the
// hint as HintFromProto. Fails only where ErrorsFromProto does.
Result<emotion::GateState> GateStateFromProto(const GateState& gate);
// A hint as a client shows and speaks it: at most kMaxHintBytes, cut at a character boundary.
inline constexpr std::size_t kMaxHintBytes = 160;  // the coach's longest is about 55
std::string HintFromProto(const std::string& hint);

void ToProto(const emotion::CoachEvent& event, MilestoneEvent* out);
// Nothing for a kind this end does not know (a newer server's). Times that are not finite or
// negative read as 0; the hint as HintFromProto. hold_start_s does not travel.
std::optional<emotion::CoachEvent> CoachEventFromProto(const MilestoneEvent& event);

void ToProto(const emotion::HeadingCorrection& correction, std::uint32_t milestone,
             HeadingCorrection* out);
// The largest turn one correction may make to a segment's heading (docs/coach.md §7).
inline constexpr double kMaxHeadingTurnDeg = 5.0;
// Ten finite turns of at most kMaxHeadingTurnDeg each.
Result<emotion::HeadingCorrection> HeadingCorrectionFromProto(const HeadingCorrection& correction);

void ToProto(std::span<const emotion::SensorStatus> report, SensorStatusReport* out);
// As a server takes a report: at most kMaxSensorStatuses entries, each of a segment by its
// canonical name, a sensor key of at most kMaxSensorKeyBytes, a rate from 0 to kMaxSensorRateHz,
// a battery up to 1 (negative: unknown), a latency from 0 to kMaxSensorLatencyMs and a loss from
// 0 to 1. Errors begin "sensor report, entry <n>: " where an entry is at fault.
Result<std::vector<emotion::SensorStatus>> SensorReportFromProto(const SensorStatusReport& report);
// As a display takes one, whatever sent it: the first kMaxSensorStatuses entries of known
// segments, keys cut at kMaxSensorKeyBytes, and every number the check above would refuse read
// as unknown (a rate or a latency as 0, a battery or a loss as -1), as is a signal outside
// -150..50 dBm (as 0).
std::vector<emotion::SensorStatus> SensorReportForDisplay(const SensorStatusReport& report);

}  // namespace emotion::v1

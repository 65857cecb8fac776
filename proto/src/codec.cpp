#include "emotion/v1/codec.h"

#include <algorithm>
#include <cmath>

namespace emotion::v1 {
namespace {

// The range check of the numbers from the wire: finite and within [lo, hi].
bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

// A time or duration from the wire: finite and not negative, else 0.
double Seconds(double s) { return InRange(s, 0, HUGE_VAL) ? s : 0.0; }

std::string FrameWhere(const PoseFrame& frame) {
  return "frame " + std::to_string(frame.sequence());
}

}  // namespace

void ToProto(std::uint64_t sequence, const emotion::Frame& frame, PoseFrame* out) {
  out->set_sequence(sequence);
  out->set_sensor_time_s(frame.time_s);
  auto* segments = out->mutable_segments();
  segments->Reserve(static_cast<int>(kSegmentCount));
  for (const Quat& q : frame.pose) {
    Quaternion* p = segments->Add();
    p->set_w(static_cast<float>(q.w));
    p->set_x(static_cast<float>(q.x));
    p->set_y(static_cast<float>(q.y));
    p->set_z(static_cast<float>(q.z));
  }
}

Result<emotion::Frame> FrameFromProto(const PoseFrame& p) {
  if (p.segments_size() != static_cast<int>(kSegmentCount)) {
    return Status::InvalidArgument(FrameWhere(p) + ": has " + std::to_string(p.segments_size()) +
                                   " segments; a frame has exactly 10");
  }
  if (!InRange(p.sensor_time_s(), 0, kMaxFrameTimeS)) {
    return Status::InvalidArgument(FrameWhere(p) + ": sensor time " +
                                   std::to_string(p.sensor_time_s()) +
                                   " is not a number of seconds from 0 to 1000000");
  }
  emotion::Frame f;
  f.time_s = p.sensor_time_s();
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    const Quaternion& q = p.segments(static_cast<int>(i));
    Result<Quat> unit = CheckedUnit(Quat(q.w(), q.x(), q.y(), q.z()));
    if (!unit.ok()) {
      return Status::InvalidArgument(FrameWhere(p) + ": segment " +
                                     std::string(SegmentName(kAllSegments[i])) + ": " +
                                     unit.status().message());
    }
    f.pose[i] = *unit;
  }
  return f;
}

void ToProto(const emotion::GateState& gate, GateState* out) {
  out->set_milestone(gate.milestone);
  for (const emotion::SegmentError& e : gate.segments) {
    SegmentError* p = out->add_segments();
    p->set_error_deg(static_cast<float>(e.error_deg));
    p->set_within(e.within);
    p->set_weighed(e.weighed);
  }
  out->set_all_within(gate.all_within);
  out->set_held_s(static_cast<float>(gate.held_s));
  out->set_hold_progress(static_cast<float>(gate.hold_progress));
  out->set_tolerance_deg(static_cast<float>(gate.tolerance_deg));
  out->set_tried_s(static_cast<float>(gate.tried_s));
  out->set_hint(gate.hint);
}

Result<std::array<emotion::SegmentError, kSegmentCount>> ErrorsFromProto(const GateState& gate) {
  if (gate.segments_size() != static_cast<int>(kSegmentCount)) {
    return Status::InvalidArgument("gate state has " + std::to_string(gate.segments_size()) +
                                   " segments, not 10");
  }
  std::array<emotion::SegmentError, kSegmentCount> errors{};
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    const SegmentError& e = gate.segments(static_cast<int>(i));
    if (!InRange(e.error_deg(), 0, 180)) {
      return Status::InvalidArgument(
          "gate state: segment " + std::string(SegmentName(kAllSegments[i])) + " error " +
          std::to_string(e.error_deg()) + " is not within 0..180 degrees");
    }
    errors[i].error_deg = e.error_deg();
    errors[i].within = e.within();
    errors[i].weighed = e.weighed();
  }
  return errors;
}

Result<emotion::GateState> GateStateFromProto(const GateState& gate) {
  Result<std::array<emotion::SegmentError, kSegmentCount>> errors = ErrorsFromProto(gate);
  if (!errors.ok()) return errors.status();
  emotion::GateState g;
  g.milestone = gate.milestone();
  g.segments = *errors;
  g.all_within = gate.all_within();
  g.held_s = Seconds(gate.held_s());
  g.hold_progress =
      std::isfinite(gate.hold_progress()) ? std::clamp<double>(gate.hold_progress(), 0, 1) : 0.0;
  g.tried_s = Seconds(gate.tried_s());
  const float tolerance = gate.tolerance_deg();
  g.tolerance_deg = tolerance > 0 && InRange(tolerance, 0, 180) ? tolerance : 0.0;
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

void ToProto(const emotion::CoachEvent& e, MilestoneEvent* out) {
  using Kind = emotion::CoachEvent::Kind;
  switch (e.kind) {
    case Kind::kMilestoneReached:
      out->set_kind(MilestoneEvent::KIND_REACHED);
      break;
    case Kind::kMilestoneCompleted:
      out->set_kind(MilestoneEvent::KIND_COMPLETED);
      out->set_skipped(e.skipped);
      break;
    case Kind::kFinished:
      out->set_kind(MilestoneEvent::KIND_FINISHED);
      break;
    case Kind::kAssist:
      out->set_kind(MilestoneEvent::KIND_ASSIST);
      out->set_hint(e.hint);
      break;
  }
  out->set_number(e.milestone);
  out->set_session_time_s(e.time_s);
  out->set_waited_s(e.waited_s);
}

std::optional<emotion::CoachEvent> CoachEventFromProto(const MilestoneEvent& m) {
  using Kind = emotion::CoachEvent::Kind;
  emotion::CoachEvent e{};
  switch (m.kind()) {
    case MilestoneEvent::KIND_REACHED:
      e.kind = Kind::kMilestoneReached;
      break;
    case MilestoneEvent::KIND_COMPLETED:
      e.kind = Kind::kMilestoneCompleted;
      e.skipped = m.skipped();
      break;
    case MilestoneEvent::KIND_FINISHED:
      e.kind = Kind::kFinished;
      break;
    case MilestoneEvent::KIND_ASSIST:
      e.kind = Kind::kAssist;
      e.hint = HintFromProto(m.hint());
      break;
    default:
      return std::nullopt;
  }
  e.milestone = m.number();
  e.time_s = Seconds(m.session_time_s());
  e.waited_s = Seconds(m.waited_s());
  return e;
}

void ToProto(const emotion::HeadingCorrection& c, std::uint32_t milestone, HeadingCorrection* out) {
  for (double d : c) out->add_segment_deg(static_cast<float>(d));
  out->set_milestone(milestone);
}

Result<emotion::HeadingCorrection> HeadingCorrectionFromProto(const HeadingCorrection& c) {
  if (c.segment_deg_size() != static_cast<int>(kSegmentCount)) {
    return Status::InvalidArgument("a heading correction has " +
                                   std::to_string(c.segment_deg_size()) + " turns, not 10");
  }
  emotion::HeadingCorrection turns{};
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    const double turn = c.segment_deg(static_cast<int>(i));
    if (!InRange(turn, -kMaxHeadingTurnDeg, kMaxHeadingTurnDeg)) {
      return Status::InvalidArgument("a heading correction turns segment " +
                                     std::string(SegmentName(kAllSegments[i])) + " by " +
                                     std::to_string(turn) + " degrees; at most 5 at once");
    }
    turns[i] = turn;
  }
  return turns;
}

void ToProto(std::span<const emotion::SensorStatus> report, SensorStatusReport* out) {
  for (const emotion::SensorStatus& r : report) {
    SensorStatus* s = out->add_sensors();
    s->set_segment(std::string(SegmentName(r.segment)));
    s->set_sensor(r.sensor);
    s->set_rate_hz(r.rate_hz);
    s->set_battery(r.battery);
    s->set_signal_dbm(r.signal_dbm);
    s->set_dropped(r.dropped);
    s->set_silent(r.silent);
    s->set_latency_ms(r.latency_ms);
    s->set_packet_loss(r.packet_loss);
  }
}

namespace {

// Only what the protocol has: nothing a sender adds beyond it goes further.
emotion::SensorStatus StatusOf(const SensorStatus& s, Segment segment) {
  emotion::SensorStatus r;
  r.segment = segment;
  r.sensor = s.sensor();
  r.rate_hz = s.rate_hz();
  r.battery = s.battery();
  r.signal_dbm = s.signal_dbm();
  r.latency_ms = s.latency_ms();
  r.packet_loss = s.packet_loss();
  r.dropped = s.dropped();
  r.silent = s.silent();
  return r;
}

}  // namespace

Result<std::vector<emotion::SensorStatus>> SensorReportFromProto(const SensorStatusReport& report) {
  if (static_cast<std::size_t>(report.sensors_size()) > kMaxSensorStatuses) {
    return Status::InvalidArgument("a sensor report lists at most " +
                                   std::to_string(kMaxSensorStatuses) + " sensors");
  }
  std::vector<emotion::SensorStatus> out;
  out.reserve(static_cast<std::size_t>(report.sensors_size()));
  for (int i = 0; i < report.sensors_size(); ++i) {
    const SensorStatus& s = report.sensors(i);
    const std::string where = "sensor report, entry " + std::to_string(i + 1) + ": ";
    if (s.segment().size() > kMaxSensorKeyBytes || s.sensor().size() > kMaxSensorKeyBytes) {
      return Status::InvalidArgument(where + "segment and sensor are at most " +
                                     std::to_string(kMaxSensorKeyBytes) + " bytes each");
    }
    const std::optional<Segment> segment = SegmentFromName(s.segment());
    if (!segment) {
      return Status::InvalidArgument(where + "\"" + s.segment() +
                                     "\" is no segment's name (pelvis, chest, upper_arm_l, ...)");
    }
    if (!InRange(s.rate_hz(), 0, kMaxSensorRateHz)) {
      return Status::InvalidArgument(where + "rate_hz " + std::to_string(s.rate_hz()) +
                                     " is not from 0 to 10000");
    }
    if (!std::isfinite(s.battery()) || s.battery() > 1) {
      return Status::InvalidArgument(where + "battery " + std::to_string(s.battery()) +
                                     " is not a fraction up to 1 (negative: unknown)");
    }
    if (!InRange(s.latency_ms(), 0, kMaxSensorLatencyMs)) {
      return Status::InvalidArgument(where + "latency_ms " + std::to_string(s.latency_ms()) +
                                     " is not from 0 to 60000 (0: unknown)");
    }
    if (!InRange(s.packet_loss(), 0, 1)) {
      return Status::InvalidArgument(where + "packet_loss " + std::to_string(s.packet_loss()) +
                                     " is not a fraction from 0 to 1");
    }
    out.push_back(StatusOf(s, *segment));
  }
  return out;
}

std::vector<emotion::SensorStatus> SensorReportForDisplay(const SensorStatusReport& report) {
  std::vector<emotion::SensorStatus> out;
  for (const SensorStatus& s : report.sensors()) {
    if (out.size() == kMaxSensorStatuses) break;
    const std::optional<Segment> segment = SegmentFromName(s.segment());
    if (!segment) continue;
    emotion::SensorStatus r = StatusOf(s, *segment);
    if (r.sensor.size() > kMaxSensorKeyBytes) r.sensor.resize(kMaxSensorKeyBytes);
    if (!InRange(r.rate_hz, 0, kMaxSensorRateHz)) r.rate_hz = 0;
    if (!InRange(r.battery, 0, 1)) r.battery = -1;
    if (r.signal_dbm < -150 || r.signal_dbm > 50) r.signal_dbm = 0;
    if (!InRange(r.latency_ms, 0, kMaxSensorLatencyMs)) r.latency_ms = 0;
    if (!InRange(r.packet_loss, 0, 1)) r.packet_loss = -1;
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace emotion::v1

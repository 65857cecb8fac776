// The wire library's codecs (emotion/v1/codec.h), which the server, the agent, the rendering
// client and the portal all use: each domain value goes to the wire and back the same, and what
// comes in from the network is refused, with the field named, where the domain would not take it.
#include "emotion/v1/codec.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace emotion::v1 {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

bool Mentions(const Status& status, const std::string& text) {
  return status.message().find(text) != std::string::npos;
}

TEST_CASE("codec: a frame goes to the wire and back the same, a bad one is refused naming where") {
  emotion::Frame f;
  f.time_s = 1.25;
  for (std::size_t i = 0; i < kSegmentCount; ++i)
    f.pose[i] = RotZDeg(10.0 * static_cast<double>(i));
  PoseFrame wire;
  ToProto(42, f, &wire);
  CHECK(wire.sequence() == 42);
  CHECK(wire.sensor_time_s() == 1.25);
  Result<emotion::Frame> back = FrameFromProto(wire);
  REQUIRE(back.ok());
  CHECK(back->time_s == 1.25);
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    CHECK(GeodesicAngleDeg(back->pose[i], f.pose[i]) < 1e-3);
  }

  PoseFrame bad = wire;
  bad.mutable_segments(3)->set_w(kNaN);
  back = FrameFromProto(bad);
  REQUIRE_FALSE(back.ok());
  CHECK(Mentions(back.status(), "frame 42: segment " + std::string(SegmentName(kAllSegments[3]))));
  bad = wire;
  bad.mutable_segments()->RemoveLast();
  CHECK(Mentions(FrameFromProto(bad).status(), "has 9 segments"));
  for (double time : {-0.5, 2e6, static_cast<double>(kNaN)}) {
    bad = wire;
    bad.set_sensor_time_s(time);
    CHECK(Mentions(FrameFromProto(bad).status(), "frame 42: sensor time"));
  }
  // Within the renormalising tolerance, a quaternion a little off unit is taken as unit.
  bad = wire;
  bad.mutable_segments(0)->set_w(bad.segments(0).w() * 1.0005f);
  REQUIRE(FrameFromProto(bad).ok());
  CHECK(std::abs(glm::length(FrameFromProto(bad)->pose[0]) - 1.0) < 1e-9);
}

TEST_CASE("codec: a gate state goes to the wire and back, errors out of range are refused") {
  emotion::GateState gate;
  gate.milestone = 7;
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    gate.segments[i] = {static_cast<double>(i) * 3.5, i % 2 == 0, i != 4};
  }
  gate.all_within = true;
  gate.held_s = 0.75;
  gate.hold_progress = 0.5;
  gate.tried_s = 4;
  gate.tolerance_deg = 18;
  gate.hint = "raise your left arm about 20 degrees";
  GateState wire;
  ToProto(gate, &wire);
  Result<emotion::GateState> back = GateStateFromProto(wire);
  REQUIRE(back.ok());
  CHECK(back->milestone == 7);
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    CHECK(back->segments[i].error_deg == Approx(gate.segments[i].error_deg));
    CHECK(back->segments[i].within == gate.segments[i].within);
    CHECK(back->segments[i].weighed == gate.segments[i].weighed);
  }
  CHECK(back->all_within);
  CHECK(back->held_s == Approx(0.75));
  CHECK(back->hold_progress == Approx(0.5));
  CHECK(back->tried_s == Approx(4));
  CHECK(back->tolerance_deg == Approx(18));
  CHECK(back->hint == gate.hint);

  GateState bad = wire;
  bad.mutable_segments(2)->set_error_deg(181);
  CHECK(Mentions(GateStateFromProto(bad).status(), std::string(SegmentName(kAllSegments[2]))));
  bad = wire;
  bad.mutable_segments(2)->set_error_deg(kNaN);
  CHECK_FALSE(GateStateFromProto(bad).ok());
  bad = wire;
  bad.mutable_segments()->RemoveLast();
  CHECK(Mentions(GateStateFromProto(bad).status(), "9 segments"));
  // Numbers that make no sense read as unknown, not as a refusal.
  bad = wire;
  bad.set_held_s(-1);
  bad.set_tried_s(kNaN);
  bad.set_hold_progress(3);
  bad.set_tolerance_deg(400);
  back = GateStateFromProto(bad);
  REQUIRE(back.ok());
  CHECK(back->held_s == 0);
  CHECK(back->tried_s == 0);
  CHECK(back->hold_progress == 1);
  CHECK(back->tolerance_deg == 0);
}

TEST_CASE("codec: each coach event goes to the wire and back, an unknown kind is nothing") {
  using Kind = emotion::CoachEvent::Kind;
  for (Kind kind :
       {Kind::kMilestoneReached, Kind::kMilestoneCompleted, Kind::kFinished, Kind::kAssist}) {
    emotion::CoachEvent e{};
    e.kind = kind;
    e.milestone = kind == Kind::kFinished ? 0 : 5;
    e.time_s = 12.5;
    e.waited_s = kind == Kind::kMilestoneCompleted ? 2.25 : 0;
    e.skipped = kind == Kind::kMilestoneCompleted;
    e.hint = kind == Kind::kAssist ? "bend your right knee" : "";
    MilestoneEvent wire;
    ToProto(e, &wire);
    const std::optional<emotion::CoachEvent> back = CoachEventFromProto(wire);
    REQUIRE(back);
    CHECK(back->kind == kind);
    CHECK(back->milestone == e.milestone);
    CHECK(back->time_s == 12.5);
    CHECK(back->waited_s == e.waited_s);
    CHECK(back->skipped == e.skipped);
    CHECK(back->hint == e.hint);
  }
  MilestoneEvent unknown;
  unknown.set_kind(static_cast<MilestoneEvent::Kind>(99));
  CHECK_FALSE(CoachEventFromProto(unknown));
  MilestoneEvent odd;
  odd.set_kind(MilestoneEvent::KIND_REACHED);
  odd.set_session_time_s(-3);
  odd.set_waited_s(std::numeric_limits<double>::infinity());
  REQUIRE(CoachEventFromProto(odd));
  CHECK(CoachEventFromProto(odd)->time_s == 0);
  CHECK(CoachEventFromProto(odd)->waited_s == 0);
}

TEST_CASE("codec: a hint from the wire is cut to its bound at a character boundary") {
  CHECK(HintFromProto("short") == "short");
  // 159 ASCII bytes and then a two-byte character that would end past the bound: it goes whole.
  const std::string hint = std::string(kMaxHintBytes - 1, 'a') + "\xC3\xA9" + "tail";
  const std::string cut = HintFromProto(hint);
  CHECK(cut == std::string(kMaxHintBytes - 1, 'a'));
  MilestoneEvent assist;
  assist.set_kind(MilestoneEvent::KIND_ASSIST);
  assist.set_hint(hint);
  CHECK(CoachEventFromProto(assist)->hint == cut);
}

TEST_CASE(
    "codec: a heading correction goes to the wire and back, turns past the bound are refused") {
  emotion::HeadingCorrection turns{};
  for (std::size_t i = 0; i < kSegmentCount; ++i) turns[i] = -4.5 + static_cast<double>(i);
  HeadingCorrection wire;
  ToProto(turns, 3, &wire);
  CHECK(wire.milestone() == 3);
  Result<emotion::HeadingCorrection> back = HeadingCorrectionFromProto(wire);
  REQUIRE(back.ok());
  for (std::size_t i = 0; i < kSegmentCount; ++i) CHECK((*back)[i] == Approx(turns[i]));

  HeadingCorrection bad = wire;
  bad.set_segment_deg(6, 5.5f);
  CHECK(Mentions(HeadingCorrectionFromProto(bad).status(),
                 std::string(SegmentName(kAllSegments[6]))));
  bad = wire;
  bad.set_segment_deg(0, kNaN);
  CHECK_FALSE(HeadingCorrectionFromProto(bad).ok());
  bad = wire;
  bad.add_segment_deg(0);
  CHECK(Mentions(HeadingCorrectionFromProto(bad).status(), "11 turns"));
}

TEST_CASE(
    "codec: a sensor report goes to the wire and back, a server refuses what is out of range") {
  std::vector<emotion::SensorStatus> report(2);
  report[0] = {
      Segment::kPelvis, "slimevr:02:11:22:33:44:01/0", 99.5f, 0.8f, -60, 3.5f, 0.1f, 7, false};
  report[1] = {Segment::kShankR, "", 0, -1, 0, 0, 0, 0, true};
  SensorStatusReport wire;
  ToProto(report, &wire);
  CHECK(wire.sensors(1).segment() == "shank_r");
  auto back = SensorReportFromProto(wire);
  REQUIRE(back.ok());
  REQUIRE(back->size() == 2);
  for (std::size_t i = 0; i < 2; ++i) {
    CAPTURE(i);
    const emotion::SensorStatus& a = report[i];
    const emotion::SensorStatus& b = (*back)[i];
    CHECK(b.segment == a.segment);
    CHECK(b.sensor == a.sensor);
    CHECK(b.rate_hz == a.rate_hz);
    CHECK(b.battery == a.battery);
    CHECK(b.signal_dbm == a.signal_dbm);
    CHECK(b.latency_ms == a.latency_ms);
    CHECK(b.packet_loss == a.packet_loss);
    CHECK(b.dropped == a.dropped);
    CHECK(b.silent == a.silent);
  }

  struct Bad {
    void (*spoil)(SensorStatus&);
    const char* says;
  };
  for (const Bad& c :
       {Bad{[](SensorStatus& s) { s.set_segment("hand_l"); }, "\"hand_l\" is no segment"},
        Bad{[](SensorStatus& s) { s.set_sensor(std::string(65, 'x')); }, "at most 64 bytes"},
        Bad{[](SensorStatus& s) { s.set_rate_hz(-1); }, "rate_hz -1"},
        Bad{[](SensorStatus& s) { s.set_rate_hz(kNaN); }, "rate_hz"},
        Bad{[](SensorStatus& s) { s.set_battery(1.5f); }, "battery 1.5"},
        Bad{[](SensorStatus& s) { s.set_latency_ms(60001); }, "latency_ms 60001"},
        Bad{[](SensorStatus& s) { s.set_packet_loss(-0.5f); }, "packet_loss -0.5"}}) {
    CAPTURE(c.says);
    SensorStatusReport bad = wire;
    c.spoil(*bad.mutable_sensors(1));
    const auto refused = SensorReportFromProto(bad);
    REQUIRE_FALSE(refused.ok());
    CHECK(Mentions(refused.status(), "sensor report, entry 2: "));
    CHECK(Mentions(refused.status(), c.says));
  }
  SensorStatusReport many;
  for (int i = 0; i < 65; ++i) many.add_sensors()->set_segment("chest");
  CHECK(Mentions(SensorReportFromProto(many).status(), "at most 64 sensors"));
}

TEST_CASE("codec: a display takes what it can of any sensor report, the rest as unknown") {
  SensorStatusReport wire;
  auto add = [&](const std::string& segment) {
    SensorStatus* s = wire.add_sensors();
    s->set_segment(segment);
    s->set_sensor("key");
    s->set_rate_hz(100);
    s->set_battery(0.5f);
    s->set_signal_dbm(-70);
    s->set_latency_ms(4);
    s->set_packet_loss(0.25f);
    return s;
  };
  add("pelvis");
  add("tail");  // no segment: left out
  SensorStatus* odd = add("chest");
  odd->set_sensor(std::string(100, 'k'));
  odd->set_rate_hz(kNaN);
  odd->set_battery(3);
  odd->set_signal_dbm(400);
  odd->set_latency_ms(-2);
  odd->set_packet_loss(7);
  const std::vector<emotion::SensorStatus> shown = SensorReportForDisplay(wire);
  REQUIRE(shown.size() == 2);
  CHECK(shown[0].segment == Segment::kPelvis);
  CHECK(shown[0].rate_hz == 100);
  CHECK(shown[0].battery == 0.5f);
  CHECK(shown[0].signal_dbm == -70);
  CHECK(shown[0].latency_ms == 4);
  CHECK(shown[0].packet_loss == 0.25f);
  CHECK(shown[1].segment == Segment::kChest);
  CHECK(shown[1].sensor.size() == kMaxSensorKeyBytes);
  CHECK(shown[1].rate_hz == 0);
  CHECK(shown[1].battery < 0);
  CHECK(shown[1].signal_dbm == 0);
  CHECK(shown[1].latency_ms == 0);
  CHECK(shown[1].packet_loss < 0);
  // At most kMaxSensorStatuses, whatever comes.
  SensorStatusReport flood;
  for (int i = 0; i < 1000; ++i) flood.add_sensors()->set_segment("chest");
  CHECK(SensorReportForDisplay(flood).size() == kMaxSensorStatuses);
}

}  // namespace
}  // namespace emotion::v1

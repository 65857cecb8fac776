// MT Manager's .mtb logs (capture-agent/sources/xsens/mtb.h): logs written with the fake device's
// own Xbus encoder (fake_xbus_device.h, which shares no code with the agent), of each kind of
// Xsens output, with the garbage, broken frames, wraps and gaps a real line has; and real MTw
// orientations (OpenSim's OpenSense recording, tests/data/opensense-mtw) logged as MTData2, which
// `emotionctl take import --format mtb` must make into the take their text exports make.
#include "capture-agent/sources/xsens/mtb.h"

#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "capture-agent/pose/sensor_map.h"
#include "capture-agent/source_spec.h"
#include "emotion/take_file.h"
#include "fake_xbus_device.h"
#include "real_motion.h"
#include "recording_sink.h"
#include "shell.h"
#include "temp_dir.h"

namespace emotion::agent {
namespace {

using testing::FakeXbusDevice;
using testing::PutU16;
using testing::XbusFrame;
using Bytes = std::vector<std::uint8_t>;

void Append(Bytes& log, const Bytes& more) { log.insert(log.end(), more.begin(), more.end()); }

// A turn of `angle` radians about Z, as the float quaternion a device sends.
std::array<float, 4> TurnZ(double angle) {
  return {static_cast<float>(std::cos(angle / 2)), 0.0f, 0.0f,
          static_cast<float>(std::sin(angle / 2))};
}

Result<xbus::MtbLog> Parse(const Bytes& log) { return xbus::ParseMtb(log, "t.mtb"); }

Bytes Snapshot(std::uint32_t device, std::uint32_t frame, bool retransmitted) {
  return FakeXbusDevice::AwindaSnapshotPayload(device, frame, retransmitted);
}

TEST_CASE(
    "an .mtb log of an Xbus Master: its MTx in bus order, the counter past its wrap, "
    "garbage and a broken frame skipped") {
  const std::vector<std::uint32_t> ids = {0x00500A01, 0x00500A02, 0x00500A03};
  Bytes log = {0x13, 0x37, 'j', 'u', 'n', 'k'};
  Append(log, XbusFrame(0xFF, 0x3F));  // WakeUpAck, as MT Manager's log starts
  // A message longer than anything streamed (an Awinda station logs 0x98 of 15 410 bytes), with
  // bytes inside that read as a frame of data of their own: it is one message, not garbage.
  Bytes long_payload(3000, 0x5A);
  const Bytes inside = FakeXbusDevice::BusData(7, {TurnZ(0), TurnZ(0), TurnZ(0)});
  std::copy(inside.begin(), inside.end(), long_payload.begin() + 1000);
  Append(log, XbusFrame(1, 0x98, long_payload));
  Append(log,
         XbusFrame(0xFF, 0x0D, FakeXbusDevice::Configuration(0x00112233, 1152, 0, ids, {0, 0, 0})));
  Append(log, XbusFrame(0xFF, 0x11));  // GoToMeasurement's acknowledgement
  std::size_t sent = 0;
  for (std::uint32_t c = 65530; c <= 65545; ++c) {
    if (c == 65540) continue;  // a sample the master never sent
    std::vector<std::array<float, 4>> quats;
    for (std::size_t k = 0; k < ids.size(); ++k) quats.push_back(TurnZ(0.01 * c + 0.1 * k));
    Bytes frame = FakeXbusDevice::BusData(static_cast<std::uint16_t>(c & 0xFFFF), quats);
    if (c == 65535) {
      Bytes broken = frame;
      broken.back() ^= 0x01;  // its checksum: the frame is lost, the next one read
      Append(log, broken);
      Append(log, {0xFA, 0x00});  // and a stray preamble
    }
    Append(log, frame);
    ++sent;
  }
  auto parsed = Parse(log);
  REQUIRE(parsed.ok());
  CHECK(parsed->master_id == "00112233");
  CHECK(parsed->rate_hz == 100.0);
  CHECK(parsed->bad_checksums >= 1);  // the broken frame, and what the stray preamble began
  CHECK(parsed->skipped_bytes > 0);
  CHECK(parsed->snapshots.empty());
  REQUIRE(parsed->devices.size() == 3);
  CHECK(parsed->bus_ids == std::vector<std::uint32_t>{1, 2, 3});
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const MtExport& d = parsed->devices[k];
    INFO("bus id " << k + 1);
    CHECK(d.device_id == (k == 0 ? "00500A01" : k == 1 ? "00500A02" : "00500A03"));
    REQUIRE(d.counter.size() == sent);
    CHECK(d.counter.front() == 65530);
    CHECK(d.counter.back() == 65545);  // unwrapped: after 65535 comes 65536, not 0
    CHECK(d.missing == 1);
    for (std::size_t i = 0; i < d.counter.size(); ++i) {
      const Quat want(TurnZ(0.01 * static_cast<double>(d.counter[i]) + 0.1 * k)[0], 0, 0,
                      TurnZ(0.01 * static_cast<double>(d.counter[i]) + 0.1 * k)[3]);
      CHECK(GeodesicAngleRad(d.orientation[i], want) < 1e-5);
    }
  }
}

TEST_CASE(
    "an .mtb log of an MTi: MTData2 at the rate of its output configuration, a repeated "
    "sample and a broken quaternion left out") {
  Bytes log;
  Append(log, XbusFrame(0xFF, 0x0D,
                        FakeXbusDevice::Configuration(0x03601234, 1152, 0, {0x03601234}, {0})));
  Bytes output;  // the output configuration's acknowledgement: id, frequency pairs
  for (const auto& [id, hz] : {std::pair{0x1020, 400}, {0x1060, 400}, {0x2010, 400}}) {
    PutU16(output, static_cast<std::uint16_t>(id));
    PutU16(output, static_cast<std::uint16_t>(hz));
  }
  Append(log, XbusFrame(0xFF, 0xC1, output));
  for (std::uint16_t c : {10, 11, 12, 12, 13}) {
    Append(log, FakeXbusDevice::MtData2(c, c * 25u, TurnZ(c)));
  }
  Append(log, FakeXbusDevice::MtData2(14, 350, {1.5f, 0, 0, 0}));
  auto parsed = Parse(log);
  REQUIRE(parsed.ok());
  CHECK(parsed->rate_hz == 400.0);
  REQUIRE(parsed->devices.size() == 1);
  CHECK(parsed->bus_ids.front() == xbus::kMasterBid);
  CHECK(parsed->devices[0].device_id == "03601234");
  CHECK(parsed->devices[0].counter == std::vector<std::uint64_t>{10, 11, 12, 13});
  CHECK(parsed->out_of_order == 1);
  CHECK(parsed->bad_orientations == 1);
}

TEST_CASE(
    "an .mtb log of a single MTx: legacy MTData with its sample counter, the rate from "
    "the period and skip factor") {
  Bytes log;
  Append(log, XbusFrame(0xFF, 0x0D,
                        FakeXbusDevice::Configuration(0x00500B01, 1152, 1, {0x00500B01}, {0x1})));
  for (std::uint16_t c = 100; c < 105; ++c) {
    Append(log, FakeXbusDevice::LegacyMtData(c, TurnZ(0.1 * c)));
  }
  auto parsed = Parse(log);
  REQUIRE(parsed.ok());
  CHECK(parsed->rate_hz == 50.0);  // 115200 / 1152 / (1 + 1)
  REQUIRE(parsed->devices.size() == 1);
  CHECK(parsed->devices[0].counter == std::vector<std::uint64_t>{100, 101, 102, 103, 104});
}

TEST_CASE(
    "MTw's Awinda snapshots in an .mtb log are found by device and frame, a "
    "retransmission counted once, and not read as orientations") {
  Bytes log;
  Append(log, XbusFrame(0xFF, 0x0D,
                        FakeXbusDevice::Configuration(0x012102F3, 1152, 0, {0x00B4AAA1, 0x00B4AAA2},
                                                      {0, 0})));
  for (std::uint32_t f = 0; f < 10; ++f) {
    if (f != 4) Append(log, XbusFrame(1, 0x36, Snapshot(0x00B4AAA1, f, false)));
    if (f != 3) Append(log, XbusFrame(2, 0x36, Snapshot(0x00B4AAA2, f, false)));
  }
  Append(log, XbusFrame(2, 0x36, Snapshot(0x00B4AAA2, 3, true)));   // the missed one, later
  Append(log, XbusFrame(2, 0x36, Snapshot(0x00B4AAA2, 5, false)));  // one seen already
  auto parsed = Parse(log);
  REQUIRE_FALSE(parsed.ok());
  CHECK(parsed.status().code() == ErrorCode::kUnsupported);
  CHECK_THAT(parsed.status().message(),
             Catch::StartsWith("t.mtb: 2 MTw sent Awinda snapshots: 00B4AAA1 (bus id 1) frames "
                               "0..9, 1 missing, 0 retransmitted; 00B4AAA2 (bus id 2) frames 0..9, "
                               "0 missing, 1 retransmitted. Their orientation increments are not "
                               "read yet"));
}

TEST_CASE(
    "an .mtb log is read as a file: frames across the reader's pieces, garbage claiming "
    "long frames, a stray preamble near the end") {
  const std::vector<std::uint32_t> ids = {0x00500A01, 0x00500A02};
  Bytes log;
  Append(log,
         XbusFrame(0xFF, 0x0D, FakeXbusDevice::Configuration(0x00112233, 1152, 0, ids, {0, 0})));
  std::uint16_t c = 1;
  auto bus = [&] { return FakeXbusDevice::BusData(c++, {TurnZ(0.01 * c), TurnZ(0.02 * c)}); };
  Append(log, bus());
  // A long message that straddles the 64 KiB the reader is fed at a time, with a frame of data
  // inside it that is checksum-valid on its own: it is part of the message, not a message.
  const std::size_t straddle = 65536 - 1500;
  while (log.size() < straddle) Append(log, bus());
  Bytes long_payload(3000, 0x33);
  const Bytes inside = FakeXbusDevice::BusData(9999, {TurnZ(1), TurnZ(1)});
  std::copy(inside.begin(), inside.end(), long_payload.begin() + 200);
  Append(log, XbusFrame(1, 0x98, long_payload));
  const std::uint16_t after_long = c;
  for (int i = 0; i < 10; ++i) Append(log, bus());
  // Near the end a stray preamble claims more than is left; the frames after it are read. Then
  // garbage to the end whose every sixth byte claims a 65 535-byte frame.
  Append(log, {0xFA, 0x01, 0x98, 0xFF, 0x10, 0x00, 0x00});
  for (int i = 0; i < 3; ++i) Append(log, bus());
  for (int i = 0; i < 2000; ++i) Append(log, {0xFA, 0x00, 0x00, 0xFF, 0xFF, 0xFF});
  REQUIRE(log.size() > 65536 + 2000);
  auto parsed = Parse(log);
  REQUIRE(parsed.ok());
  REQUIRE(parsed->devices.size() == 2);
  const std::vector<std::uint64_t>& counters = parsed->devices[0].counter;
  CHECK(counters.size() == static_cast<std::size_t>(c - 1));  // every BusData, none invented
  CHECK(std::find(counters.begin(), counters.end(), 9999) == counters.end());
  CHECK(std::find(counters.begin(), counters.end(), after_long) != counters.end());
  CHECK(counters.back() == static_cast<std::uint64_t>(c - 1));
}

TEST_CASE("a bad .mtb log is refused naming the message and what is wrong with it") {
  const Bytes config = XbusFrame(
      0xFF, 0x0D,
      FakeXbusDevice::Configuration(0x00112233, 1152, 0, {0x00500A01, 0x00500A02}, {0, 0}));
  auto error = [](const Bytes& log) { return Parse(log).status().message(); };
  // Data before the Configuration: which device sent it is unknown.
  CHECK_THAT(error(FakeXbusDevice::MtData2(1, 100, TurnZ(0))),
             Catch::StartsWith("t.mtb: message 1 (MTData2") &&
                 Catch::Contains("from bus id 255): data before any Configuration"));
  // BusData that does not fit the two MTs the Configuration lists.
  Bytes short_bus = config;
  Append(short_bus, FakeXbusDevice::BusData(1, {TurnZ(0)}));
  CHECK_THAT(error(short_bus), Catch::StartsWith("t.mtb: message 2 (MTData") &&
                                   Catch::Contains("BusData has 18 bytes, 2 devices need 34"));
  // MTData2 from a bus id the Configuration does not have.
  Bytes stranger = config;
  Append(stranger, XbusFrame(5, 0x36, FakeXbusDevice::MtData2Payload(1, 100, TurnZ(0))));
  CHECK_THAT(error(stranger), Catch::Contains("from bus id 5): the Configuration lists 2 devices, "
                                              "none at this bus id"));
  // A Configuration whose size does not add up.
  Bytes cut = XbusFrame(0xFF, 0x0D, Bytes(120, 0));
  CHECK_THAT(error(cut), Catch::StartsWith("t.mtb: message 1 (Configuration") &&
                             Catch::Contains("Configuration has 120 bytes"));
  // Not a log at all, and a log with nothing to read.
  const std::string text = "PacketCounter\tQuat_q0\n";
  CHECK(error(Bytes(text.begin(), text.end())) ==
        "t.mtb: not an .mtb log: no Xbus message in its 22 bytes");
  CHECK(error(config) == "t.mtb: no orientation in its 1 messages");
  // A last frame cut off by the end of the file costs that frame only.
  Bytes truncated = config;
  Append(truncated, FakeXbusDevice::BusData(1, {TurnZ(0), TurnZ(1)}));
  const Bytes last = FakeXbusDevice::BusData(2, {TurnZ(0), TurnZ(1)});
  truncated.insert(truncated.end(), last.begin(), last.begin() + 10);
  auto parsed = Parse(truncated);
  REQUIRE(parsed.ok());
  CHECK(parsed->devices[0].counter.size() == 1);
}

// An Xbus Master's log of three MTx at 100 Hz, counters 1000 to 1049 but for 1020, which the
// master lost.
void WriteMasterLog(const std::string& path) {
  Bytes log;
  Append(log, XbusFrame(0xFF, 0x0D,
                        FakeXbusDevice::Configuration(
                            0x00112233, 1152, 0, {0x00500A01, 0x00500A02, 0x00500A03}, {0, 0, 0})));
  for (std::uint16_t c = 1000; c < 1050; ++c) {
    if (c == 1020) continue;
    Append(log, FakeXbusDevice::BusData(c, {TurnZ(0.01 * c), TurnZ(0.02 * c), TurnZ(0.03 * c)}));
  }
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(log.data()), static_cast<std::streamsize>(log.size()));
}

TEST_CASE("the agent's mtb source plays a log at its own rate with the live source's keys") {
  emotion::testing::TempDir dir;
  WriteMasterLog(dir.file("three.mtb"));
  auto source = MakeSource("mtb:" + dir.file("three.mtb") + ",speed=5", 1.0);
  REQUIRE(source.ok());
  CHECK((*source)->clock_speed() == 5.0);
  testing::RecordingSink sink;
  const auto started = std::chrono::steady_clock::now();
  REQUIRE((*source)->Start(sink).ok());
  REQUIRE(sink.WaitFor([&] {
    return !sink.notices_locked().empty() &&
           sink.notices_locked().back().find("finished") != std::string::npos;
  }));
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  (*source)->Stop();
  // 49 counters' span at 100 Hz, five times faster: about 0.1 s, never less.
  CHECK(elapsed >= 0.49 / 5 - 0.005);
  const auto sets = sink.sets();
  REQUIRE(sets.size() == 49);
  for (const auto& set : sets) {
    CHECK(set.complete);
    REQUIRE(set.samples.size() == 3);
    CHECK(set.samples[0].sensor == "xsens:00500A01");
    CHECK(set.samples[2].position == "xsens:bus3");
  }
  // The source time is the counter over the rate from the first: 1021 is 0.21 s, after the gap.
  CHECK(sets[20].samples[0].source_time_s == Approx(0.21));
  CHECK(GeodesicAngleRad(sets[20].samples[1].orientation,
                         Quat(TurnZ(0.02 * 1021)[0], 0, 0, TurnZ(0.02 * 1021)[3])) < 1e-5);
  // Without a map the bus positions go to the segments in canonical order, as for the hardware.
  SensorMap map;
  CHECK(map.Resolve(sets[0].samples[1]) == Segment::kChest);
}

TEST_CASE(
    "with MT Manager's map the mtb source names segments and leaves out what it does not "
    "place") {
  emotion::testing::TempDir dir;
  WriteMasterLog(dir.file("three.mtb"));
  std::ofstream(dir.file("map.txt")) << "# device segment\n00500A01 pelvis\n00500A03 thigh_l\n";
  auto source = MakeSource("mtb:" + dir.file("three.mtb") + ",map=" + dir.file("map.txt"), 100);
  REQUIRE(source.ok());
  testing::RecordingSink sink;
  REQUIRE((*source)->Start(sink).ok());
  REQUIRE(sink.WaitForSets(49));
  (*source)->Stop();
  const auto sets = sink.sets();
  CHECK(sets.front().complete);
  REQUIRE(sets.front().samples.size() == 2);
  SensorMap map;
  CHECK(map.Resolve(sets.front().samples[0]) == Segment::kPelvis);
  CHECK(map.Resolve(sets.front().samples[1]) == Segment::kThighL);
  REQUIRE_FALSE(sink.notices().empty());
  CHECK_THAT(sink.notices().front(),
             Catch::Contains("devices the map does not place, left out: 00500A02"));
  // Bad specs and files are refused naming them.
  CHECK_THAT(MakeSource("mtb:", 1).status().message(), Catch::Contains("mtb needs a file"));
  CHECK_THAT(MakeSource("mtb:" + dir.file("three.mtb") + ",pace=2", 1).status().message(),
             Catch::Contains("unknown option 'pace'"));
  CHECK_THAT(MakeSource("mtb:" + dir.file("none.mtb"), 1).status().message(),
             Catch::StartsWith("mtb: ") && Catch::Contains("none.mtb"));
  std::ofstream(dir.file("bad.txt")) << "00500A01 elbow\n";
  CHECK_THAT(MakeSource("mtb:" + dir.file("three.mtb") + ",map=" + dir.file("bad.txt"), 1)
                 .status()
                 .message(),
             Catch::Contains("bad.txt:1"));
}

// The OpenSense recording's MT Manager text exports, logged as an Awinda station logs MTw with
// quaternion output: a Configuration of the eight, the output configuration, then per packet
// counter one MTData2 per MTw that has it (counter, sample time fine, float quaternion).
Bytes LogOfExports(const std::vector<MtExport>& exports) {
  std::vector<std::uint32_t> ids;
  ids.reserve(exports.size());
  for (const MtExport& e : exports)
    ids.push_back(static_cast<std::uint32_t>(std::stoul(e.device_id, nullptr, 16)));
  Bytes log;
  Append(log, XbusFrame(0xFF, 0x0D,
                        FakeXbusDevice::Configuration(0x012005D6, 1152, 0, ids,
                                                      std::vector<std::uint32_t>(ids.size(), 0))));
  Bytes output;
  for (std::uint16_t id : {0x1020, 0x1060, 0x2010}) {
    PutU16(output, id);
    PutU16(output, 100);
  }
  Append(log, XbusFrame(0xFF, 0xC1, output));
  std::uint64_t first = UINT64_MAX, last = 0;
  for (const MtExport& e : exports) {
    first = std::min(first, e.counter.front());
    last = std::max(last, e.counter.back());
  }
  std::vector<std::size_t> next(exports.size(), 0);
  for (std::uint64_t c = first; c <= last; ++c) {
    for (std::size_t k = 0; k < exports.size(); ++k) {
      const MtExport& e = exports[k];
      if (next[k] == e.counter.size() || e.counter[next[k]] != c) continue;
      const Quat& q = e.orientation[next[k]++];
      const std::array<float, 4> f = {static_cast<float>(q.w), static_cast<float>(q.x),
                                      static_cast<float>(q.y), static_cast<float>(q.z)};
      Append(log,
             XbusFrame(static_cast<std::uint8_t>(k + 1), 0x36,
                       FakeXbusDevice::MtData2Payload(static_cast<std::uint16_t>(c & 0xFFFF),
                                                      static_cast<std::uint32_t>(c * 100), f)));
    }
  }
  return log;
}

TEST_CASE("emotionctl imports real MTw orientations from an .mtb log as from their text exports",
          "[mtmanager][real]") {
  const std::string mtw = emotion::testing::OpenSenseMtwDir();
  std::vector<MtExport> exports;
  for (const char* d : {"00B421E6", "00B421ED", "00B421EE", "00B421EF", "00B42268", "00B42279",
                        "00B4227C", "00B4227D"}) {
    const std::string path = mtw + "/MT_012005D6_009-001_" + d + ".txt";
    auto e = ParseMtManagerExport(emotion::testing::ReadFileText(path), path);
    REQUIRE(e.ok());
    exports.push_back(std::move(*e));
  }
  emotion::testing::TempDir dir;
  const Bytes log = LogOfExports(exports);
  std::ofstream(dir.file("walk.mtb"), std::ios::binary)
      .write(reinterpret_cast<const char*>(log.data()), static_cast<std::streamsize>(log.size()));
  const std::string ctl = EMOTIONCTL_PATH;
  const std::string map = " --map " + mtw + "/myIMUMappings.xml";
  const auto from_log =
      emotion::testing::RunShell(ctl + " take import --format mtb " + dir.file("walk.mtb") + " " +
                                 dir.file("log.take") + map + " 2>&1");
  INFO(from_log.out);
  REQUIRE(from_log.exit_code == 0);
  CHECK_THAT(from_log.out, Catch::StartsWith("MT Manager log: 6 sensors at 100 Hz, 2452 frames"));
  CHECK_THAT(from_log.out, Catch::Contains("  pelvis       00B42279: 2493 samples, packets "
                                           "472..2964, 0 missing"));
  CHECK_THAT(from_log.out, Catch::Contains("walk.mtb, bus id 4: device 00B421EF (calcn_r_imu) is "
                                           "on no segment of ours"));
  const auto from_text = emotion::testing::RunShell(ctl + " take import --format mtmanager " + mtw +
                                                    " " + dir.file("text.take") + map + " 2>&1");
  REQUIRE(from_text.exit_code == 0);
  auto a = ReadTakeFile(dir.file("log.take"));
  auto b = ReadTakeFile(dir.file("text.take"));
  REQUIRE(a.ok());
  REQUIRE(b.ok());
  REQUIRE(a->frames.size() == b->frames.size());
  CHECK(a->info.worn == b->info.worn);
  double worst = 0;
  for (std::size_t f = 0; f < a->frames.size(); ++f) {
    CHECK(a->frames[f].time_s == b->frames[f].time_s);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      worst = std::max(worst, GeodesicAngleRad(a->frames[f].pose[s], b->frames[f].pose[s]));
    }
  }
  CHECK(worst < 1e-5);  // the log's quaternions are float32
}

}  // namespace
}  // namespace emotion::agent

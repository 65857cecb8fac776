// The Xsens source against a fake device on a pseudo-terminal: the configuration sequence, ten MTx
// streaming, the link rate (raised with SetBaudrate and a Reset as the hardware takes it, refused,
// not taken after the reset, over Bluetooth, left raised by an earlier run; the fake's own rate
// behaviour), the bus order from the master's configuration, replies under another bus id, stale
// input and an Error left from streaming, an 8-byte DeviceID, corrupted bytes, a wrong checksum, a
// device that stops answering, MTData2 and legacy single devices (the skip factor), WakeUp
// handling, the device heading reset, and sample times from the device's counters (their wrap, and
// a device reopened that counts afresh).
#include "capture-agent/sources/xsens/xsens_source.h"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <mutex>
#include <sstream>
#include <thread>

#include "capture-agent/agent.h"
#include "capture-agent/commands/devices_command.h"
#include "emotion/take_file.h"
#include "fake_xbus_device.h"
#include "recording_sink.h"
#include "temp_dir.h"
#include "wait_until.h"

namespace emotion::agent {
namespace {

using testing::FakeXbusDevice;
using testing::RecordingSink;
using testing::WaitUntil;

std::vector<std::uint32_t> TenMtx() {
  std::vector<std::uint32_t> ids;
  for (std::uint32_t i = 0; i < 10; ++i) ids.push_back(0x00500100 + i);
  return ids;
}

XsensOptions FastOptions(const std::string& path) {
  XsensOptions o;
  o.path = path;
  o.step_timeout_ms = 300;
  o.retries = 2;
  return o;
}

// Quaternion for MT i in frame k: a rotation about Z by (i * 10 + k) degrees.
std::array<float, 4> TestQuat(int i, int k) {
  const double half = (i * 10 + k) * kRadPerDeg / 2;
  return {static_cast<float>(std::cos(half)), 0.f, 0.f, static_cast<float>(std::sin(half))};
}

std::vector<std::array<float, 4>> BusQuats(int k) {
  std::vector<std::array<float, 4>> q;
  q.reserve(10);
  for (int i = 0; i < 10; ++i) q.push_back(TestQuat(i, k));
  return q;
}

TEST_CASE("Xbus Master: configuration sequence for ten MTx", "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  CHECK(source.device_summary() == "Xbus Master 00100ABC with 10 MTx at 921600 baud");
  CHECK(device.in_measurement());

  const auto cmds = device.commands();
  std::vector<std::pair<int, int>> seq;  // (bid, mid)
  seq.reserve(cmds.size());
  for (const auto& c : cmds) seq.emplace_back(c.bid, c.mid);
  // InitBus, ReqConfiguration; per MT output mode, settings, data length; the period.
  auto bus_configuration = [] {
    std::vector<std::pair<int, int>> steps = {{0xFF, 0x02}, {0xFF, 0x0C}};
    for (int bid = 1; bid <= 10; ++bid)
      steps.insert(steps.end(), {{bid, 0xD0}, {bid, 0xD2}, {bid, 0x0A}});
    steps.emplace_back(0xFF, 0x04);
    return steps;
  };
  // GoToConfig, ReqDID, the bus configuration; ten MTx at 100 Hz do not fit in 115200 baud:
  // SetBaudrate, Reset, WakeUpAck, ReqBaudrate; the bus configuration again at the new rate;
  // GoToMeasurement.
  std::vector<std::pair<int, int>> expected = {{0xFF, 0x30}, {0xFF, 0x00}};
  const auto steps = bus_configuration();
  expected.insert(expected.end(), steps.begin(), steps.end());
  expected.insert(expected.end(), {{0xFF, 0x18}, {0xFF, 0x40}, {0xFF, 0x3F}, {0xFF, 0x18}});
  expected.insert(expected.end(), steps.begin(), steps.end());
  expected.emplace_back(0xFF, 0x10);
  CHECK(seq == expected);
  // Output mode orientation, quaternion float settings, 100 Hz, 921600 baud asked and confirmed.
  CHECK(cmds[4].data == std::vector<std::uint8_t>{0x00, 0x04});
  CHECK(cmds[5].data == std::vector<std::uint8_t>{0, 0, 0, 0});
  const std::size_t set = 2 + steps.size();
  CHECK(cmds[set - 1].data == std::vector<std::uint8_t>{0x04, 0x80});  // 1152
  CHECK(cmds[set].data == std::vector<std::uint8_t>{0x80});            // SetBaudrate 921600
  CHECK(cmds[set + 3].data.empty());                                   // ReqBaudrate
  // InitBusResults and the configuration agree: nothing said about the order.
  for (const auto& n : sink.notices()) CHECK(n.find("disagree") == std::string::npos);
  source.Stop();
}

TEST_CASE(
    "Ten MTx at 100 Hz from 115200 baud: SetBaudrate, Reset, WakeUp at the new rate, confirmed "
    "there, then measurement",
    "[xsens][baud]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  REQUIRE(device.baud() == 115200);
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  // The device moved to 921600 and the agent's end of the line with it; the bus fits.
  CHECK(device.baud() == 921600);
  CHECK(device.agent_baud() == 921600);
  CHECK(device.agent_stop_bits() == 2);
  CHECK(source.link_baud() == 921600);
  CHECK_FALSE(device.overflowed());
  CHECK(device.garbled() == 0);
  // One reset, its WakeUp answered in time: the device stayed in Config for the agent.
  CHECK(device.resets() == 1);
  CHECK(device.wake_ups_acknowledged() == 1);
  // Everything up to the Reset was heard at 115200, from the WakeUpAck on at 921600.
  const auto cmds = device.commands();
  const auto reset =
      std::find_if(cmds.begin(), cmds.end(), [](const auto& c) { return c.mid == 0x40; });
  REQUIRE(reset != cmds.end());
  CHECK(reset[-1].mid == 0x18);
  CHECK(reset[1].mid == 0x3F);
  for (auto c = cmds.begin(); c != cmds.end(); ++c) {
    INFO("command " << (c - cmds.begin()) << ", message id " << int(c->mid));
    CHECK(c->baud == (c <= reset ? 115200u : 921600u));
  }
  CHECK(cmds.back().mid == 0x10);
  // Said once, with the numbers.
  REQUIRE(sink.notices().size() == 1);
  CHECK_THAT(sink.notices()[0],
             Catch::Contains("10 MTx at 100 Hz need 16700 bytes/s (167-byte messages), more than "
                             "115200 baud 8N2 carries"));
  CHECK_THAT(sink.notices()[0],
             Catch::Contains("the device now talks at 921600 baud (SetBaudrate and Reset"));
  // The device streams at its new rate, and the agent reads it.
  for (int k = 0; k < 10; ++k) device.SendSample(BusQuats(k));
  REQUIRE(sink.WaitForSets(10));
  CHECK(TwistHeadingDeg(sink.sets()[9].samples[3].orientation) == Approx(39).margin(1e-3));
  CHECK(sink.dropped().empty());
}

TEST_CASE("A master that takes at most 460800 baud is raised to that", "[xsens][baud]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  device.AcceptBaudUpTo(460800);
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  CHECK(device.baud() == 460800);
  CHECK(device.agent_baud() == 460800);
  CHECK_FALSE(device.overflowed());
  CHECK(source.device_summary() == "Xbus Master 00100ABC with 10 MTx at 460800 baud");
}

TEST_CASE("A master that refuses SetBaudrate: Start fails naming the numbers and nothing streams",
          "[xsens][baud]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  device.AcceptBaudUpTo(0);
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  const Status s = source.Start(sink);
  REQUIRE_FALSE(s.ok());
  INFO(s.message());
  CHECK_THAT(
      s.message(),
      Catch::Contains("10 MTx at 100 Hz need 16700 bytes/s (167-byte messages), more than 115200 "
                      "baud 8N2 carries with 10 % to spare (9425 of 10473 bytes/s)"));
  CHECK_THAT(
      s.message(),
      Catch::Contains("SetBaudrate 921600 refused (error code 0x04), 460800 refused (error code "
                      "0x04) and 230400 refused (error code 0x04)"));
  CHECK_THAT(s.message(),
             Catch::Contains(
                 "not streaming output that would overflow the line; use period=2042 (56.4 Hz) "
                 "or at most 5 MTx"));
  CHECK_FALSE(device.in_measurement());
  for (const auto& c : device.commands()) CHECK(c.mid != 0x10);
  CHECK(device.baud() == 115200);
  CHECK(device.agent_baud() == 115200);

  // The period it names fits the line as it is: no SetBaudrate, and the bus streams.
  FakeXbusDevice again(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  again.AcceptBaudUpTo(0);
  XsensOptions slower = FastOptions(again.path());
  slower.period = 2042;
  XsensSource fits(slower);
  REQUIRE(fits.Start(sink).ok());
  for (const auto& c : again.commands()) CHECK(c.mid != 0x18);
  CHECK(again.in_measurement());
  CHECK_FALSE(again.overflowed());
}

TEST_CASE("A rate acknowledged but not taken after the Reset is undone, and the bus not streamed",
          "[xsens][baud]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  device.AcknowledgeBaudWithoutChange();
  RecordingSink sink;
  XsensOptions o = FastOptions(device.path());
  o.retries = 1;
  o.wake_ms = 200;
  XsensSource source(o);
  const Status s = source.Start(sink);
  REQUIRE_FALSE(s.ok());
  INFO(s.message());
  // Each rate: the device woke at 115200 while the agent listened at the new one, went on to
  // Measurement for want of a WakeUpAck, and was taken back to Config at 115200.
  CHECK_THAT(
      s.message(),
      Catch::Contains("SetBaudrate 921600 acknowledged, but after Reset no WakeUp came at 921600 "
                      "baud within 200 ms, 460800 acknowledged, but after Reset no WakeUp came"));
  CHECK_THAT(s.message(), Catch::Contains("not streaming output that would overflow the line"));
  CHECK(device.resets() == 3);
  CHECK(device.wake_ups_acknowledged() == 0);
  CHECK_FALSE(device.in_measurement());
  CHECK(device.agent_baud() == 115200);
  for (const auto& c : device.commands()) CHECK(c.mid != 0x10);
}

TEST_CASE("The fake Xbus Master changes rate only through a reset, as the hardware does",
          "[xsens][baud][fake]") {
  // What the agent did before it knew (xbus.md, "Link layer"): SetBaudrate, the port set to the
  // new rate, ReqBaudrate. The device is still at 115200 and hears noise.
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  const int fd = ::open(device.path().c_str(), O_RDWR | O_NOCTTY);
  REQUIRE(fd >= 0);
  auto speed = [&](speed_t s) {
    termios t;
    REQUIRE(tcgetattr(fd, &t) == 0);
    cfmakeraw(&t);
    cfsetispeed(&t, s);
    cfsetospeed(&t, s);
    REQUIRE(tcsetattr(fd, TCSANOW, &t) == 0);
  };
  // Sends a frame and reads what comes back within `ms`.
  auto exchange = [&](const std::vector<std::uint8_t>& frame, int ms) {
    if (!frame.empty())
      REQUIRE(::write(fd, frame.data(), frame.size()) == static_cast<ssize_t>(frame.size()));
    std::vector<std::uint8_t> got;
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
    while (std::chrono::steady_clock::now() < end) {
      pollfd p{fd, POLLIN, 0};
      if (poll(&p, 1, 10) > 0) {
        std::uint8_t buf[256];
        const ssize_t n = ::read(fd, buf, sizeof buf);
        if (n > 0) got.insert(got.end(), buf, buf + n);
      }
    }
    return got;
  };
  using testing::XbusFrame;
  speed(B115200);
  CHECK(exchange(XbusFrame(0xFF, 0x30), 100) == XbusFrame(0xFF, 0x31));
  CHECK(exchange(XbusFrame(0xFF, 0x18, {0x80}), 100) == XbusFrame(0xFF, 0x19));
  speed(B921600);
  CHECK(exchange(XbusFrame(0xFF, 0x18), 200).empty());  // unheard: no answer
  CHECK(device.garbled() == 1);
  speed(B115200);
  CHECK(exchange(XbusFrame(0xFF, 0x18), 100) == XbusFrame(0xFF, 0x19, {0x02}));  // still 115200
  // The reset: acknowledged at 115200, then WakeUp at 921600, which is noise at 115200.
  const std::vector<std::uint8_t> acked = exchange(XbusFrame(0xFF, 0x40), 200);
  REQUIRE(acked.size() == XbusFrame(0xFF, 0x41).size() + XbusFrame(0xFF, 0x3E).size());
  CHECK(std::equal(acked.begin(), acked.begin() + 5, XbusFrame(0xFF, 0x41).begin()));
  CHECK(std::all_of(acked.begin() + 5, acked.end(), [](std::uint8_t b) { return b == 0; }));
  // Not answered within 500 ms: the device goes to Measurement on its own.
  CHECK(WaitUntil([&] { return device.in_measurement(); }, std::chrono::milliseconds(2000)));
  CHECK(device.baud() == 921600);
  // At the new rate it is heard; a second reset there: WakeUp, answered at once, and the device
  // stays in Config.
  speed(B921600);
  CHECK(exchange(XbusFrame(0xFF, 0x30), 100) == XbusFrame(0xFF, 0x31));
  std::vector<std::uint8_t> woke = XbusFrame(0xFF, 0x41);
  const std::vector<std::uint8_t> wake_up = XbusFrame(0xFF, 0x3E);
  woke.insert(woke.end(), wake_up.begin(), wake_up.end());
  CHECK(exchange(XbusFrame(0xFF, 0x40), 150) == woke);
  exchange(XbusFrame(0xFF, 0x3F), 700);
  CHECK(device.wake_ups_acknowledged() == 1);
  CHECK_FALSE(device.in_measurement());
  CHECK(device.resets() == 2);
  ::close(fd);
}

TEST_CASE("negotiate=0 keeps the device's rate and refuses a bus that does not fit",
          "[xsens][baud]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  RecordingSink sink;
  Result<XsensOptions> o = ParseXsensOptions(device.path() + "?negotiate=0&timeout_ms=300");
  REQUIRE(o.ok());
  XsensSource source(*o);
  const Status s = source.Start(sink);
  REQUIRE_FALSE(s.ok());
  CHECK_THAT(s.message(), Catch::Contains("negotiate=0 keeps the device's rate"));
  for (const auto& c : device.commands()) CHECK(c.mid != 0x18);
}

TEST_CASE("A Bluetooth Xbus Master (rfcomm) is taken at 921600 and its rate left alone",
          "[xsens][baud]") {
  emotion::testing::TempDir dir;
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  device.TalkAt(921600);
  const std::string port = dir.file("rfcomm0");
  std::filesystem::create_symlink(device.path(), port);
  RecordingSink sink;
  XsensSource source(FastOptions(port));
  REQUIRE(source.Start(sink).ok());
  CHECK(source.device_summary() == "Xbus Master 00100ABC with 10 MTx at 921600 baud (Bluetooth)");
  CHECK(device.agent_baud() == 921600);
  for (const auto& c : device.commands()) CHECK(c.mid != 0x18);
  CHECK(device.garbled() == 0);
  CHECK_FALSE(device.overflowed());
  device.SendSample(BusQuats(1));
  REQUIRE(sink.WaitForSets(1));
}

TEST_CASE("A device an earlier run left at 921600 is found there", "[xsens][baud]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  device.TalkAt(921600);
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  CHECK(device.agent_baud() == 921600);
  CHECK(device.garbled() >= 1);                                  // GoToConfig at 115200 first
  for (const auto& c : device.commands()) CHECK(c.mid != 0x18);  // 921600 is enough already
  bool said = false;
  for (const auto& n : sink.notices())
    said |= n.find("answers at 921600 baud, not at 115200") != std::string::npos;
  CHECK(said);
}

TEST_CASE("A device answering at no rate fails naming each rate tried", "[xsens][baud]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  device.Ignore(0x30);
  RecordingSink sink;
  XsensOptions o = FastOptions(device.path());
  o.step_timeout_ms = 100;
  XsensSource source(o);
  const Status s = source.Start(sink);
  REQUIRE_FALSE(s.ok());
  CHECK_THAT(
      s.message(),
      Catch::Contains("no answer to GoToConfig (0x30) within 100 ms (2 attempts) at 115200 baud, "
                      "nor at 921600, 460800 and 230400 baud"));
}

TEST_CASE(
    "Xbus Master: bus positions come from its configuration when InitBusResults lists another "
    "order",
    "[xsens]") {
  std::vector<std::uint32_t> init_order = TenMtx();
  std::reverse(init_order.begin(), init_order.end());
  std::swap(init_order[0], init_order[4]);
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());  // bus order 00500100..109
  device.ListInInitBus(init_order);
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  bool said = false;
  for (const auto& n : sink.notices()) {
    said |= n.find(
                "InitBusResults and the Xbus Master's configuration disagree on the MTx "
                "(InitBusResults: 00500105 "
                "00500108") != std::string::npos &&
            n.find("configuration, in bus order: 00500100 00500101") != std::string::npos;
  }
  CHECK(said);
  // Block i of BusData is bus id i + 1, the configuration's i-th MT.
  device.SendSample(BusQuats(0));
  REQUIRE(sink.WaitForSets(1));
  const auto samples = sink.sets()[0].samples;
  REQUIRE(samples.size() == 10);
  for (int i = 0; i < 10; ++i) {
    char key[32];
    std::snprintf(key, sizeof key, "xsens:%08X", 0x00500100 + i);
    CHECK(samples[i].sensor == key);
    CHECK(samples[i].position == "xsens:bus" + std::to_string(i + 1));
    CHECK(TwistHeadingDeg(samples[i].orientation) == Approx(i * 10).margin(1e-3));
  }
  const auto sensors = source.sensors();
  REQUIRE(sensors.size() == 10);
  CHECK(sensors[0].id == "00500100");
  CHECK(sensors[0].position == "xsens:bus1");
}

TEST_CASE("A master that answers bus-device commands under its own bus id is configured",
          "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  device.AnswerFromBid(0xFF);
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  CHECK(device.in_measurement());
}

TEST_CASE(
    "Before GoToConfig the port's input is flushed, and an Error left from streaming does not stop "
    "it",
    "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  device.StreamingWithErrorInFlight();
  // Left in the port from before the agent opened it: a frame with a wrong checksum, an Error.
  std::vector<std::uint8_t> broken = FakeXbusDevice::BusData(7, BusQuats(0));
  broken[9] ^= 0x10;
  device.Write(broken);
  device.Write(testing::XbusFrame(0xFF, 0x42, {0x04}));
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  CHECK(device.in_measurement());
  // Flushed unread: nothing of it counted as a bad checksum.
  CHECK(sink.dropped().empty());
}

TEST_CASE("An MTi answering ReqDID with an 8-byte id is taken, and keyed by all 16 digits",
          "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kMtiMtData2);
  device.UseDeviceId64(0x0080000012345678ull);
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  CHECK(source.device_summary() == "MTi 0080000012345678 (MTData2) at 115200 baud");
  for (const auto& c : device.commands()) CHECK(c.mid != 0x18);  // MTData2 at 100 Hz fits 115200
  device.SendSample({TestQuat(2, 0)});
  REQUIRE(sink.WaitForSets(1));
  CHECK(sink.sets()[0].samples[0].sensor == "xsens:0080000012345678");
  const auto sensors = source.sensors();
  REQUIRE(sensors.size() == 1);
  CHECK(sensors[0].id_bytes == 8);
}

TEST_CASE("emotion-agent devices --source xsens: shows each id in the form the device gave it",
          "[xsens][devices]") {
  SECTION("an MTi-600 with an 8-byte DeviceID") {
    FakeXbusDevice device(FakeXbusDevice::Kind::kMtiMtData2);
    device.UseDeviceId64(0x0080000012345678ull);
    std::ostringstream out;
    REQUIRE(ListSourceDevices("xsens:" + device.path() + "?timeout_ms=300",
                              std::chrono::milliseconds(0), out)
                .ok());
    CHECK(out.str() == "xsens:" + device.path() +
                           ": MTi 0080000012345678 (MTData2) at 115200 baud\n"
                           "  0080000012345678 (8-byte DeviceID)  key xsens:0080000012345678\n");
  }
  SECTION("an Xbus Master's MTx with 4-byte ids, by bus position") {
    FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, {0x00500100, 0x00500101});
    std::ostringstream out;
    REQUIRE(ListSourceDevices("xsens:" + device.path() + "?timeout_ms=300",
                              std::chrono::milliseconds(0), out)
                .ok());
    CHECK(out.str() ==
          "xsens:" + device.path() +
              ": Xbus Master 00100ABC with 2 MTx at 115200 baud\n"
              "  bus 1  00500100 (4-byte DeviceID)  key xsens:00500100 or xsens:bus1\n"
              "  bus 2  00500101 (4-byte DeviceID)  key xsens:00500101 or xsens:bus2\n");
  }
}

TEST_CASE("A DeviceID of another length is refused saying what came", "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kMtiMtData2);
  device.UseDeviceIdBytes({1, 2, 3, 4, 5, 6});
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  const Status s = source.Start(sink);
  REQUIRE_FALSE(s.ok());
  CHECK_THAT(s.message(), Catch::Contains("DeviceID has 6 bytes; a device sends 4"));
}

TEST_CASE("Xbus Master: ten MTx stream with each sample keyed by device id and bus position",
          "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  for (int k = 0; k < 20; ++k)
    device.Write(FakeXbusDevice::BusData(static_cast<std::uint16_t>(k), BusQuats(k)));
  REQUIRE(sink.WaitForSets(20));
  const auto sets = sink.sets();
  for (int k = 0; k < 20; ++k) {
    REQUIRE(sets[k].samples.size() == 10);
    CHECK(sets[k].complete);
    for (int i = 0; i < 10; ++i) {
      const SensorSample& s = sets[k].samples[i];
      char key[32];
      std::snprintf(key, sizeof key, "xsens:%08X", 0x00500100 + i);
      CHECK(s.sensor == key);
      CHECK(s.position == "xsens:bus" + std::to_string(i + 1));
      CHECK(TwistHeadingDeg(s.orientation) == Approx(i * 10 + k).margin(1e-3));
    }
  }
  CHECK(sink.dropped().empty());
}

TEST_CASE("Xbus Master: corrupted bytes and a wrong checksum cost only their frame", "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  for (int k = 0; k < 30; ++k) {
    std::vector<std::uint8_t> frame =
        FakeXbusDevice::BusData(static_cast<std::uint16_t>(k), BusQuats(k));
    if (k == 10) frame[20] ^= 0x40;  // a flipped bit: the checksum no longer adds up
    if (k == 20) device.Write({0x13, 0xFA, 0x00, 0xFA, 0xFF, 0xFA});  // line noise before a frame
    device.Write(frame);
  }
  REQUIRE(sink.WaitForSets(29));
  // The frame after the noise and all the others arrive intact; only frame 10 is missing.
  const auto sets = sink.sets();
  REQUIRE(sets.size() == 29);
  CHECK(TwistHeadingDeg(sets[9].samples[0].orientation) == Approx(9).margin(1e-3));
  CHECK(TwistHeadingDeg(sets[10].samples[0].orientation) == Approx(11).margin(1e-3));
  CHECK(sink.dropped_for("xsens:" + device.path()) >= 1);
  const auto dropped = sink.dropped();
  CHECK_THAT(dropped.front(), Catch::Contains("bad checksum"));
}

TEST_CASE("Xbus Master: NaN and non-unit quaternions are dropped and counted per sensor",
          "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  auto q = BusQuats(0);
  q[2] = {NAN, 0, 0, 0};
  q[7] = {0.5f, 0.f, 0.f, 0.f};
  device.Write(FakeXbusDevice::BusData(1, q));
  REQUIRE(sink.WaitForSets(1));
  CHECK(sink.sets()[0].samples.size() == 8);
  CHECK(sink.dropped_for("xsens:00500102") == 1);
  CHECK(sink.dropped_for("xsens:00500107") == 1);
}

// Starts against a ten-MTx master that never answers `mid`; returns the failure and the device.
Status StartWithSilentStep(FakeXbusDevice& device, std::uint8_t mid) {
  device.Ignore(mid);
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  return source.Start(sink);
}

TEST_CASE("A device that stops answering fails Start naming the step", "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  Status s = StartWithSilentStep(device, 0x02);  // InitBus
  REQUIRE_FALSE(s.ok());
  CHECK_THAT(s.message(), Catch::Contains("no answer to InitBus (0x02) within 300 ms"));
  // It retried before giving up.
  int init_bus = 0;
  for (const auto& c : device.commands()) init_bus += c.mid == 0x02;
  CHECK(init_bus == 2);
}

TEST_CASE("A bus device that stops answering is named by its position", "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  Status s = StartWithSilentStep(device, 0x0A);  // ReqDataLength
  REQUIRE_FALSE(s.ok());
  CHECK_THAT(s.message(), Catch::Contains("ReqDataLength (0x0A) to bus device 1"));
}

// The agent's notices, for a test to wait on.
struct Notices {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<std::string> texts;
  std::function<void(const std::string&)> Sink() {
    return [this](const std::string& text) {
      std::lock_guard lock(mu);
      texts.push_back(text);
      cv.notify_all();
    };
  }
  // Waits until a notice containing `part` has come (after the first `skip` notices).
  bool WaitFor(const std::string& part, std::size_t skip = 0,
               std::chrono::seconds timeout = std::chrono::seconds(5)) {
    std::unique_lock lock(mu);
    return cv.wait_for(lock, timeout, [&] {
      for (std::size_t i = skip; i < texts.size(); ++i) {
        if (texts[i].find(part) != std::string::npos) return true;
      }
      return false;
    });
  }
  std::size_t count() {
    std::lock_guard lock(mu);
    return texts.size();
  }
};

std::unique_ptr<Agent> XsensAgent(const std::string& spool, XsensOptions source, Notices& notices) {
  AgentOptions options;
  options.spool_path = spool;
  options.notice = notices.Sink();
  auto agent = Agent::Create(std::move(options), std::make_unique<XsensSource>(std::move(source)),
                             SensorMap{});
  REQUIRE(agent.ok());
  return std::move(*agent);
}

TEST_CASE("A device that stops streaming is reported silent by sensor name", "[xsens][agent]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  emotion::testing::TempDir dir;
  Notices notices;
  auto agent = XsensAgent(dir.file("spool.take"), FastOptions(device.path()), notices);
  REQUIRE(agent->Start().ok());
  for (int k = 0; k < 20; ++k)
    device.Write(FakeXbusDevice::BusData(static_cast<std::uint16_t>(k), BusQuats(k)));
  // Then nothing: within the silence time and one report the agent names every sensor.
  CHECK(notices.WaitFor("sensor xsens:00500109 (right shank) is silent"));
  agent->Stop();
  CHECK(agent->frames_recorded() == 20);
  CHECK(agent->spool().last_sequence() == 20);
}

// Points `link` at `target`, replacing what it pointed at in one step (as udev replugging does).
void PointLink(const std::string& link, const std::string& target) {
  const std::string tmp = link + ".new";
  std::filesystem::remove(tmp);
  std::filesystem::create_symlink(target, tmp);
  std::filesystem::rename(tmp, link);
}

TEST_CASE(
    "An unplugged Xbus Master is reported, reopened at the same path and configured again, and "
    "frames go on",
    "[xsens][agent]") {
  emotion::testing::TempDir dir;
  const std::string port = dir.file("ttyUSB0");
  auto first = std::make_unique<FakeXbusDevice>(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  PointLink(port, first->path());
  XsensOptions options = FastOptions(port);
  options.reopen_min_ms = 20;
  options.reopen_max_ms = 100;
  Notices notices;
  auto agent = XsensAgent(dir.file("spool.take"), options, notices);
  REQUIRE(agent->Start().ok());
  for (int k = 0; k < 20; ++k)
    first->Write(FakeXbusDevice::BusData(static_cast<std::uint16_t>(k), BusQuats(k)));
  REQUIRE(WaitUntil([&] { return agent->frames_recorded() == 20; }));

  first->Unplug();
  CHECK(notices.WaitFor("the device is gone; recording goes on, and " + port + " is opened again"));
  CHECK_THAT(agent->StatusLine(),
             Catch::StartsWith("xsens:" + port + " (device lost, reopening) |"));
  const std::size_t before_replug = notices.count();
  // Plugged in again: a new device node, reached at the same path.
  FakeXbusDevice second(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  PointLink(port, second.path());
  REQUIRE(notices.WaitFor(
      "the device is back (Xbus Master 00100ABC with 10 MTx at 921600 baud), configured again",
      before_replug));
  CHECK(second.in_measurement());
  CHECK(second.baud() == 921600);
  std::vector<int> mids;
  for (const auto& c : second.commands()) {
    if (c.bid == 0xFF) mids.push_back(c.mid);
  }
  // GoToConfig ... GoToMeasurement, the rate raised again on the new device through a reset
  // (SetBaudrate, Reset, WakeUpAck, ReqBaudrate) and the bus configured again at it.
  CHECK(mids == std::vector<int>{0x30, 0x00, 0x02, 0x0C, 0x04, 0x18, 0x40, 0x3F, 0x18, 0x02, 0x0C,
                                 0x04, 0x10});
  CHECK_THAT(agent->StatusLine(), Catch::StartsWith("xsens:" + port + " |"));

  for (int k = 50; k < 70; ++k)
    second.Write(FakeXbusDevice::BusData(static_cast<std::uint16_t>(k), BusQuats(k)));
  REQUIRE(WaitUntil([&] { return agent->frames_recorded() == 40; }));
  agent->Stop();
  // The take goes on where it was: sequences 21..40 are the second device's frames.
  CHECK(agent->spool().last_sequence() == 40);
  Result<Take> take = ReadTakeFile(dir.file("spool.take"));
  REQUIRE(take.ok());
  REQUIRE(take->frames.size() == 40);
  CHECK(TwistHeadingDeg(take->frames[19].pose[0]) == Approx(19).margin(1e-3));
  CHECK(TwistHeadingDeg(take->frames[20].pose[0]) == Approx(50).margin(1e-3));
  CHECK(TwistHeadingDeg(take->frames[39].pose[0]) == Approx(69).margin(1e-3));
  CHECK(take->frames[20].time_s >= take->frames[19].time_s);
}

std::vector<double> SpoolTimes(const std::string& path) {
  Result<Take> take = ReadTakeFile(path);
  REQUIRE(take.ok());
  std::vector<double> times;
  for (const Frame& f : take->frames) times.push_back(f.time_s);
  return times;
}

double Seconds(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

TEST_CASE("Xbus Master: frame times follow the master's sample counter, across its wrap",
          "[xsens][agent][time]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  emotion::testing::TempDir dir;
  Notices notices;
  auto agent = XsensAgent(dir.file("spool.take"), FastOptions(device.path()), notices);
  REQUIRE(agent->Start().ok());
  // 65530..65535, then 0..9 after the wrap, two samples lost on the way, 12..15: all written at
  // once, far faster than the 100 Hz the counter says.
  std::vector<std::uint32_t> counts;
  for (std::uint32_t c = 65530; c < 65546; ++c) counts.push_back(c);
  for (std::uint32_t c = 65548; c < 65552; ++c) counts.push_back(c);
  for (std::size_t k = 0; k < counts.size(); ++k) {
    device.Write(FakeXbusDevice::BusData(static_cast<std::uint16_t>(counts[k] & 0xFFFF),
                                         BusQuats(static_cast<int>(k))));
  }
  REQUIRE(WaitUntil([&] { return agent->frames_recorded() == counts.size(); }));
  agent->Stop();
  const std::vector<double> times = SpoolTimes(dir.file("spool.take"));
  REQUIRE(times.size() == counts.size());
  for (std::size_t k = 0; k < counts.size(); ++k) {
    INFO("frame " << k << ", counter " << (counts[k] & 0xFFFF));
    CHECK(times[k] ==
          Approx((counts[k] - counts[0]) * 0.01).margin(1e-9));  // period 1152 / 115200 s
  }
}

TEST_CASE("Xbus Master reopened: its counter starts again and the take's time goes on, never back",
          "[xsens][agent][time]") {
  emotion::testing::TempDir dir;
  const std::string port = dir.file("ttyUSB0");
  auto first = std::make_unique<FakeXbusDevice>(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  first->CountFrom(30000);
  PointLink(port, first->path());
  XsensOptions options = FastOptions(port);
  options.reopen_min_ms = 20;
  options.reopen_max_ms = 100;
  Notices notices;
  auto agent = XsensAgent(dir.file("spool.take"), options, notices);
  REQUIRE(agent->Start().ok());
  const auto first_written = std::chrono::steady_clock::now();
  for (int k = 0; k < 20; ++k) first->SendSample(BusQuats(k));
  REQUIRE(WaitUntil([&] { return agent->frames_recorded() == 20; }));
  const auto first_recorded = std::chrono::steady_clock::now();

  first->Unplug();
  REQUIRE(notices.WaitFor("the device is gone"));
  const std::size_t before_replug = notices.count();
  FakeXbusDevice second(FakeXbusDevice::Kind::kXbusMaster, TenMtx());  // counts from 0
  PointLink(port, second.path());
  REQUIRE(notices.WaitFor("the device is back", before_replug));
  const auto second_written = std::chrono::steady_clock::now();
  for (int k = 0; k < 20; ++k)
    CHECK(second.SendSample(BusQuats(50 + k)) == static_cast<std::uint64_t>(k));
  REQUIRE(WaitUntil([&] { return agent->frames_recorded() == 40; }));
  const auto second_recorded = std::chrono::steady_clock::now();
  agent->Stop();

  const std::vector<double> times = SpoolTimes(dir.file("spool.take"));
  REQUIRE(times.size() == 40);
  CHECK(times[0] == 0);
  for (std::size_t k = 1; k < 40; ++k) {
    INFO("frame " << k);
    if (k != 20) CHECK(times[k] - times[k - 1] == Approx(0.01).margin(1e-9));
  }
  // Across the gap the take moves on by the wall time between the two frames, which lies
  // between what the test saw of them.
  const double gap = times[20] - times[19];
  CHECK(gap >= 0.01);
  CHECK(gap >= Seconds(second_written - first_recorded));
  CHECK(gap <= Seconds(second_recorded - first_written));
}

TEST_CASE("MTi with MTData2: sample times from SampleTimeFine, across its wrap", "[xsens][time]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kMtiMtData2);
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  // 2.5 ms apart in 10 kHz ticks, wrapping at 2^32 after the third; the packet counter stands
  // still, so only SampleTimeFine can give these times.
  for (std::uint32_t k = 0; k < 8; ++k)
    device.Write(FakeXbusDevice::MtData2(7, 4294966800u + 250u * k, TestQuat(0, 0)));
  REQUIRE(sink.WaitForSets(8));
  const auto sets = sink.sets();
  for (std::size_t k = 1; k < 8; ++k) {
    INFO("sample " << k);
    CHECK(sets[k].samples[0].source_time_s - sets[k - 1].samples[0].source_time_s ==
          Approx(0.025).margin(1e-9));
    CHECK(sets[k].samples[0].clock_epoch == sets[0].samples[0].clock_epoch);
  }
}

TEST_CASE("A legacy MTx: sample times from its sample counter at the configured period",
          "[xsens][time]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kMtxLegacy);
  device.CountFrom(65534);
  RecordingSink sink;
  XsensOptions options = FastOptions(device.path());
  options.period = 2304;  // 50 Hz
  XsensSource source(options);
  REQUIRE(source.Start(sink).ok());
  for (int k = 0; k < 4; ++k) device.SendSample({TestQuat(0, k)});  // 65534, 65535, 0, 1
  REQUIRE(sink.WaitForSets(4));
  const auto sets = sink.sets();
  for (std::size_t k = 1; k < 4; ++k) {
    CHECK(sets[k].samples[0].source_time_s - sets[k - 1].samples[0].source_time_s ==
          Approx(0.02).margin(1e-9));
  }
}

TEST_CASE("Stop ends the reopening of a device that does not come back", "[xsens]") {
  emotion::testing::TempDir dir;
  const std::string port = dir.file("ttyUSB0");
  auto device = std::make_unique<FakeXbusDevice>(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  PointLink(port, device->path());
  XsensOptions options = FastOptions(port);
  options.reopen_min_ms = 20;
  options.reopen_max_ms = 60000;  // a long wait, which Stop must cut short
  RecordingSink sink;
  XsensSource source(options);
  REQUIRE(source.Start(sink).ok());
  device->Unplug();
  REQUIRE(sink.WaitFor([&] {
    for (const auto& n : sink.notices_locked()) {
      if (n.find("cannot open") != std::string::npos) return true;
    }
    return false;
  }));
  CHECK(source.Trouble() == "device lost, reopening");
  CHECK_FALSE(source.ResetDeviceHeading().ok());
  const auto before = std::chrono::steady_clock::now();
  source.Stop();
  CHECK(std::chrono::steady_clock::now() - before < std::chrono::seconds(2));
}

TEST_CASE("WakeUp is acknowledged during configuration", "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  device.SendWakeUpFirst();
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  bool acked = false;
  for (const auto& c : device.commands()) acked |= c.mid == 0x3F;
  CHECK(acked);
}

TEST_CASE("MTi with MTData2: quaternion and packet counter and sample time", "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kMtiMtData2);
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  CHECK(source.device_summary() == "MTi 0360123F (MTData2) at 115200 baud");
  const auto cmds = device.commands();
  REQUIRE(cmds.size() >= 3);
  CHECK(cmds[2].mid == 0xC0);
  // Quaternion 0x2010 at 100 Hz first.
  CHECK(std::vector<std::uint8_t>(cmds[2].data.begin(), cmds[2].data.begin() + 4) ==
        std::vector<std::uint8_t>{0x20, 0x10, 0x00, 0x64});
  for (int k = 0; k < 5; ++k)
    device.Write(FakeXbusDevice::MtData2(static_cast<std::uint16_t>(k), 100u * k, TestQuat(3, k)));
  REQUIRE(sink.WaitForSets(5));
  const auto sets = sink.sets();
  CHECK(sets[4].samples[0].sensor == "xsens:0360123F");
  CHECK(TwistHeadingDeg(sets[4].samples[0].orientation) == Approx(34).margin(1e-3));
}

TEST_CASE("MTw's Awinda snapshots are counted against each MTw and said once, not played",
          "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kMtiMtData2);
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  for (std::uint32_t f = 10; f < 13; ++f) {
    device.Write(testing::XbusFrame(0xFF, 0x36,
                                    FakeXbusDevice::AwindaSnapshotPayload(0x00B4AAA1, f, f == 12)));
    device.Write(testing::XbusFrame(0xFF, 0x36,
                                    FakeXbusDevice::AwindaSnapshotPayload(0x00B4AAA2, f, false)));
  }
  // A quaternion after them still streams.
  device.Write(FakeXbusDevice::MtData2(1, 100, TestQuat(3, 1)));
  REQUIRE(sink.WaitForSets(1));
  CHECK(sink.sets()[0].samples[0].sensor == "xsens:0360123F");
  CHECK(sink.dropped_for("xsens:00B4AAA1") == 3);
  CHECK(sink.dropped_for("xsens:00B4AAA2") == 3);
  CHECK(sink.dropped_for("xsens:0360123F") == 0);
  const auto dropped = sink.dropped();
  CHECK(std::count(dropped.begin(), dropped.end(),
                   "xsens:00B4AAA1: Awinda snapshot (frame 10), not an orientation") == 1);
  std::size_t told = 0;
  for (const std::string& n : sink.notices()) {
    if (n.find("Awinda snapshots") == std::string::npos) continue;
    ++told;
    CHECK_THAT(n, Catch::Contains("MTw 00B4AAA1"));
    CHECK_THAT(n, Catch::Contains("--format mtmanager"));
  }
  CHECK(told == 1);
}

TEST_CASE("A single MTx without MTData2 falls back to legacy MTData", "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kMtxLegacy);
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  CHECK(source.device_summary() == "MT 00500A1B (MTData) at 115200 baud");
  bool counter_on = false;
  for (const auto& c : device.commands()) {
    if (c.mid == 0xD2) counter_on = c.data == std::vector<std::uint8_t>{0, 0, 0, 1};
  }
  CHECK(counter_on);
  device.Write(FakeXbusDevice::LegacyMtData(7, TestQuat(1, 2)));
  REQUIRE(sink.WaitForSets(1));
  CHECK(TwistHeadingDeg(sink.sets()[0].samples[0].orientation) == Approx(12).margin(1e-3));
}

TEST_CASE("A single legacy MT gets SetOutputSkipFactor 0, so a stored 0xFFFF does not silence it",
          "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kMtxLegacy);  // stored skip factor 0xFFFF
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  const auto cmds = device.commands();
  const auto skip =
      std::find_if(cmds.begin(), cmds.end(), [](const auto& c) { return c.mid == 0xD4; });
  REQUIRE(skip != cmds.end());
  CHECK(skip->bid == 0xFF);
  CHECK(skip->data == std::vector<std::uint8_t>{0, 0});
  CHECK(std::find_if(skip, cmds.end(), [](const auto& c) { return c.mid == 0x10; }) !=
        cmds.end());  // before measuring
  // The device sends every sample of its own now.
  for (int k = 0; k < 3; ++k) device.SendSample({TestQuat(0, k)});
  REQUIRE(sink.WaitForSets(3));
}

TEST_CASE("Heading reset is sent to every MT on the bus", "[xsens]") {
  FakeXbusDevice device(FakeXbusDevice::Kind::kXbusMaster, TenMtx());
  RecordingSink sink;
  XsensSource source(FastOptions(device.path()));
  REQUIRE(source.Start(sink).ok());
  REQUIRE(source.ResetDeviceHeading().ok());
  // The fake acknowledges each; wait until it has seen all ten.
  auto count = [&] {
    int n = 0;
    for (const auto& c : device.commands())
      n += c.mid == 0xA4 && c.data == std::vector<std::uint8_t>{0, 1};
    return n;
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (count() < 10 && std::chrono::steady_clock::now() < deadline) {
    // Give the fake's poll loop something to wake it; data frames are harmless here.
    device.Write(FakeXbusDevice::BusData(0, BusQuats(0)));
    sink.WaitForSets(sink.sets().size() + 1);
  }
  CHECK(count() == 10);
}

TEST_CASE("Xsens spec options are parsed and checked", "[xsens]") {
  auto o = ParseXsensOptions("/dev/ttyUSB3?baud=921600&stopbits=1&timeout_ms=250&mode=legacy");
  REQUIRE(o.ok());
  CHECK(o->path == "/dev/ttyUSB3");
  CHECK(o->baud == 921600);
  CHECK(o->stop_bits == 1);
  CHECK(o->step_timeout_ms == 250);
  CHECK(o->mode == XsensOptions::Mode::kLegacy);
  auto reopen = ParseXsensOptions("/dev/ttyUSB0?reopen_ms=100&reopen_max_ms=2000");
  REQUIRE(reopen.ok());
  CHECK(reopen->reopen_min_ms == 100);
  CHECK(reopen->reopen_max_ms == 2000);
  CHECK(ParseXsensOptions("/dev/ttyUSB0?reopen_ms=3000")->reopen_max_ms == 5000);
  CHECK(ParseXsensOptions("/dev/ttyUSB0?reopen_ms=8000")->reopen_max_ms ==
        8000);  // never below the first wait
  CHECK(ParseXsensOptions("/dev/ttyUSB0?wake_ms=500")->wake_ms == 500);
  CHECK(ParseXsensOptions("/dev/ttyUSB0")->wake_ms == 2000);
  CHECK_FALSE(ParseXsensOptions("/dev/ttyUSB0?wake_ms=10").ok());
  CHECK_FALSE(ParseXsensOptions("/dev/ttyUSB0?reopen_ms=0").ok());
  CHECK_FALSE(ParseXsensOptions("/dev/ttyUSB0?baud=fast").ok());
  CHECK_FALSE(ParseXsensOptions("/dev/ttyUSB0?parity=odd").ok());
  CHECK_FALSE(ParseXsensOptions("").ok());
}

TEST_CASE("A port that does not exist fails Start with the path", "[xsens]") {
  RecordingSink sink;
  XsensSource source(FastOptions("/dev/emotion-no-such-port"));
  Status s = source.Start(sink);
  REQUIRE_FALSE(s.ok());
  CHECK_THAT(s.message(), Catch::Contains("/dev/emotion-no-such-port"));
}

}  // namespace
}  // namespace emotion::agent

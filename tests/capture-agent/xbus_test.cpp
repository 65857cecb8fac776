// The Xbus codec against the protocol document's known-good frames and hand-built payloads.
#include "capture-agent/sources/xsens/xbus.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "fake_xbus_device.h"

namespace emotion::agent {
namespace {

using testing::PutFloat;
using testing::PutU16;
using testing::PutU32;
using testing::XbusFrame;
using Bytes = std::vector<std::uint8_t>;

std::vector<xbus::Message> ReadAll(xbus::FrameReader& r) {
  std::vector<xbus::Message> out;
  while (auto m = r.Next()) out.push_back(*m);
  return out;
}

TEST_CASE("Encode produces the documented command frames", "[xbus]") {
  CHECK(xbus::Encode(0xFF, xbus::kReqDid) == Bytes{0xFA, 0xFF, 0x00, 0x00, 0x01});
  CHECK(xbus::Encode(0xFF, xbus::kGoToConfig) == Bytes{0xFA, 0xFF, 0x30, 0x00, 0xD1});
  CHECK(xbus::Encode(0xFF, xbus::kGoToMeasurement) == Bytes{0xFA, 0xFF, 0x10, 0x00, 0xF1});
  CHECK(xbus::Encode(0xFF, xbus::kWakeUpAck) == Bytes{0xFA, 0xFF, 0x3F, 0x00, 0xC2});
  CHECK(xbus::Encode(0xFF, xbus::kInitBus) == Bytes{0xFA, 0xFF, 0x02, 0x00, 0xFF});
  const Bytes heading = {0x00, 0x01}, alignment = {0x00, 0x04};
  CHECK(xbus::Encode(0xFF, xbus::kResetOrientation, heading) ==
        Bytes{0xFA, 0xFF, 0xA4, 0x02, 0x00, 0x01, 0x5A});
  CHECK(xbus::Encode(0xFF, xbus::kResetOrientation, alignment) ==
        Bytes{0xFA, 0xFF, 0xA4, 0x02, 0x00, 0x04, 0x57});
}

TEST_CASE("Extended lengths round-trip through encoder and reader", "[xbus]") {
  Bytes payload(300);
  for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<std::uint8_t>(i * 7);
  const Bytes frame = xbus::Encode(0x01, 0x0D, payload);
  REQUIRE(frame[3] == 0xFF);
  CHECK(frame == XbusFrame(0x01, 0x0D, payload));  // the test-side encoder agrees
  xbus::FrameReader r;
  r.Feed(frame);
  auto all = ReadAll(r);
  REQUIRE(all.size() == 1);
  CHECK(all[0].bid == 0x01);
  CHECK(all[0].data == payload);
}

TEST_CASE("The reader resynchronises after garbage and a wrong checksum", "[xbus]") {
  xbus::FrameReader r;
  Bytes stream = {0x00, 0x13, 0xFA, 0xFA, 0x42};  // noise, including stray preambles
  Bytes good1 = XbusFrame(0xFF, 0x31);
  Bytes broken = XbusFrame(0xFF, 0x01, {1, 2, 3, 4});
  broken.back() ^= 0x55;  // wrong checksum
  Bytes good2 = XbusFrame(0xFF, 0x01, {0, 0x10, 0x0A, 0xBC});
  for (const Bytes* b : {&good1, &broken, &good2})
    stream.insert(stream.end(), b->begin(), b->end());
  // Deliver one byte at a time, as a slow port would.
  std::vector<xbus::Message> got;
  for (std::uint8_t byte : stream) {
    r.Feed(std::span<const std::uint8_t>(&byte, 1));
    while (auto m = r.Next()) got.push_back(*m);
  }
  REQUIRE(got.size() == 2);
  CHECK(got[0].mid == 0x31);
  CHECK(got[1].mid == 0x01);
  CHECK(xbus::ReadU32(got[1].data.data()) == 0x00100ABC);
  CHECK(r.bad_checksums() >= 1);
  CHECK(r.skipped_bytes() > 0);
}

TEST_CASE("A length beyond what a device sends is not trusted", "[xbus]") {
  xbus::FrameReader r;
  Bytes stream = {0xFA, 0xFF, 0x32, 0xFF, 0xFF, 0xF0};  // claims 65520 bytes
  const Bytes good = XbusFrame(0xFF, 0x11);
  stream.insert(stream.end(), good.begin(), good.end());
  r.Feed(stream);
  auto all = ReadAll(r);
  REQUIRE(all.size() == 1);
  CHECK(all[0].mid == 0x11);
  CHECK(r.oversized() == 1);
}

TEST_CASE("MTData2: the example frame's counter and sample time", "[xbus]") {
  // FA FF 36 31 | 10 20 02 DF C5 | 10 60 04 00 45 9D A0 | 40 20 0C acc | 80 20 0C gyr |
  // E0 20 04 00 00 00 81 | checksum (xbus.md; acc and gyr values are ours).
  Bytes d = {0x10, 0x20, 0x02, 0xDF, 0xC5, 0x10, 0x60, 0x04,
             0x00, 0x45, 0x9D, 0xA0, 0x40, 0x20, 0x0C};
  for (float f : {0.1f, -0.2f, 9.81f}) PutFloat(d, f);
  d.insert(d.end(), {0x80, 0x20, 0x0C});
  for (float f : {0.01f, 0.02f, -0.03f}) PutFloat(d, f);
  d.insert(d.end(), {0xE0, 0x20, 0x04, 0x00, 0x00, 0x00, 0x81});
  const Bytes frame = XbusFrame(0xFF, 0x36, d);
  REQUIRE(frame[3] == 0x31);
  xbus::FrameReader r;
  r.Feed(frame);
  auto m = r.Next();
  REQUIRE(m);
  Result<xbus::OrientationSample> s = xbus::ParseMtData2(m->data);
  REQUIRE(s.ok());
  CHECK(*s->counter == 0xDFC5);
  CHECK(*s->sample_time_fine == 0x00459DA0u);
  CHECK_FALSE(s->orientation.has_value());
}

TEST_CASE("MTData2 quaternions in every precision", "[xbus]") {
  const double w = 0.5, x = -0.5, y = 0.5, z = 0.5;
  SECTION("float32") {
    Bytes d = {0x20, 0x10, 0x10};
    for (double c : {w, x, y, z}) PutFloat(d, static_cast<float>(c));
    auto s = xbus::ParseMtData2(d);
    REQUIRE(s.ok());
    CHECK(s->orientation->x == Approx(x));
  }
  SECTION("fixed 12.20") {
    Bytes d = {0x20, 0x11, 0x10};
    for (double c : {w, x, y, z})
      PutU32(d, static_cast<std::uint32_t>(static_cast<std::int32_t>(c * 1048576)));
    auto s = xbus::ParseMtData2(d);
    REQUIRE(s.ok());
    CHECK(s->orientation->w == Approx(w));
    CHECK(s->orientation->x == Approx(x));
  }
  SECTION("fixed 16.32") {
    Bytes d = {0x20, 0x12, 0x18};
    for (double c : {w, x, y, z}) {
      const double integer = std::floor(c);
      PutU32(d, static_cast<std::uint32_t>((c - integer) * 4294967296.0));
      PutU16(d, static_cast<std::uint16_t>(static_cast<std::int16_t>(integer)));
    }
    auto s = xbus::ParseMtData2(d);
    REQUIRE(s.ok());
    CHECK(s->orientation->x == Approx(x));
    CHECK(s->orientation->z == Approx(z));
  }
  SECTION("double") {
    Bytes d = {0x20, 0x13, 0x20};
    for (double c : {w, x, y, z}) {
      std::uint64_t bits;
      std::memcpy(&bits, &c, 8);
      PutU32(d, static_cast<std::uint32_t>(bits >> 32));
      PutU32(d, static_cast<std::uint32_t>(bits));
    }
    auto s = xbus::ParseMtData2(d);
    REQUIRE(s.ok());
    CHECK(s->orientation->y == Approx(y));
  }
}

TEST_CASE("MTData2 items that run past the end or have the wrong size are refused", "[xbus]") {
  CHECK_FALSE(xbus::ParseMtData2(Bytes{0x20, 0x10, 0x10, 0x00}).ok());
  CHECK_FALSE(xbus::ParseMtData2(Bytes{0x10, 0x20, 0x03, 0, 0, 0}).ok());
  CHECK_FALSE(xbus::ParseMtData2(Bytes{0x10, 0x20}).ok());
  // An unknown item is skipped by its size.
  Bytes d = {0x70, 0x10, 0x02, 0xAA, 0xBB, 0x10, 0x20, 0x02, 0x00, 0x07};
  auto s = xbus::ParseMtData2(d);
  REQUIRE(s.ok());
  CHECK(*s->counter == 7);
}

TEST_CASE("BusData splits into one block per MT", "[xbus]") {
  std::vector<xbus::LegacyLayout> layouts(3, *xbus::LegacyLayout::From(0x0004, 0));
  Bytes d;
  PutU16(d, 513);
  for (int i = 0; i < 3; ++i)
    for (float c : {1.0f, 0.0f, 0.0f, static_cast<float>(i)}) PutFloat(d, c);
  auto bus = xbus::ParseBusData(d, layouts);
  REQUIRE(bus.ok());
  CHECK(bus->counter == 513);
  REQUIRE(bus->devices.size() == 3);
  CHECK(bus->devices[2].orientation->z == Approx(2.0));
  d.pop_back();
  auto short_bus = xbus::ParseBusData(d, layouts);
  REQUIRE_FALSE(short_bus.ok());
  CHECK_THAT(short_bus.status().message(), Catch::Contains("49 bytes"));
}

TEST_CASE("Legacy layouts size their fields from mode and settings", "[xbus]") {
  CHECK(xbus::LegacyLayout::From(0x0004, 0x1)->BlockBytes() == 18);       // Xsens' default
  CHECK(xbus::LegacyLayout::From(0x0006, 0x0)->BlockBytes() == 16 + 36);  // calibrated + quat
  CHECK(xbus::LegacyLayout::From(0x0006, 0x70)->BlockBytes() == 16);      // acc, gyr, mag omitted
  CHECK(xbus::LegacyLayout::From(0x0004, 0x300)->BlockBytes() == 32);     // doubles
  CHECK_FALSE(xbus::LegacyLayout::From(0x4000, 0).ok());                  // raw
  CHECK_FALSE(xbus::LegacyLayout::From(0x0004, 0x4).ok());                // Euler
  // The quaternion sits after temperature and calibrated data.
  auto layout = *xbus::LegacyLayout::From(0x0007, 0x71);
  Bytes d;
  PutFloat(d, 25.0f);
  for (float c : {0.0f, 1.0f, 0.0f, 0.0f}) PutFloat(d, c);
  PutU16(d, 99);
  auto s = xbus::ParseLegacyBlock(d, layout);
  REQUIRE(s.ok());
  CHECK(s->orientation->x == Approx(1.0));
  CHECK(*s->counter == 99);
}

TEST_CASE("Device id lists are bounded to ten", "[xbus]") {
  Bytes d;
  for (std::uint32_t i = 0; i < 11; ++i) PutU32(d, 0x00500000 + i);
  CHECK_FALSE(xbus::ParseDeviceIds(d).ok());
  d.resize(40);
  CHECK(xbus::ParseDeviceIds(d)->size() == 10);
  CHECK_FALSE(xbus::ParseDeviceIds(Bytes{1, 2, 3}).ok());
  CHECK(xbus::IsXbusMaster(0x00100ABC));
  CHECK_FALSE(xbus::IsXbusMaster(0x00500ABC));
}

TEST_CASE("DeviceID: 4 bytes, or 8 as the MTi-600 series sends, nothing else", "[xbus]") {
  auto four = xbus::ParseDeviceId(Bytes{0x00, 0x10, 0x0A, 0xBC});
  REQUIRE(four.ok());
  CHECK(four->Hex() == "00100ABC");
  CHECK(xbus::IsXbusMaster(*four));
  auto eight = xbus::ParseDeviceId(Bytes{0x00, 0x80, 0x00, 0x00, 0x12, 0x34, 0x56, 0x78});
  REQUIRE(eight.ok());
  CHECK(eight->bytes == 8);
  CHECK(eight->value == 0x0080000012345678ull);
  CHECK(eight->Hex() == "0080000012345678");
  // The master test is for 4-byte ids: these bits of a 64-bit id mean something else.
  CHECK_FALSE(xbus::IsXbusMaster(*xbus::ParseDeviceId(Bytes{0, 0, 0, 0, 0x00, 0x10, 0x0A, 0xBC})));
  for (std::size_t n : {0u, 3u, 5u, 6u, 9u}) {
    auto bad = xbus::ParseDeviceId(Bytes(n, 0x11));
    REQUIRE_FALSE(bad.ok());
    CHECK_THAT(bad.status().message(),
               Catch::Contains("DeviceID has " + std::to_string(n) + " bytes"));
  }
}

// A Configuration payload as xbus.md lays it out, with `ids` in bus order.
Bytes ConfigurationOf(std::uint32_t master, const std::vector<std::uint32_t>& ids) {
  Bytes d;
  PutU32(d, master);
  PutU16(d, 1152);
  d.resize(96, 0);  // skip, syncin, date, time, reserved
  PutU16(d, static_cast<std::uint16_t>(ids.size()));
  for (std::uint32_t id : ids) {
    PutU32(d, id);
    PutU16(d, 16);
    PutU16(d, 0x0004);
    PutU32(d, 0);
    d.resize(d.size() + 8, 0);
  }
  return d;
}

TEST_CASE("Configuration: the master, then 20 bytes per MT in bus order", "[xbus]") {
  const Bytes d = ConfigurationOf(0x00100ABC, {0x00500105, 0x00500101, 0x00500103});
  REQUIRE(d.size() == 98 + 60);
  auto c = xbus::ParseConfiguration(d);
  REQUIRE(c.ok());
  CHECK(c->master_id == 0x00100ABC);
  CHECK(c->period == 1152);
  REQUIRE(c->devices.size() == 3);
  CHECK(c->devices[0].device_id == 0x00500105);
  CHECK(c->devices[2].device_id == 0x00500103);
  CHECK(c->devices[1].data_length == 16);
  CHECK(c->devices[1].output_mode == 0x0004);
  // Ten MTs make 298 bytes: an extended-length message.
  std::vector<std::uint32_t> ten;
  for (std::uint32_t i = 0; i < 10; ++i) ten.push_back(0x00500100 + i);
  const Bytes frame = XbusFrame(0xFF, 0x0D, ConfigurationOf(0x00100ABC, ten));
  xbus::FrameReader r;
  r.Feed(frame);
  auto m = r.Next();
  REQUIRE(m);
  CHECK(xbus::ParseConfiguration(m->data)->devices.size() == 10);
}

TEST_CASE("Configuration: sizes that do not add up, and more than ten MTs, are refused", "[xbus]") {
  Bytes cut = ConfigurationOf(0x00100ABC, {0x00500100, 0x00500101});
  cut.pop_back();
  auto short_one = xbus::ParseConfiguration(cut);
  REQUIRE_FALSE(short_one.ok());
  CHECK_THAT(short_one.status().message(), Catch::Contains("137 bytes; 2 devices need 138"));
  Bytes claims = ConfigurationOf(0x00100ABC, {0x00500100});
  claims[97] = 2;  // says two, carries one
  CHECK_FALSE(xbus::ParseConfiguration(claims).ok());
  std::vector<std::uint32_t> eleven(11, 0x00500100);
  auto many = xbus::ParseConfiguration(ConfigurationOf(0x00100ABC, eleven));
  REQUIRE_FALSE(many.ok());
  CHECK_THAT(many.status().message(), Catch::Contains("11 devices"));
  CHECK_FALSE(xbus::ParseConfiguration(Bytes(97, 0)).ok());
}

TEST_CASE("The serial line: bytes a second, bytes a message, SetBaudrate codes", "[xbus]") {
  // Ten MTx at 100 Hz (xbus.md): 16 700 B/s against about 10 470 at 115200 8N2.
  CHECK(xbus::WireBytes(2 + 16 * 10) == 167);
  CHECK(xbus::WireBytes(254) == 259);
  CHECK(xbus::WireBytes(298) == 305);  // extended length
  CHECK(xbus::LineBytesPerSecond(115200, 2) == Approx(10472.7).epsilon(1e-4));
  CHECK(xbus::LineBytesPerSecond(115200, 1) == Approx(11520));
  CHECK(xbus::LineBytesPerSecond(921600, 2) > 167 * 100);
  CHECK(*xbus::BaudrateCode(921600) == 0x80);
  CHECK(*xbus::BaudrateCode(460800) == 0x00);
  CHECK(*xbus::BaudrateCode(230400) == 0x01);
  CHECK(*xbus::BaudrateCode(115200) == 0x02);
  CHECK(*xbus::BaudrateCode(4800) == 0x0B);
  CHECK_FALSE(xbus::BaudrateCode(100000));
  CHECK(*xbus::BaudrateFromCode(0x80) == 921600);
  CHECK_FALSE(xbus::BaudrateFromCode(0x0A));
  CHECK(xbus::Encode(0xFF, xbus::kSetBaudrate, Bytes{0x80}) == XbusFrame(0xFF, 0x18, {0x80}));
}

}  // namespace
}  // namespace emotion::agent

// libFuzzer target: arbitrary bytes through the Xbus frame reader and every payload parser.
// Build with -DEMOTION_FUZZ=ON (clang); docs/capture-agent.md, "Fuzzing".
#include <cstddef>
#include <cstdint>
#include <span>

#include "capture-agent/sources/xsens/xbus.h"

namespace xbus = emotion::agent::xbus;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  xbus::FrameReader reader;
  // Feed in two pieces, as a serial port splits reads anywhere.
  const std::size_t half = size / 2;
  reader.Feed(std::span<const std::uint8_t>(data, half));
  std::vector<xbus::Message> messages;
  while (auto m = reader.Next()) messages.push_back(*m);
  reader.Feed(std::span<const std::uint8_t>(data + half, size - half));
  while (auto m = reader.Next()) messages.push_back(*m);

  // Payload parsers straight on the input, and on every message found.
  const std::vector<xbus::LegacyLayout> ten(
      10, *xbus::LegacyLayout::From(xbus::kOutputModeOrientation, 0));
  auto parse_all = [&](std::span<const std::uint8_t> payload) {
    (void)xbus::ParseMtData2(payload);
    (void)xbus::ParseBusData(payload, ten);
    (void)xbus::ParseDeviceIds(payload);
    if (auto id = xbus::ParseDeviceId(payload); id.ok()) (void)id->Hex();
    (void)xbus::ParseConfiguration(payload);
    (void)xbus::ParseLegacyBlock(payload, *xbus::LegacyLayout::From(0x0807, 0x1));
    if (payload.size() >= 6) {
      // Any mode and settings the bytes name, as a device might acknowledge them.
      auto layout = xbus::LegacyLayout::From(xbus::ReadU16(payload.data()),
                                             xbus::ReadU32(payload.data() + 2));
      if (layout.ok()) (void)xbus::ParseLegacyBlock(payload.subspan(6), *layout);
    }
  };
  parse_all(std::span<const std::uint8_t>(data, size));
  for (const xbus::Message& m : messages) {
    parse_all(m.data);
    (void)xbus::DescribeError(m);
  }
  return 0;
}

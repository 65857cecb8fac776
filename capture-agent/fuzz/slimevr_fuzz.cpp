// libFuzzer target: arbitrary datagrams through the SlimeVR parser, bundles included.
// Build with -DEMOTION_FUZZ=ON (clang); docs/capture-agent.md, "Fuzzing".
#include <cstddef>
#include <cstdint>
#include <span>

#include "capture-agent/sources/slimevr/slimevr.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto packets = emotion::agent::slimevr::Parse(std::span<const std::uint8_t>(data, size));
  if (packets.ok()) {
    for (const auto& p : *packets) {
      if (const auto* h = std::get_if<emotion::agent::slimevr::Handshake>(&p.body))
        (void)h->MacText(), (void)h->HasMac();
    }
  }
  return 0;
}

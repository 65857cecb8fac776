// libFuzzer target: arbitrary bytes as an MT Manager .mtb log (capture-agent/sources/xsens/mtb.h).
// What is read must keep the promises ParseMtb makes. Build with -DEMOTION_FUZZ=ON (clang);
// docs/capture-agent.md, "Fuzzing".
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "capture-agent/sources/xsens/mtb.h"

namespace xbus = emotion::agent::xbus;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto log = xbus::ParseMtb(std::span<const std::uint8_t>(data, size), "fuzz.mtb");
  if (!log.ok()) return 0;
  if (log->devices.empty() || log->devices.size() != log->bus_ids.size()) std::abort();
  if (!(log->rate_hz > 0 && log->rate_hz <= 2000)) std::abort();
  for (const emotion::MtExport& d : log->devices) {
    if (d.counter.empty() || d.counter.size() != d.orientation.size()) std::abort();
    for (std::size_t i = 1; i < d.counter.size(); ++i) {
      if (d.counter[i] <= d.counter[i - 1]) std::abort();
    }
    for (const emotion::Quat& q : d.orientation) {
      const double norm = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
      if (!(std::abs(norm - 1.0) < 1e-6)) std::abort();
    }
  }
  (void)xbus::DescribeSnapshots(log->snapshots);
  return 0;
}

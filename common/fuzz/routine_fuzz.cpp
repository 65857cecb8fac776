// libFuzzer target: arbitrary bytes as a routine file (docs/routine-format.md). A routine that
// parses must give a usable routine: milestones with finite, positive settings.
// Build with -DEMOTION_FUZZ=ON (clang); docs/take-format.md, "Fuzzing".
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "emotion/routine.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto routine = emotion::ParseRoutine(text, "fuzz.routine");
  if (routine.ok()) {
    if (routine->id.empty() || !std::isfinite(routine->rate_hz) || routine->rate_hz <= 0) {
      std::abort();
    }
  }
  return 0;
}

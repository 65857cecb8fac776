// libFuzzer target: arbitrary bytes as a take file, as one frame block, and as take CSV. A take
// that decodes is encoded again and must decode to the same frames (docs/take-format.md).
// Build with -DEMOTION_FUZZ=ON (clang); docs/take-format.md, "Fuzzing".
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "emotion/take_csv.h"
#include "emotion/take_file.h"

namespace {

void RequireSameFrames(const emotion::Take& a, const emotion::Take& b) {
  if (a.frames.size() != b.frames.size()) std::abort();
  for (std::size_t i = 0; i < a.frames.size(); ++i) {
    const emotion::Frame& x = a.frames[i];
    const emotion::Frame& y = b.frames[i];
    if (x.time_s != y.time_s || x.milestone != y.milestone) std::abort();
    for (std::size_t s = 0; s < x.pose.size(); ++s) {
      if (x.pose[s].w != y.pose[s].w || x.pose[s].x != y.pose[s].x || x.pose[s].y != y.pose[s].y ||
          x.pose[s].z != y.pose[s].z) {
        std::abort();
      }
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);

  emotion::TakeReadReport report;
  auto take = emotion::DecodeTake(bytes, &report);
  if (take.ok()) {
    auto again = emotion::DecodeTake(emotion::EncodeTake(*take));
    if (!again.ok()) std::abort();  // what was read must be writable and readable
    RequireSameFrames(*take, *again);
  }
  (void)emotion::DecodeFrameBlock(bytes);
  (void)emotion::DecodeFrameBlock(bytes, 1e9);

  emotion::TakeInfo info;
  info.routine = "fuzz";
  info.rate_hz = 100;
  (void)emotion::TakeFromCsv(bytes, info);
  return 0;
}

// libFuzzer target: arbitrary text as take CSV (`emotionctl take import`). A take the reader
// accepts is written as CSV again and must read back to the same frames, and is written as BVH
// (the exporter, which has no reader) without a fault. docs/take-format.md, "Fuzzing".
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "emotion/take_bvh.h"
#include "emotion/take_csv.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  emotion::TakeInfo info;
  info.routine = "fuzz";
  info.rate_hz = 100;
  auto take = emotion::TakeFromCsv(text, info);
  if (!take.ok()) return 0;
  auto again = emotion::TakeFromCsv(emotion::TakeToCsv(*take), info);
  if (!again.ok() || again->frames.size() != take->frames.size()) std::abort();
  for (std::size_t i = 0; i < take->frames.size(); ++i) {
    const emotion::Frame& x = take->frames[i];
    const emotion::Frame& y = again->frames[i];
    if (x.time_s != y.time_s || x.milestone != y.milestone) std::abort();
    for (std::size_t s = 0; s < x.pose.size(); ++s) {
      if (x.pose[s].w != y.pose[s].w || x.pose[s].x != y.pose[s].x || x.pose[s].y != y.pose[s].y ||
          x.pose[s].z != y.pose[s].z) {
        std::abort();
      }
    }
  }
  const std::string bvh = emotion::TakeToBvh(*take);
  if (bvh.find("MOTION") == std::string::npos) std::abort();
  return 0;
}

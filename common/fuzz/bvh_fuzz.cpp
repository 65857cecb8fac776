// libFuzzer target: arbitrary text as a BVH file (`emotionctl take import --format bvh`), with
// the skeleton found by the joint names and with the CMU map, and as a skeleton map file. A take
// the import makes must pass the checks every take file's frames pass (ValidateFrame), with times
// k / rate. Low rates keep each input's take small. docs/take-format.md, "Fuzzing".
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "emotion/bvh_import.h"

namespace {

void RequireValid(const emotion::Result<emotion::Take>& take, double rate_hz) {
  if (!take.ok()) return;
  if (take->frames.empty() || take->frames.size() > emotion::kMaxImportedFrames) std::abort();
  double previous = 0;
  for (std::size_t k = 0; k < take->frames.size(); ++k) {
    emotion::Frame frame = take->frames[k];
    if (frame.time_s != static_cast<double>(k) / rate_hz) std::abort();
    if (!emotion::ValidateFrame(frame, previous).ok()) std::abort();
    previous = frame.time_s;
  }
  if (!emotion::ValidateInfo(take->info).ok()) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  (void)emotion::ParseBvhSkeletonMap(text, "fuzz.map");

  emotion::BvhImportOptions options;
  options.rate_hz = 10;
  options.info.recorded_at = "2026-12-23T10:00:00Z";
  emotion::BvhImportReport report;
  RequireValid(emotion::TakeFromBvh(text, "fuzz.bvh", options, &report), options.rate_hz);

  options.skeleton = *emotion::BuiltInBvhSkeleton("cmu");
  options.rate_hz = 3;
  RequireValid(emotion::TakeFromBvh(text, "fuzz.bvh", options), options.rate_hz);
  return 0;
}

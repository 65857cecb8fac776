// libFuzzer target: arbitrary text as an OpenSense orientations file (`emotionctl take import
// --format opensense`). A take the reader accepts must pass the checks every take file's frames
// pass (ValidateFrame, ValidateInfo), and written out again (TakeToOpenSense) must read back to
// the same times, worn segments and rate, and orientations within 1e-9 rad. docs/take-format.md,
// "Fuzzing".
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "emotion/take_opensense.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  emotion::TakeInfo info;
  info.routine = "fuzz";
  info.recorded_at = "2026-12-23T10:00:00Z";
  emotion::OpenSenseImportReport report;
  auto take = emotion::TakeFromOpenSense(text, "fuzz.sto", info, &report);
  if (!take.ok()) return 0;
  if (take->frames.size() > emotion::kMaxOpenSenseFrames ||
      report.imus.size() != take->info.worn.Count()) {
    std::abort();
  }
  if (!emotion::ValidateInfo(take->info).ok()) std::abort();
  double previous = 0;
  for (emotion::Frame frame : take->frames) {
    if (!emotion::ValidateFrame(frame, previous).ok()) std::abort();
    previous = frame.time_s;
  }

  auto again = emotion::TakeFromOpenSense(emotion::TakeToOpenSense(*take), "again.sto", info);
  if (!again.ok() || again->frames.size() != take->frames.size()) std::abort();
  if (again->info.worn != take->info.worn || again->info.rate_hz != take->info.rate_hz)
    std::abort();
  for (std::size_t i = 0; i < take->frames.size(); ++i) {
    const emotion::Frame& x = take->frames[i];
    const emotion::Frame& y = again->frames[i];
    if (x.time_s != y.time_s) std::abort();
    for (std::size_t s = 0; s < x.pose.size(); ++s) {
      if (!(emotion::GeodesicAngleRad(x.pose[s], y.pose[s]) < 1e-9)) std::abort();
    }
  }
  return 0;
}

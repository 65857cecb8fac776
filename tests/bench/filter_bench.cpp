// The orientation filter (emotion/orientation_filter.h) on raw samples of the built-in sun
// salutation's expert take (raw_imu.h: every segment, 100 Hz, with noise and a gyroscope bias),
// beside the bare integration of the same increments, the least any host-side orientation costs,
// as the baseline of the same run. An Awinda station's twenty MTw at 100 Hz ask for 2000 updates
// a second. Figures and the command: docs/benchmarks.md, "Orientation filter".
#include <benchmark/benchmark.h>

#include <vector>

#include "emotion/orientation_filter.h"
#include "emotion/routine.h"
#include "raw_imu.h"

namespace {

using namespace emotion;

const std::vector<std::vector<testing::RawImuSample>>& Samples() {
  static const auto samples = [] {
    auto sun = BuiltinRoutine("sun-salutation");
    if (!sun.ok()) std::abort();
    const Take take = MakeExpertTake(*sun);
    std::vector<std::vector<testing::RawImuSample>> out;
    for (Segment s : kAllSegments)
      out.push_back(testing::RawImuOf(take, s, testing::RawImuNoise{}));
    return out;
  }();
  return samples;
}

void BM_OrientationFilter(benchmark::State& state) {
  const auto& samples = Samples();
  std::int64_t updates = 0;
  for (auto _ : state) {
    for (const auto& sensor : samples) {
      OrientationFilter filter;
      for (const testing::RawImuSample& s : sensor) filter.Update(s.dq, s.dv, s.field, 0.01);
      benchmark::DoNotOptimize(filter.orientation());
      updates += static_cast<std::int64_t>(sensor.size());
    }
  }
  state.SetItemsProcessed(updates);
}

void BM_IncrementsOnly(benchmark::State& state) {
  const auto& samples = Samples();
  std::int64_t updates = 0;
  for (auto _ : state) {
    for (const auto& sensor : samples) {
      Quat q = Identity();
      for (const testing::RawImuSample& s : sensor) q = glm::normalize(q * s.dq);
      benchmark::DoNotOptimize(q);
      updates += static_cast<std::int64_t>(sensor.size());
    }
  }
  state.SetItemsProcessed(updates);
}

BENCHMARK(BM_OrientationFilter)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_IncrementsOnly)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();

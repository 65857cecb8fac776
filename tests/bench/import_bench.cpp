// Takes in from outside: the CMU sun salutation's BVH (3.7 MB, 4956 frames at 120 Hz; issue 25:
// under a second) imported to a 100 Hz take, beside the same take's CSV read back, the simplest
// text import there is, as the baseline of the same run. Figures and the command:
// docs/benchmarks.md, "Takes in".
#include <benchmark/benchmark.h>

#include <fstream>
#include <sstream>
#include <string>

#include "emotion/bvh_import.h"
#include "emotion/take_csv.h"

namespace {

using namespace emotion;

const std::string& CmuBvh() {
  static const std::string text = [] {
    std::ifstream in(EMOTION_CMU_144_30_BVH, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    if (s.str().empty()) std::abort();
    return s.str();
  }();
  return text;
}

BvhImportOptions CmuOptions() {
  BvhImportOptions o;
  o.skeleton = *BuiltInBvhSkeleton("cmu");
  return o;
}

void BM_BvhImport(benchmark::State& state) {
  const BvhImportOptions options = CmuOptions();
  for (auto _ : state) {
    auto take = TakeFromBvh(CmuBvh(), "144_30.bvh", options);
    if (!take.ok()) std::abort();
    benchmark::DoNotOptimize(take->frames.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * CmuBvh().size()));
}

void BM_CsvImportOfTheSameTake(benchmark::State& state) {
  const std::string csv = TakeToCsv(*TakeFromBvh(CmuBvh(), "144_30.bvh", CmuOptions()));
  for (auto _ : state) {
    auto take = TakeFromCsv(csv, TakeInfo{});
    if (!take.ok()) std::abort();
    benchmark::DoNotOptimize(take->frames.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * csv.size()));
}

BENCHMARK(BM_BvhImport)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CsvImportOfTheSameTake)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();

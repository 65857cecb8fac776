// Takes in from outside: the CMU sun salutation's BVH (3.7 MB, 4956 frames at 120 Hz; issue 25:
// under a second) imported to a 100 Hz take, and OpenSense's eight MTw exports (2.6 MB of MT
// Manager text, issue 26) made into one take, each beside the same take's CSV read back, the
// simplest text import there is, as the baseline of the same run. Figures and the command:
// docs/benchmarks.md, "Takes in".
#include <benchmark/benchmark.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "emotion/authoring.h"
#include "emotion/bvh_import.h"
#include "emotion/mtmanager_import.h"
#include "emotion/take_csv.h"

namespace {

using namespace emotion;

std::string ReadOrDie(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  if (s.str().empty()) std::abort();
  return s.str();
}

const std::string& CmuBvh() {
  static const std::string text = ReadOrDie(EMOTION_CMU_144_30_BVH);
  return text;
}

// The eight exports and OpenSim's map, as the tests have them (tests/data/opensense-mtw).
struct MtwRecording {
  std::vector<MtFile> files;
  MtSensorMap map;
  std::size_t bytes = 0;
};
const MtwRecording& Mtw() {
  static const MtwRecording r = [] {
    MtwRecording out;
    const std::string dir = EMOTION_OPENSENSE_DIR;
    for (const char* d : {"00B421E6", "00B421ED", "00B421EE", "00B421EF", "00B42268", "00B42279",
                          "00B4227C", "00B4227D"}) {
      const std::string name = dir + "/MT_012005D6_009-001_" + d + ".txt";
      out.files.push_back(MtFile{name, ReadOrDie(name)});
      out.bytes += out.files.back().text.size();
    }
    auto map = ParseMtSensorMap(ReadOrDie(dir + "/myIMUMappings.xml"), "myIMUMappings.xml");
    if (!map.ok()) std::abort();
    out.map = *map;
    return out;
  }();
  return r;
}

void BM_MtManagerImport(benchmark::State& state) {
  for (auto _ : state) {
    auto take = TakeFromMtManager(Mtw().files, Mtw().map, MtImportOptions());
    if (!take.ok()) std::abort();
    benchmark::DoNotOptimize(take->frames.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * Mtw().bytes));
}

void BM_CsvImportOfTheMtwTake(benchmark::State& state) {
  const std::string csv = TakeToCsv(*TakeFromMtManager(Mtw().files, Mtw().map, MtImportOptions()));
  for (auto _ : state) {
    auto take = TakeFromCsv(csv, TakeInfo{});
    if (!take.ok()) std::abort();
    benchmark::DoNotOptimize(take->frames.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * csv.size()));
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

// What the portal's routine editor does on a GET and a POST of the CMU recording (about 4100
// frames at 100 Hz): propose the milestones (AuthorRoutine, like sun-salutation-a in flowing
// settings), and make the routine of the draft it proposed (RoutineFromDraft); the CSV read of the
// same take is the baseline above.
const Take& CmuTake() {
  static const Take take = *TakeFromBvh(CmuBvh(), "144_30.bvh", CmuOptions());
  return take;
}

AuthoringOptions LikeSunA() {
  static const Routine like = *BuiltinRoutine("sun-salutation-a");
  AuthoringOptions o;
  o.stillness.still_deg_per_s = 40;
  o.stillness.min_hold_s = 0;
  o.id = "bench";
  o.like = &like;
  return o;
}

void BM_AuthorRoutineOfTheSameTake(benchmark::State& state) {
  const AuthoringOptions options = LikeSunA();
  for (auto _ : state) {
    auto authored = AuthorRoutine(CmuTake(), options);
    if (!authored.ok()) std::abort();
    benchmark::DoNotOptimize(authored->text.data());
  }
}

void BM_RoutineFromDraftOfTheSameTake(benchmark::State& state) {
  const AuthoringOptions options = LikeSunA();
  RoutineDraft draft = DraftOf(*AuthorRoutine(CmuTake(), options), CmuTake());
  draft.stillness = options.stillness;
  for (auto _ : state) {
    auto made = RoutineFromDraft(CmuTake(), draft);
    if (!made.ok()) std::abort();
    benchmark::DoNotOptimize(made->text.data());
  }
}

BENCHMARK(BM_BvhImport)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AuthorRoutineOfTheSameTake)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RoutineFromDraftOfTheSameTake)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CsvImportOfTheSameTake)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MtManagerImport)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CsvImportOfTheMtwTake)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();

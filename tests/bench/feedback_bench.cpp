// Feedback for a 10-minute 100 Hz player take against its expert (issue 3: under 1 s on one
// core). Two shapes of routine: ten rounds of the sun salutation (120 segments of about 5 s),
// and twelve long movements (12 segments of 50 s, 5000 frames each, the DTW's worst case).
// Figures and the command: docs/benchmarks.md, "Feedback".
#include <benchmark/benchmark.h>

#include <string>

#include "emotion/feedback.h"
#include "emotion/routine.h"
#include "emotion/synthetic.h"

namespace {

using namespace emotion;

Routine SunRounds(int rounds) {
  auto sun = BuiltinRoutine("sun-salutation");
  if (!sun.ok()) std::abort();
  Routine r = *sun;
  r.milestones.clear();
  for (int i = 0; i < rounds; ++i) {
    for (Milestone m : sun->milestones) {
      m.number = static_cast<std::uint32_t>(r.milestones.size() + 1);
      r.milestones.push_back(m);
    }
  }
  return r;
}

Routine LongMovements() {
  Routine r = SunRounds(1);
  for (Milestone& m : r.milestones) {
    m.move_s = 45;
    m.hold_s = 5;
  }
  return r;
}

// A player who is 10% slower, off by 20 degrees with the left forearm in a few segments, with
// tremor, sensor noise and yaw drift.
Take Player(const Take& expert) {
  SyntheticPlayerOptions o;
  JointFault f;
  f.segment = Segment::kForearmL;
  f.degrees = 20;
  f.in_segments = {2, 5, 9};
  o.faults.push_back(f);
  o.tempo_all = 1.1;
  o.tempo = {1.3, 0.8};
  o.tremor_deg = 0.5;
  o.noise_deg = 0.3;
  o.yaw_drift_deg_per_min = 5;
  return MakeSyntheticPlayer(expert, o);
}

void Run(benchmark::State& state, const Routine& routine, double band_fraction = 0.25) {
  const Take expert = MakeExpertTake(routine);
  const Take player = Player(expert);
  FeedbackOptions options;
  options.band_fraction = band_fraction;
  for (auto _ : state) {
    auto fb = ComputeFeedback(expert, player, options);
    if (!fb.ok()) {
      state.SkipWithError(fb.status().message().c_str());
      break;
    }
    benchmark::DoNotOptimize(fb->overall.score);
  }
  state.counters["expert_frames"] = static_cast<double>(expert.frames.size());
  state.counters["player_frames"] = static_cast<double>(player.frames.size());
  state.counters["segments"] = static_cast<double>(routine.milestones.size());
}

void BM_FeedbackSunRounds(benchmark::State& state) { Run(state, SunRounds(10)); }
void BM_FeedbackLongMovements(benchmark::State& state) { Run(state, LongMovements()); }
// The same with a band of 10% instead of 25%: the cost grows with the band's width.
void BM_FeedbackLongMovementsBand10(benchmark::State& state) { Run(state, LongMovements(), 0.1); }

BENCHMARK(BM_FeedbackSunRounds)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FeedbackLongMovements)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FeedbackLongMovementsBand10)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();

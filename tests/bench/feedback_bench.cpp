// Feedback for a 10-minute 100 Hz player take against its expert (issue 3: under 1 s on one
// core). Two shapes of routine: ten rounds of the sun salutation (120 segments of about 5 s),
// and twelve long movements (12 segments of 50 s, 5000 frames each, the DTW's worst case).
// Figures and the command: docs/benchmarks.md, "Feedback".
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>

#include "emotion/feedback.h"
#include "emotion/routine.h"
#include "emotion/synthetic.h"
#include "emotion/take_file.h"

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

// The largest difference between two feedbacks' scores (points) and angles (degrees), over the
// whole take and every segment and body segment.
double LargestDifference(const Feedback& a, const Feedback& b) {
  double largest = 0;
  const auto compare = [&](double x, double y) {
    if (std::isfinite(x) || std::isfinite(y)) largest = std::max(largest, std::abs(x - y));
  };
  compare(a.overall.score, b.overall.score);
  compare(a.overall.pose_score, b.overall.pose_score);
  compare(a.overall.timing_score, b.overall.timing_score);
  compare(a.overall.smoothness_score, b.overall.smoothness_score);
  for (std::size_t k = 0; k < std::min(a.segments.size(), b.segments.size()); ++k) {
    const SegmentFeedback& x = a.segments[k];
    const SegmentFeedback& y = b.segments[k];
    compare(x.score, y.score);
    compare(x.pose.score, y.pose.score);
    compare(x.pose.error_deg, y.pose.error_deg);
    compare(x.pose.geodesic_deg, y.pose.geodesic_deg);
    compare(x.pose.euler_deg, y.pose.euler_deg);
    compare(x.smoothness.score, y.smoothness.score);
    compare(x.timing.score, y.timing.score);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      compare(x.bones[s].error_deg, y.bones[s].error_deg);
      compare(x.bones[s].euler_deg, y.bones[s].euler_deg);
    }
  }
  return a.segments.size() == b.segments.size() ? largest : std::numeric_limits<double>::infinity();
}

// With EMOTION_BENCH_TAKES=DIR in the environment, each benchmark also writes its two takes to
// DIR/NAME.expert.take and DIR/NAME.player.take, so that two programs' feedback on them can be
// compared (`emotionctl feedback --json`; docs/benchmarks.md, "Feedback").
void WriteTakes(const char* name, const Take& expert, const Take& player) {
  const char* dir = std::getenv("EMOTION_BENCH_TAKES");
  if (dir == nullptr || *dir == 0) return;
  const std::string base = std::string(dir) + "/" + name;
  for (const auto& [suffix, take] :
       {std::pair<const char*, const Take*>{".expert.take", &expert},
        std::pair<const char*, const Take*>{".player.take", &player}}) {
    if (Status s = WriteTakeFile(base + suffix, *take); !s.ok())
      std::fprintf(stderr, "%s\n", s.message().c_str());
  }
}

void Run(benchmark::State& state, const char* name, const Routine& routine,
         double band_fraction = 0.25, std::size_t coarse_factor = FeedbackOptions{}.coarse_factor) {
  const Take expert = MakeExpertTake(routine);
  const Take player = Player(expert);
  WriteTakes(name, expert, player);
  FeedbackOptions options;
  options.band_fraction = band_fraction;
  options.coarse_factor = coarse_factor;
  // Outside the timing: how far these results are from the whole band's at full rate.
  FeedbackOptions exact = options;
  exact.coarse_factor = 1;
  const auto reference = ComputeFeedback(expert, player, exact);
  const auto fast = ComputeFeedback(expert, player, options);
  if (!reference.ok() || !fast.ok()) {
    state.SkipWithError("feedback failed");
    return;
  }
  state.counters["largest_difference_from_exact"] = LargestDifference(*fast, *reference);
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

void BM_FeedbackSunRounds(benchmark::State& state) { Run(state, "SunRounds", SunRounds(10)); }
void BM_FeedbackLongMovements(benchmark::State& state) {
  Run(state, "LongMovements", LongMovements());
}
// The same with a band of 10% instead of 25%: the cost grows with the band's width.
void BM_FeedbackLongMovementsBand10(benchmark::State& state) {
  Run(state, "LongMovementsBand10", LongMovements(), 0.1);
}

// The alignment coarse to fine (FeedbackOptions::coarse_factor 4; not the default, docs/coach.md).
void BM_FeedbackSunRoundsCoarse(benchmark::State& state) {
  Run(state, "SunRounds", SunRounds(10), 0.25, 4);
}
void BM_FeedbackLongMovementsCoarse(benchmark::State& state) {
  Run(state, "LongMovements", LongMovements(), 0.25, 4);
}

BENCHMARK(BM_FeedbackSunRounds)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FeedbackLongMovements)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FeedbackLongMovementsBand10)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FeedbackSunRoundsCoarse)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FeedbackLongMovementsCoarse)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();

// Synthetic players: a player take made from an expert take with controlled faults, for tests,
// benchmarks, the simulated player and emotionctl (docs/coach.md).
#pragma once

#include <cstdint>
#include <vector>

#include "emotion/take.h"

namespace emotion {

struct JointFault {
  Segment segment = Segment::kUpperArmL;
  std::vector<std::uint32_t> in_segments;  // routine segments k (1..N); empty: everywhere
  Vec3 axis = {1, 0, 0};                   // in the body segment's parent frame
  double degrees = 20;
};

struct SyntheticPlayerOptions {
  std::vector<JointFault> faults;
  std::vector<double> tempo;     // per routine segment k (index k-1): duration factor; empty = 1
  double tempo_all = 1.0;        // multiplies every segment's duration
  double tremor_deg = 0;         // amplitude of an oscillation on every limb
  double tremor_hz = 5.0;
  double noise_deg = 0;          // white sensor noise, standard deviation per axis
  double yaw_drift_deg_per_min = 0;  // slow heading drift of the whole body
  std::uint64_t seed = 1;
};

// The expert take, time-warped per segment, with faults applied; milestone markers move with
// their frames. Deterministic for a given seed.
Take MakeSyntheticPlayer(const Take& expert, const SyntheticPlayerOptions& options);

}  // namespace emotion

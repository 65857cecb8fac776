// Synthetic players: a player take made from an expert take with controlled faults, for tests,
// benchmarks, the simulated player and emotionctl (docs/coach.md).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "emotion/take.h"

namespace emotion {

struct JointFault {
  Segment segment = Segment::kUpperArmL;
  std::vector<std::uint32_t> in_segments;  // routine segments k (1..N); empty: everywhere
  Vec3 axis = {1, 0, 0};                   // in the body segment's parent frame
  double degrees = 20;
  // When set, the fault is in the joint's own words: this angle (AngleNames(segment)) of the
  // joint that moves `segment` changed by `degrees`, as a person changes it (MoveJoint), instead
  // of a turn about `axis`: {shoulder_l, elevation} and -12 is the left arm 12 degrees low.
  std::optional<std::size_t> joint_angle;
};

struct SyntheticPlayerOptions {
  std::vector<JointFault> faults;
  std::vector<double> tempo;  // per routine segment k (index k-1): duration factor; empty = 1
  double tempo_all = 1.0;     // multiplies every segment's duration
  double tremor_deg = 0;      // amplitude of an oscillation on every limb
  double tremor_hz = 5.0;
  // The body segments that tremble; empty: every limb (upper arms, forearms, thighs, shanks).
  std::vector<Segment> tremor_segments;
  // The routine segments k in which they tremble (fading in and out as faults do); empty: all.
  std::vector<std::uint32_t> tremor_in;
  // Routine segments k whose movement is made as two submovements: to half way, a stop of
  // pause_s, then the rest, each half a minimum-jerk movement of half the time.
  std::vector<std::uint32_t> pause_in;
  double pause_s = 0.6;
  double noise_deg = 0;              // white sensor noise, standard deviation per axis
  double yaw_drift_deg_per_min = 0;  // slow heading drift of the whole body
  // Heading drift of each body segment's sensor, about world Z (the sensors drift apart).
  std::array<double, kSegmentCount> segment_drift_deg_per_min{};
  std::uint64_t seed = 1;
};

// The expert take, time-warped per segment, with faults applied; milestone markers move with
// their frames. Deterministic for a given seed.
Take MakeSyntheticPlayer(const Take& expert, const SyntheticPlayerOptions& options);

}  // namespace emotion

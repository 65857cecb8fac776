// The two rounds of CMU subject 144's sun salutation (tests/data/cmu-144_30/README.md), set as
// our sensors would set them (WithStandingReset over its first standing frames) and cut into
// takes with the milestones at the holds picked from the recording (docs/coach.md, "A real
// person"). Round 1 is also the expert take of the built-in "sun-salutation-a".
#pragma once

#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "emotion/calibration.h"
#include "real_motion.h"

namespace emotion::testing {

inline constexpr std::size_t kCmuMilestones = 11;

// The whole recording at 100 Hz after the standing reset (0.2 to 0.6 s: upright, arms down).
inline const Take& CmuRecording() {
  static const Take t = [] {
    const ImportedBvh& imported = CmuSunSalutation();
    REQUIRE(imported.take.ok());
    auto reset = WithStandingReset(*imported.take, 0.2, 0.6);
    REQUIRE(reset.ok());
    return *reset;
  }();
  return t;
}

inline std::size_t FrameAt(const Take& take, double time_s) {
  std::size_t best = 0;
  for (std::size_t i = 0; i < take.frames.size(); ++i) {
    if (std::abs(take.frames[i].time_s - time_s) < std::abs(take.frames[best].time_s - time_s))
      best = i;
  }
  return best;
}

// Round 1 starts in prayer at 4.0 s: raised arms, forward fold, half lift, plank, chaturanga,
// upward dog, downward dog, half lift, forward fold, chair, prayer. Round 2 starts in that last
// prayer; it passes through downward dog (milestone 7) at 34.25 s without holding it, and lands
// from the jump forward in a squat where round 1 had its half lift (milestone 8).
inline const std::array<double, kCmuMilestones> kRound1Marks = {5.5,  7.9,  8.95,  11.0, 12.0, 13.6,
                                                                15.9, 19.2, 20.25, 22.5, 24.7};
inline const std::array<double, kCmuMilestones> kRound2Marks = {
    26.25, 28.2, 29.45, 31.25, 32.25, 33.6, 34.25, 35.2, 35.95, 38.0, 39.9};
// The parts that end or start in a pose round 2 does not do: downward dog, and the half lift
// after the jump forward.
inline bool CmuRoundTwoSkips(std::uint32_t k) { return k >= 7 && k <= 9; }

inline const Take& CmuRound(int round) {
  static const Take one = [] {
    auto t = TakeExcerpt(CmuRecording(), 4.0, 25.2, {kRound1Marks.begin(), kRound1Marks.end()});
    REQUIRE(t.ok());
    return *t;
  }();
  static const Take two = [] {
    auto t = TakeExcerpt(CmuRecording(), 24.7, 40.6, {kRound2Marks.begin(), kRound2Marks.end()});
    REQUIRE(t.ok());
    return *t;
  }();
  return round == 1 ? one : two;
}

}  // namespace emotion::testing

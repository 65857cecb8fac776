// The built-in sun salutation and its expert take, made once per test program, for the coach's
// tests (gate, playback, feedback, synthetic players).
#pragma once

#include <catch2/catch.hpp>
#include <vector>

#include "emotion/routine.h"

namespace emotion::testing {

inline const Routine& Sun() {
  static const Routine r = [] {
    auto parsed = BuiltinRoutine("sun-salutation");
    REQUIRE(parsed.ok());
    return *parsed;
  }();
  return r;
}

inline const Take& SunExpert() {
  static const Take t = MakeExpertTake(Sun());
  return t;
}

inline std::vector<std::size_t> Markers(const Take& t) {
  auto m = MilestoneFrames(t);
  REQUIRE(m.ok());
  return *m;
}

}  // namespace emotion::testing

// CounterUnwrapper: a wrapping counter read from a file, unwrapped by the half-range rule.
#include "emotion/counter_unwrap.h"

#include <catch2/catch.hpp>

using namespace emotion;

TEST_CASE("CounterUnwrapper: forward steps across the wrap, refusals leave the state alone") {
  CounterUnwrapper u(16);
  CHECK_FALSE(u.last().has_value());
  CHECK(u.Next(65530) == 65530u);  // the first is taken as it is
  CHECK(u.Next(65535) == 65535u);
  CHECK(u.Next(2) == 65538u);  // wrapped: 3 packets on
  CHECK_FALSE(u.Next(2));      // the same packet again
  CHECK_FALSE(u.Next(1));      // one back
  CHECK(u.last() == 65538u);   // unchanged by either
  // 32767 on is the longest step forward; 32768 (half the range) is taken as going back.
  CHECK(u.Next(2 + 32767) == 65538u + 32767);
  CHECK_FALSE(u.Next((2 + 32767 + 32768) % 65536));
  CHECK(u.Next((2 + 32767 + 32767) % 65536) == 65538u + 2 * 32767);
  CHECK(u.modulus() == 65536u);
}

TEST_CASE("CounterUnwrapper: a 32-bit tick counter wraps the same way") {
  CounterUnwrapper u(32);
  CHECK(u.Next(0xFFFFFF00u) == 0xFFFFFF00u);
  CHECK(u.Next(0x100u) == 0x100000100u);
  CHECK_FALSE(u.Next(0x80000100u));  // exactly half the range on
}

// Unwrapping a device's wrapping counter (a u16 PacketCounter, a u32 SampleTimeFine) read from a
// file, where there is no wall clock to tell how many times it wrapped: a step forward of less
// than half the counter's range is taken as the packets that came in between; any other step
// (zero, or half the range or more) is a packet that did not come after the last one. The
// callers choose what to do with those: the text import refuses the row, the .mtb reader drops
// the sample and counts it. The agent's live sources use CounterClock instead
// (capture-agent/sources/sensor_time.h), which reads the wraps against the wall clock.
#pragma once

#include <cstdint>
#include <optional>

namespace emotion {

class CounterUnwrapper {
 public:
  explicit CounterUnwrapper(int bits) : modulus_(std::uint64_t{1} << bits) {}

  // The unwrapped value of `raw` (below 2^bits), or nullopt if it does not come after the last
  // value taken; then nothing changes. The first value is taken as it is.
  std::optional<std::uint64_t> Next(std::uint64_t raw) {
    if (!last_) {
      last_ = raw;
      return last_;
    }
    const std::uint64_t step = (raw + modulus_ - *last_ % modulus_) % modulus_;
    if (step == 0 || step >= modulus_ / 2) return std::nullopt;
    *last_ += step;
    return last_;
  }

  // The last value taken, unwrapped, if any; its raw value is last() mod 2^bits.
  std::optional<std::uint64_t> last() const { return last_; }
  std::uint64_t modulus() const { return modulus_; }

 private:
  std::uint64_t modulus_;
  std::optional<std::uint64_t> last_;
};

}  // namespace emotion

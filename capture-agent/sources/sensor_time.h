// Sensor time: how a frame gets its time in the take. Sources stamp samples with their own clock
// when they have one (SensorSample::source_time_s); CounterClock turns a device's wrapping tick
// counter into such a clock, and TakeClock maps it onto the take's time line, continuing the
// take across restarts of the agent and of the device. docs/capture-agent.md, "Sensor time".
// Neither class is thread-safe: each has one owner that calls it under its own lock.
#pragma once

#include <cstdint>

#include "capture-agent/sources/source.h"

namespace emotion::agent {

// A counter of `modulus` ticks of `tick_s` seconds that wraps to 0 (the Xbus Master's u16
// sample counter, MTData2's u32 SampleTimeFine), unwrapped into seconds since its first reading.
class CounterClock {
 public:
  CounterClock(std::uint64_t modulus, double tick_s);

  // Seconds on the unwrapped clock for `counter` (taken modulo the modulus) read at `arrival`.
  // The number of wraps since the previous reading is the one that best fits the wall time
  // between the two, so a silence longer than a whole wrap still lands where it belongs, and a
  // counter a little behind the previous reading comes out as going back (which TakeClock takes
  // as a restart) rather than as most of a wrap ahead.
  double Read(std::uint64_t counter, SteadyTime arrival);
  // Forgets the previous reading: the next one starts a new clock at 0.
  void Reset() { started_ = false; }

 private:
  std::uint64_t modulus_;
  double tick_s_;
  bool started_ = false;
  std::uint64_t last_raw_ = 0;
  std::int64_t ticks_ = 0;  // unwrapped ticks of the last reading since the first
  SteadyTime last_arrival_{};
};

// Maps the time a frame has on its source's clock to its time in the take.
//
// Frames from one source clock keep that clock's spacing exactly: take = anchor_take +
// (source - anchor_source). The first frame anchors the clock on the take's next slot (0, or
// one period after what Continue was given). The clock is anchored again when it restarts (a new
// clock epoch, the clock going back, or a jump: kJumpFactor), on the last frame's time plus the
// wall time since that frame times the speed, at least one period later. Frames without a source
// clock are timed by their arrival since Start, as one clock that never restarts. Times are
// finite and never decrease.
class TakeClock {
 public:
  // `period_s`: one frame at the take's rate; `speed`: source seconds per wall second.
  TakeClock(double period_s, double speed);

  // The wall time frames without a source clock count from.
  void Start(SteadyTime start) { start_ = start; }
  // The take already holds frames up to `time_s` (in the spool, or on the server): the next frame
  // comes at least one period after it. Later frames of the same clock move up with it.
  void Continue(double time_s);

  // Take time for a frame whose newest sample has these (SensorSample's fields of that name).
  double Map(double source_time_s, std::uint32_t clock_epoch, SteadyTime arrival);

  double last_s() const { return last_s_; }

  // A step of the source clock longer than kJumpFactor times the wall time that passed (times
  // the speed), plus kJumpSlackS, is a jump: bursts of buffered samples are not, a lost minute is.
  static constexpr double kJumpFactor = 2.0;
  static constexpr double kJumpSlackS = 1.0;

 private:
  double period_s_;
  double speed_;
  SteadyTime start_{};
  double floor_s_ = 0;  // no frame before this
  double last_s_ = 0;
  bool any_ = false;            // a frame was mapped in this run
  bool arrival_clock_ = false;  // the anchor is on arrival time, not a source clock
  std::uint32_t epoch_ = 0;
  double anchor_source_s_ = 0;
  double anchor_take_s_ = 0;
  double last_source_s_ = 0;
  SteadyTime last_arrival_{};
};

}  // namespace emotion::agent

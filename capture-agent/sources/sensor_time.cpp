#include "capture-agent/sources/sensor_time.h"

#include <algorithm>
#include <cmath>

namespace emotion::agent {
namespace {

double Seconds(SteadyTime::duration d) { return std::chrono::duration<double>(d).count(); }

}  // namespace

CounterClock::CounterClock(std::uint64_t modulus, double tick_s)
    : modulus_(modulus), tick_s_(tick_s) {}

double CounterClock::Read(std::uint64_t counter, SteadyTime arrival) {
  const std::uint64_t raw = counter % modulus_;
  if (!started_) {
    started_ = true;
    ticks_ = 0;
  } else {
    const auto ahead =
        static_cast<std::int64_t>((raw + modulus_ - last_raw_) % modulus_);  // [0, modulus)
    const double wall_ticks = std::max(0.0, Seconds(arrival - last_arrival_)) / tick_s_;
    const auto m = static_cast<std::int64_t>(modulus_);
    const std::int64_t wraps =
        std::llround((wall_ticks - static_cast<double>(ahead)) / static_cast<double>(m));
    ticks_ += ahead + wraps * m;
  }
  last_raw_ = raw;
  last_arrival_ = arrival;
  return static_cast<double>(ticks_) * tick_s_;
}

TakeClock::TakeClock(double period_s, double speed) : period_s_(period_s), speed_(speed) {}

void TakeClock::Continue(double time_s) {
  if (!std::isfinite(time_s)) return;
  floor_s_ = std::max(floor_s_, time_s + period_s_);
  last_s_ = std::max(last_s_, time_s);
}

double TakeClock::Map(double source_time_s, std::uint32_t clock_epoch, SteadyTime arrival) {
  const bool by_arrival = !std::isfinite(source_time_s);
  const double clock = by_arrival ? Seconds(arrival - start_) : source_time_s;
  const double wall = any_ ? std::max(0.0, Seconds(arrival - last_arrival_)) : 0.0;

  bool anchor = !any_ || by_arrival != arrival_clock_ || (!by_arrival && clock_epoch != epoch_);
  if (!anchor && !by_arrival) {
    const double step = clock - last_source_s_;
    anchor = step < 0 || step > kJumpFactor * speed_ * wall + kJumpSlackS;
  }
  if (anchor) {
    arrival_clock_ = by_arrival;
    epoch_ = clock_epoch;
    if (!any_ && by_arrival) {
      // Arrival time counts from the agent's start, as it always has.
      anchor_source_s_ = 0;
      anchor_take_s_ = floor_s_;
    } else {
      // A new clock starts at the take's next slot; after a restart, the pause the wall clock saw.
      anchor_source_s_ = clock;
      anchor_take_s_ =
          any_ ? std::max(floor_s_, last_s_ + std::max(period_s_, speed_ * wall)) : floor_s_;
    }
  }
  double t = anchor_take_s_ + (clock - anchor_source_s_);
  if (!std::isfinite(t)) {
    anchor_source_s_ = clock;
    anchor_take_s_ = t = floor_s_;
  }
  if (t < floor_s_) {
    // The take moved on under this clock (the server holds later frames): move the clock up.
    anchor_take_s_ += floor_s_ - t;
    t = floor_s_;
  }
  any_ = true;
  floor_s_ = t;
  last_s_ = t;
  last_source_s_ = clock;
  last_arrival_ = arrival;
  return t;
}

}  // namespace emotion::agent

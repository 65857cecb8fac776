#include "emotion/filter.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <vector>

#include "emotion/quat.h"

using namespace emotion;
using Catch::Detail::Approx;

namespace {

constexpr double kRate = 100.0;

std::vector<double> Sine(double hz, double seconds, double phase = 0) {
  std::vector<double> v;
  for (double t = 0; t < seconds; t += 1.0 / kRate) v.push_back(std::sin(2 * kPi * hz * t + phase));
  return v;
}

// The amplitude of the middle half of a signal (away from the ends).
double MiddleAmplitude(const std::vector<double>& v) {
  double peak = 0;
  for (std::size_t i = v.size() / 4; i < 3 * v.size() / 4; ++i)
    peak = std::max(peak, std::abs(v[i]));
  return peak;
}

}  // namespace

TEST_CASE("The zero-phase low-pass has the Butterworth response squared") {
  const double fc = 3.0;
  for (const double hz : {0.5, 1.5, 3.0, 4.5, 7.5}) {
    CAPTURE(hz);
    std::vector<double> v = Sine(hz, 20);
    ZeroPhaseLowPass(v, fc, kRate);
    const double expected = 1.0 / (1.0 + std::pow(hz / fc, 8));
    CHECK(MiddleAmplitude(v) == Approx(expected).margin(0.01));
  }
}

TEST_CASE("The zero-phase low-pass does not shift a signal in time") {
  // A 1 Hz sine through a 3 Hz cut-off: still peaking on the same samples.
  const std::vector<double> in = Sine(1.0, 10);
  std::vector<double> out = in;
  ZeroPhaseLowPass(out, 3.0, kRate);
  for (std::size_t i = 200; i < 800; ++i) CHECK(out[i] == Approx(in[i]).margin(0.01));
}

TEST_CASE("Constant and linear signals come out unchanged, ends included") {
  // Linear ones to within 1% of a step at the very ends, where the filter starts up.
  std::vector<double> level(300, 0.7), ramp;
  for (int i = 0; i < 300; ++i) ramp.push_back(0.25 + 0.01 * i);
  std::vector<double> a = level, b = ramp;
  ZeroPhaseLowPass(a, 3.0, kRate);
  ZeroPhaseLowPass(b, 3.0, kRate);
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i] == Approx(level[i]).margin(1e-9));
    CHECK(b[i] == Approx(ramp[i]).margin(1e-4));
  }
}

TEST_CASE("White noise loses most of its power above the cut-off") {
  // 0.5 standard deviation of white noise at 100 Hz through 3 Hz keeps about sqrt(2 * 3 / 100).
  std::uint64_t state = 12345;
  auto uniform = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * 0x1.0p-53;
  };
  std::vector<double> v;
  for (int i = 0; i < 20000; ++i)
    v.push_back(std::sqrt(-2 * std::log(1 - uniform())) * std::cos(2 * kPi * uniform()) * 0.5);
  ZeroPhaseLowPass(v, 3.0, kRate);
  double sum = 0;
  for (double x : v) sum += x * x;
  const double rms = std::sqrt(sum / static_cast<double>(v.size()));
  CHECK(rms == Approx(0.5 * std::sqrt(2 * 3.0 / kRate)).epsilon(0.15));
}

TEST_CASE("Signals the filter cannot handle are left as they are") {
  std::vector<double> two = {1, 2};
  ZeroPhaseLowPass(two, 3.0, kRate);
  CHECK(two == std::vector<double>{1, 2});
  std::vector<double> bad = {1, std::numeric_limits<double>::quiet_NaN(), 3, 4};
  ZeroPhaseLowPass(bad, 3.0, kRate);
  CHECK(bad[0] == 1);
  CHECK(std::isnan(bad[1]));
  std::vector<double> sine = Sine(20, 2), copy = sine;
  ZeroPhaseLowPass(sine, 60.0, kRate);  // above 0.45 of the rate: nothing to remove
  CHECK(sine == copy);
  ZeroPhaseLowPass(sine, 0.0, kRate);
  CHECK(sine == copy);
}

TEST_CASE("Filtering several signals at once gives each what filtering it alone gives") {
  // Five of one length (a group of four side by side and one more), one shorter, one the filter
  // leaves as it is, and two more of the first length after them.
  std::vector<std::vector<double>> signals;
  for (int i = 0; i < 5; ++i) signals.push_back(Sine(1.0 + i, 3.0, 0.3 * i));
  signals.push_back(Sine(2.0, 1.0));
  signals.push_back({1, std::numeric_limits<double>::quiet_NaN(), 3, 4});
  signals.push_back(Sine(4.0, 3.0, 1.0));
  signals.push_back(Sine(7.0, 3.0, 2.0));
  std::vector<std::vector<double>> alone = signals;
  for (auto& v : alone) ZeroPhaseLowPass(v, 3.0, kRate);
  ZeroPhaseLowPass(signals, 3.0, kRate);
  REQUIRE(signals.size() == alone.size());
  for (std::size_t i = 0; i < signals.size(); ++i) {
    INFO("signal " << i);
    REQUIRE(signals[i].size() == alone[i].size());
    for (std::size_t k = 0; k < signals[i].size(); ++k) {
      if (std::isnan(alone[i][k])) {
        CHECK(std::isnan(signals[i][k]));
      } else {
        CHECK(signals[i][k] == alone[i][k]);
      }
    }
  }
  CHECK(MiddleAmplitude(signals[4]) < 0.2);  // 5 Hz through a 3 Hz low-pass
}

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <vector>

#include "emotion/feedback.h"

using namespace emotion;
using Catch::Detail::Approx;

namespace {

// exp(-5 t^2) for t from -half to half at rate_hz, stretched in time by `stretch`.
std::vector<double> Gaussian(double rate_hz, double half = 1.0, double stretch = 1.0) {
  std::vector<double> v;
  const long n = std::lround(2 * half * rate_hz);
  for (long i = 0; i <= n; ++i) {
    const double t = (-half + static_cast<double>(i) / rate_hz) / stretch;
    v.push_back(std::exp(-5 * t * t));
  }
  return v;
}

std::vector<double> WithTremor(std::vector<double> v, double amplitude, double hz, double rate_hz) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    v[i] += amplitude * (1 + std::sin(2 * kPi * hz * static_cast<double>(i) / rate_hz));
  }
  return v;
}

}  // namespace

TEST_CASE("SPARC of a Gaussian speed profile is -1.414 (Balasubramanian et al. 2015)") {
  CHECK(Sparc(Gaussian(100), 100) == Approx(-1.414).margin(1e-3));
}

TEST_CASE("SPARC does not depend on amplitude, and only a little on sampling rate") {
  std::vector<double> big = Gaussian(100);
  for (double& x : big) x *= 250;
  CHECK(Sparc(big, 100) == Approx(Sparc(Gaussian(100), 100)).margin(1e-9));
  CHECK(Sparc(Gaussian(200), 200) == Approx(-1.414).margin(5e-3));
}

TEST_CASE("Adding still time around a movement does not change SPARC much") {
  std::vector<double> v = Gaussian(100);
  v.insert(v.begin(), 150, 0.0);
  v.insert(v.end(), 150, 0.0);
  CHECK(Sparc(v, 100) == Approx(-1.414).margin(1e-2));
}

TEST_CASE("Tremor and a second peak make a profile less smooth") {
  const double smooth = Sparc(Gaussian(100), 100);
  const double shaky = Sparc(WithTremor(Gaussian(100), 0.05, 5, 100), 100);
  CHECK(shaky < smooth - 0.1);
  std::vector<double> two = Gaussian(100);
  const std::vector<double> g = Gaussian(100);
  two.insert(two.end(), g.begin(), g.end());
  CHECK(Sparc(two, 100) < smooth - 0.1);

  CHECK(Ldlj(WithTremor(Gaussian(100), 0.05, 5, 100), 100) < Ldlj(Gaussian(100), 100) - 0.5);
  CHECK(Ldlj(two, 100) < Ldlj(Gaussian(100), 100));
}

TEST_CASE("LDLJ matches the integral computed finely, and ignores amplitude") {
  // -ln(T^3 / v_peak^2 * integral of (d2v/dt2)^2 dt) for v = exp(-5 t^2), t in [-1, 1]:
  // d2v/dt2 = (100 t^2 - 10) exp(-5 t^2), integrated here with a 1e-5 s midpoint rule.
  double integral = 0;
  const double h = 1e-5;
  for (double t = -1 + h / 2; t < 1; t += h) {
    const double a = (100 * t * t - 10) * std::exp(-5 * t * t);
    integral += a * a * h;
  }
  const double expected = -std::log(8.0 * integral);
  CHECK(Ldlj(Gaussian(1000), 1000) == Approx(expected).margin(1e-3));
  CHECK(Ldlj(Gaussian(100), 100) == Approx(expected).margin(2e-2));
  std::vector<double> small = Gaussian(100);
  for (double& x : small) x *= 0.01;
  CHECK(Ldlj(small, 100) == Approx(Ldlj(Gaussian(100), 100)).margin(1e-9));
}

TEST_CASE("LDLJ is dimensionless: a slower movement of the same shape scores the same") {
  // The same bell over 4 s instead of 2 s.
  CHECK(Ldlj(Gaussian(100, 2.0, 2.0), 100) == Approx(Ldlj(Gaussian(100), 100)).margin(2e-2));
  CHECK(Sparc(Gaussian(100, 2.0, 2.0), 100) == Approx(-1.414).margin(2e-2));
}

TEST_CASE("Smoothness of a profile that cannot be rated is NaN") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK(std::isnan(Sparc({}, 100)));
  CHECK(std::isnan(Sparc({1.0}, 100)));
  CHECK(std::isnan(Sparc(std::vector<double>(50, 0.0), 100)));
  CHECK(std::isnan(Sparc({1.0, nan, 1.0}, 100)));
  CHECK(std::isnan(Sparc(Gaussian(100), 0)));
  CHECK(std::isnan(Ldlj({1.0, 2.0}, 100)));
  CHECK(std::isnan(Ldlj(std::vector<double>(50, 0.0), 100)));
  CHECK(std::isnan(Ldlj({1.0, std::numeric_limits<double>::infinity(), 1.0, 2.0}, 100)));
}

namespace {

// SPARC by its definition (docs/coach.md, "Smoothness"), the spectrum summed term by term: the
// magnitude of the DFT at k * rate / 2^(ceil(log2 n) + 4) for every k up to half that size.
double DirectSparc(const std::vector<double>& speed, double rate_hz) {
  const int bits = static_cast<int>(std::ceil(std::log2(static_cast<double>(speed.size())))) + 4;
  const double n = std::ldexp(1.0, bits);
  std::vector<double> mag;
  for (std::size_t k = 0; k <= static_cast<std::size_t>(n / 2); ++k) {
    double re = 0, im = 0;
    for (std::size_t t = 0; t < speed.size(); ++t) {
      const double a = -2 * kPi * static_cast<double>(k) * static_cast<double>(t) / n;
      re += speed[t] * std::cos(a);
      im += speed[t] * std::sin(a);
    }
    mag.push_back(std::sqrt(re * re + im * im));
  }
  const double peak = *std::max_element(mag.begin(), mag.end());
  const double df = rate_hz / n;
  const auto cut = static_cast<std::size_t>(std::floor(10.0 / df));
  std::size_t first = cut + 1, last = 0;
  for (std::size_t k = 0; k <= cut; ++k) {
    if (mag[k] / peak >= 0.05) {
      if (first > cut) first = k;
      last = k;
    }
  }
  if (first > cut || last == first) return 0.0;
  const double step = df / (static_cast<double>(last - first) * df);
  double arc = 0;
  for (std::size_t k = first + 1; k <= last; ++k) {
    const double dm = (mag[k] - mag[k - 1]) / peak;
    arc += std::sqrt(step * step + dm * dm);
  }
  return -arc;
}

}  // namespace

TEST_CASE("SPARC equals its definition summed term by term, for any length and sign") {
  // Lengths at, just past and between powers of two, so that every FFT size and every count of
  // skipped stages runs; a speed profile (never negative) and a signed signal, whose largest
  // magnitude need not be at 0 Hz.
  for (const std::size_t n : {2u, 3u, 64u, 65u, 100u, 255u, 256u, 257u, 700u}) {
    std::vector<double> speed, signed_signal;
    for (std::size_t i = 0; i < n; ++i) {
      const double t = static_cast<double>(i) / 100.0;
      speed.push_back(1.5 + std::sin(3.1 * t) +
                      0.3 * std::sin(40.0 * t + 0.2 * static_cast<double>(i % 7)));
      signed_signal.push_back(std::sin(2 * kPi * 12.0 * t) + 0.2 * std::cos(2 * kPi * 3.0 * t));
    }
    INFO("n = " << n);
    CHECK(Sparc(speed, 100) == Approx(DirectSparc(speed, 100)).margin(1e-9));
    CHECK(Sparc(signed_signal, 100) == Approx(DirectSparc(signed_signal, 100)).margin(1e-9));
  }
}

// SPARC and LDLJ after Balasubramanian, Melendez-Calderon, Roby-Brami & Burdet, "On the
// analysis of movement smoothness", J NeuroEng Rehabil 12:112 (2015). Definitions and the
// discretisation are in docs/coach.md, "Smoothness".
#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <limits>
#include <vector>

#include "emotion/feedback.h"

namespace emotion {
namespace {

using Complex = std::complex<double>;

constexpr double kSparcCutoffHz = 10.0;
constexpr double kSparcAmplitudeThreshold = 0.05;
constexpr int kSparcPaddingLevels = 4;  // zero-pad to 2^(ceil(log2 N) + 4)
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// exp(-2 pi i k / 2^bits) for k < 2^(bits-1), computed once per size and thread.
const std::vector<Complex>& Twiddles(int bits) {
  thread_local std::array<std::vector<Complex>, 40> tables;
  std::vector<Complex>& t = tables[static_cast<std::size_t>(bits)];
  if (t.empty()) {
    const std::size_t n = std::size_t{1} << bits;
    t.resize(std::max<std::size_t>(1, n / 2));
    for (std::size_t k = 0; k < t.size(); ++k) {
      const double a = -2.0 * kPi * static_cast<double>(k) / static_cast<double>(n);
      t[k] = Complex(std::cos(a), std::sin(a));
    }
  }
  return t;
}

// The FFT of x, 2^bits points of which only the first `filled` may be non-zero (the rest is
// zero padding): an iterative radix-2 decimation-in-time FFT whose first stages are skipped.
// After the bit-reversal permutation, a block of 2^skip consecutive points holds one input value
// and zeros when filled <= 2^(bits - skip); the first `skip` stages turn such a block into that
// value repeated (the DFT of a unit impulse is constant). So each value is written to its block
// and the butterflies start at blocks of 2^(skip + 1). The butterfly is written out in real
// arithmetic: std::complex's operator* checks for NaN and calls a library routine.
void PaddedFft(std::vector<Complex>& x, std::size_t filled, int bits) {
  const std::size_t n = x.size();
  int skip = 0;
  while (skip < bits && (filled << (skip + 1)) <= n) ++skip;
  std::vector<Complex> input(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(filled));
  std::fill(x.begin(), x.end(), Complex(0, 0));
  for (std::size_t i = 0; i < filled; ++i) {
    std::size_t r = 0;
    for (int b = 0; b < bits; ++b) r |= ((i >> b) & 1u) << (bits - 1 - b);
    std::fill(x.begin() + static_cast<std::ptrdiff_t>(r),
              x.begin() + static_cast<std::ptrdiff_t>(r + (std::size_t{1} << skip)), input[i]);
  }
  // std::complex<double> is laid out as double[2] (C++ [complex.numbers]).
  double* v = reinterpret_cast<double*>(x.data());
  const double* w = reinterpret_cast<const double*>(Twiddles(bits).data());
  for (std::size_t len = std::size_t{2} << skip, stride = n >> (skip + 1); len <= n;
       len <<= 1, stride >>= 1) {
    const std::size_t half = len / 2;
    for (std::size_t start = 0; start < n; start += len) {
      double* top = v + 2 * start;
      double* bottom = v + 2 * (start + half);
      for (std::size_t k = 0; k < half; ++k) {
        const double wr = w[2 * k * stride], wi = w[2 * k * stride + 1];
        const double br = bottom[2 * k], bi = bottom[2 * k + 1];
        const double tr = wr * br - wi * bi, ti = wr * bi + wi * br;
        bottom[2 * k] = top[2 * k] - tr;
        bottom[2 * k + 1] = top[2 * k + 1] - ti;
        top[2 * k] += tr;
        top[2 * k + 1] += ti;
      }
    }
  }
}

// |X[k]| for k = 0..n/2 of the n = 2^bits point DFT of `signal` zero-padded to n, computed as
// an n/2-point complex FFT of the even and odd samples packed together. Buffers are reused
// between calls on a thread.
const std::vector<double>& MagnitudeSpectrum(const std::vector<double>& signal, int bits) {
  thread_local std::vector<Complex> z;
  thread_local std::vector<double> mag;
  const std::size_t n = std::size_t{1} << bits;
  const std::size_t h = n / 2;
  z.assign(h, Complex(0, 0));
  for (std::size_t i = 0; i < signal.size(); ++i) {
    if (i % 2 == 0) {
      z[i / 2].real(signal[i]);
    } else {
      z[i / 2].imag(signal[i]);
    }
  }
  PaddedFft(z, (signal.size() + 1) / 2, bits - 1);
  const std::vector<Complex>& w = Twiddles(bits);
  mag.resize(h + 1);
  for (std::size_t k = 0; k <= h; ++k) {
    // X[k] = E[k] + w^k O[k], E and O the spectra of the even and odd samples:
    // E[k] = (Z[k] + conj Z[h-k]) / 2, O[k] = -i (Z[k] - conj Z[h-k]) / 2.
    const Complex zk = z[k % h];
    const Complex zc = z[(h - k) % h];
    const double er = 0.5 * (zk.real() + zc.real()), ei = 0.5 * (zk.imag() - zc.imag());
    const double orr = 0.5 * (zk.imag() + zc.imag()), oi = -0.5 * (zk.real() - zc.real());
    const double wr = k < h ? w[k].real() : -1.0, wi = k < h ? w[k].imag() : 0.0;
    const double xr = er + wr * orr - wi * oi, xi = ei + wr * oi + wi * orr;
    mag[k] = std::sqrt(xr * xr + xi * xi);  // not std::abs: hypot is slow
  }
  return mag;
}

bool AllFinite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

}  // namespace

double Sparc(const std::vector<double>& speed, double rate_hz) {
  if (speed.size() < 2 || !(rate_hz > 0) || !std::isfinite(rate_hz) || !AllFinite(speed)) {
    return kNaN;
  }
  const int bits =
      static_cast<int>(std::ceil(std::log2(static_cast<double>(speed.size())))) +
      kSparcPaddingLevels;
  const std::size_t n = std::size_t{1} << bits;
  const std::vector<double>& spectrum = MagnitudeSpectrum(speed, bits);
  const double peak = *std::max_element(spectrum.begin(), spectrum.end());
  if (!(peak > 0)) return kNaN;

  const double df = rate_hz / static_cast<double>(n);
  const std::size_t cut = std::min(spectrum.size() - 1,
                                   static_cast<std::size_t>(std::floor(kSparcCutoffHz / df)));
  std::size_t first = cut + 1, last = 0;
  auto mag = [&](std::size_t k) { return spectrum[k] / peak; };
  for (std::size_t k = 0; k <= cut; ++k) {
    if (mag(k) >= kSparcAmplitudeThreshold) {
      if (first > cut) first = k;
      last = k;
    }
  }
  if (first > cut || last == first) return 0.0;
  const double band_hz = static_cast<double>(last - first) * df;
  const double step = df / band_hz;
  double arc = 0;
  for (std::size_t k = first + 1; k <= last; ++k) {
    const double dm = mag(k) - mag(k - 1);
    arc += std::sqrt(step * step + dm * dm);
  }
  return -arc;
}

double Ldlj(const std::vector<double>& speed, double rate_hz) {
  if (speed.size() < 3 || !(rate_hz > 0) || !std::isfinite(rate_hz) || !AllFinite(speed)) {
    return kNaN;
  }
  double peak = 0;
  for (double v : speed) peak = std::max(peak, std::abs(v));
  if (!(peak > 0)) return kNaN;
  const double dt = 1.0 / rate_hz;
  const double duration = static_cast<double>(speed.size() - 1) * dt;
  double integral = 0;  // of (d^2 v / dt^2)^2, rectangle rule over the interior samples
  for (std::size_t i = 1; i + 1 < speed.size(); ++i) {
    const double d2 = (speed[i + 1] - 2.0 * speed[i] + speed[i - 1]) / (dt * dt);
    integral += d2 * d2 * dt;
  }
  const double dimensionless = duration * duration * duration / (peak * peak) * integral;
  if (!(dimensionless > 0) || !std::isfinite(dimensionless)) return kNaN;
  return -std::log(dimensionless);
}

}  // namespace emotion

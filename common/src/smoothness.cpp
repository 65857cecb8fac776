// SPARC and LDLJ after Balasubramanian, Melendez-Calderon, Roby-Brami & Burdet, "On the
// analysis of movement smoothness", J NeuroEng Rehabil 12:112 (2015). Definitions and the
// discretisation are in docs/coach.md, "Smoothness".
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "emotion/feedback.h"

namespace emotion {
namespace {

constexpr double kSparcCutoffHz = 10.0;
constexpr double kSparcAmplitudeThreshold = 0.05;
constexpr int kSparcPaddingLevels = 4;  // zero-pad to 2^(ceil(log2 N) + 4)
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The twiddle factors of every butterfly stage, one stage after another: exp(-pi i k / h) for
// k < h at index h + k, h = 1, 2, 4, ... the stage's half-length, real and imaginary parts apart.
// They do not depend on the transform's size, so one table serves all; it grows to the largest
// stage asked for, once per thread. A stage reads its factors contiguously.
struct Twiddles {
  std::vector<double> re, im;
};

// `largest_half` is a power of two.
const Twiddles& StageTwiddles(std::size_t largest_half) {
  thread_local Twiddles table;
  const std::size_t old = table.re.size();
  if (old < 2 * largest_half) {
    table.re.resize(2 * largest_half);
    table.im.resize(2 * largest_half);
    for (std::size_t h = 1; h <= largest_half; h *= 2) {
      if (2 * h <= old) continue;  // stage h is at [h, 2h), already there
      for (std::size_t k = 0; k < h; ++k) {
        const double a = -kPi * static_cast<double>(k) / static_cast<double>(h);
        table.re[h + k] = std::cos(a);
        table.im[h + k] = std::sin(a);
      }
    }
  }
  return table;
}

// One stage's butterflies over a block: top[k], bottom[k] = top[k] +- w[k] bottom[k]. Its own
// function so that the arrays are restrict parameters (GCC does not vectorise through restrict
// locals). Always inlined into each clone of PaddedFft.
[[gnu::always_inline]] inline void Butterflies(double* __restrict top_r, double* __restrict top_i,
                                               double* __restrict bottom_r,
                                               double* __restrict bottom_i,
                                               const double* __restrict wr,
                                               const double* __restrict wi, std::size_t half) {
  for (std::size_t k = 0; k < half; ++k) {
    const double tr = wr[k] * bottom_r[k] - wi[k] * bottom_i[k];
    const double ti = wr[k] * bottom_i[k] + wi[k] * bottom_r[k];
    bottom_r[k] = top_r[k] - tr;
    bottom_i[k] = top_i[k] - ti;
    top_r[k] += tr;
    top_i[k] += ti;
  }
}

// The in-place FFT of re + i im, 2^bits points of which only the first `filled` may be non-zero
// (the rest is zero padding): an iterative radix-2 decimation-in-time FFT whose first stages are
// skipped. After the bit-reversal permutation, a block of 2^skip consecutive points holds one
// input value and zeros when filled <= 2^(bits - skip); the first `skip` stages turn such a
// block into that value repeated (the DFT of a unit impulse is constant). So each value is
// written to its block and the butterflies start at blocks of 2^(skip + 1). Real and imaginary
// parts are kept in separate arrays, so that a stage's butterflies are a loop the compiler
// vectorises; compiled twice, for AVX2 and for plain x86-64, as the DTW's local costs are
// (dtw.cpp).
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
void PaddedFft(std::vector<double>& re, std::vector<double>& im, std::size_t filled, int bits) {
  const std::size_t n = re.size();
  int skip = 0;
  while (skip < bits && (filled << (skip + 1)) <= n) ++skip;
  thread_local std::vector<double> in_re, in_im;
  in_re.assign(re.begin(), re.begin() + static_cast<std::ptrdiff_t>(filled));
  in_im.assign(im.begin(), im.begin() + static_cast<std::ptrdiff_t>(filled));
  std::fill(re.begin(), re.end(), 0.0);
  std::fill(im.begin(), im.end(), 0.0);
  const std::size_t block = std::size_t{1} << skip;
  for (std::size_t i = 0; i < filled; ++i) {
    std::size_t r = 0;
    for (int b = 0; b < bits; ++b) r |= ((i >> b) & 1u) << (bits - 1 - b);
    std::fill_n(re.begin() + static_cast<std::ptrdiff_t>(r), block, in_re[i]);
    std::fill_n(im.begin() + static_cast<std::ptrdiff_t>(r), block, in_im[i]);
  }
  const Twiddles& twiddles = StageTwiddles(n / 2);
  for (std::size_t half = block; half < n; half <<= 1) {
    for (std::size_t start = 0; start < n; start += 2 * half) {
      Butterflies(re.data() + start, im.data() + start, re.data() + start + half,
                  im.data() + start + half, twiddles.re.data() + half, twiddles.im.data() + half,
                  half);
    }
  }
}

// |X[k]| for k = 0..upto (at most n/2) of the n = 2^bits point DFT of `signal` zero-padded to n,
// computed as an n/2-point complex FFT of the even and odd samples packed together. Buffers are
// reused between calls on a thread.
const std::vector<double>& MagnitudeSpectrum(const std::vector<double>& signal, int bits,
                                             std::size_t upto) {
  thread_local std::vector<double> zr, zi;
  thread_local std::vector<double> mag;
  const std::size_t n = std::size_t{1} << bits;
  const std::size_t h = n / 2;
  upto = std::min(upto, h);
  zr.assign(h, 0.0);
  zi.assign(h, 0.0);
  for (std::size_t i = 0; i < signal.size(); ++i) (i % 2 == 0 ? zr : zi)[i / 2] = signal[i];
  PaddedFft(zr, zi, (signal.size() + 1) / 2, bits - 1);
  const Twiddles& twiddles = StageTwiddles(h);  // stage h: exp(-2 pi i k / n), k < h
  mag.resize(upto + 1);
  for (std::size_t k = 0; k <= upto; ++k) {
    // X[k] = E[k] + w^k O[k], E and O the spectra of the even and odd samples:
    // E[k] = (Z[k] + conj Z[h-k]) / 2, O[k] = -i (Z[k] - conj Z[h-k]) / 2.
    const std::size_t a = k % h, b = (h - k) % h;
    const double er = 0.5 * (zr[a] + zr[b]), ei = 0.5 * (zi[a] - zi[b]);
    const double orr = 0.5 * (zi[a] + zi[b]), oi = -0.5 * (zr[a] - zr[b]);
    const double wr = k < h ? twiddles.re[h + k] : -1.0, wi = k < h ? twiddles.im[h + k] : 0.0;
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
  const int bits = static_cast<int>(std::ceil(std::log2(static_cast<double>(speed.size())))) +
                   kSparcPaddingLevels;
  const std::size_t n = std::size_t{1} << bits;
  const double df = rate_hz / static_cast<double>(n);
  const std::size_t cut =
      std::min(n / 2, static_cast<std::size_t>(std::floor(kSparcCutoffHz / df)));
  // The spectrum is normalised by its largest magnitude. For a speed, never negative, that is
  // the one at 0 Hz (|sum x e^-iwt| <= sum |x|), so only the bins up to the cut-off are computed,
  // a tenth of them at 100 Hz; a signal with negative samples gets every bin.
  const bool never_negative =
      std::all_of(speed.begin(), speed.end(), [](double x) { return x >= 0; });
  const std::vector<double>& spectrum =
      MagnitudeSpectrum(speed, bits, never_negative ? cut : n / 2);
  const double peak = *std::max_element(spectrum.begin(), spectrum.end());
  if (!(peak > 0)) return kNaN;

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

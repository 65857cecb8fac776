#include "emotion/filter.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "emotion/quat.h"

namespace emotion {
namespace {

// One second-order section, transposed direct form II, normalised so that a0 = 1.
struct Biquad {
  double b0, b1, b2, a1, a2;
  double z1 = 0, z2 = 0;

  // The state in which a constant input x gives the output x (the DC gain is 1).
  void Settle(double x) {
    z2 = (b2 - a2) * x;
    z1 = (b1 - a1) * x + z2;
  }
  // A step (y = b0 x + z1; z1 = b1 x - a1 y + z2; z2 = b2 x - a2 y) is written out in
  // RunCascades, which keeps the states of several signals in registers.
};

// The low-pass biquad of quality q at cut-off w0 (radians per sample), from the bilinear
// transform of 1 / (s^2 + s / q + 1) with the frequency prewarped (R. Bristow-Johnson's
// cookbook formulas).
Biquad LowPass(double w0, double q) {
  const double c = std::cos(w0), alpha = std::sin(w0) / (2.0 * q);
  const double a0 = 1.0 + alpha;
  Biquad f{};
  f.b0 = (1.0 - c) / 2.0 / a0;
  f.b1 = (1.0 - c) / a0;
  f.b2 = f.b0;
  f.a1 = -2.0 * c / a0;
  f.a2 = (1.0 - alpha) / a0;
  return f;
}

// The cascade run over signals x[0..L) side by side, forward (each from its first sample) or
// backward (from its last): their recursions are independent, so the processor overlaps them,
// where one signal alone waits on each sample's multiply-adds.
constexpr std::size_t kLanes = 4;

template <std::size_t L>
void RunCascades(const std::array<std::vector<double>*, kLanes>& x,
                 const std::array<Biquad, 2>& filter, bool backward) {
  const std::size_t n = x[0]->size();
  // Coefficients and states in locals, the lanes unrolled: so they stay in registers. (Biquad
  // structs in an array went through memory on every sample.)
  const Biquad f = filter[0], g = filter[1];
  double* data[L];
  double fz1[L], fz2[L], gz1[L], gz2[L];
  for (std::size_t l = 0; l < L; ++l) {
    data[l] = x[l]->data();
    Biquad first = f, second = g;
    const double edge = backward ? data[l][n - 1] : data[l][0];
    first.Settle(edge);
    second.Settle(edge);
    fz1[l] = first.z1;
    fz2[l] = first.z2;
    gz1[l] = second.z1;
    gz2[l] = second.z2;
  }
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = backward ? n - 1 - k : k;
#pragma GCC unroll 4
    for (std::size_t l = 0; l < L; ++l) {
      // One step of each section, transposed direct form II (Biquad above).
      const double in = data[l][i];
      const double mid = f.b0 * in + fz1[l];
      fz1[l] = f.b1 * in - f.a1 * mid + fz2[l];
      fz2[l] = f.b2 * in - f.a2 * mid;
      const double out = g.b0 * mid + gz1[l];
      gz1[l] = g.b1 * mid - g.a1 * out + gz2[l];
      gz2[l] = g.b2 * mid - g.a2 * out;
      data[l][i] = out;
    }
  }
}

void RunCascades(const std::array<std::vector<double>*, kLanes>& x, std::size_t lanes,
                 const std::array<Biquad, 2>& filter, bool backward) {
  switch (lanes) {
    case 1:
      return RunCascades<1>(x, filter, backward);
    case 2:
      return RunCascades<2>(x, filter, backward);
    case 3:
      return RunCascades<3>(x, filter, backward);
    default:
      return RunCascades<kLanes>(x, filter, backward);
  }
}

// Whether ZeroPhaseLowPass filters `signal` at all.
bool Filters(const std::vector<double>& signal, double cutoff_hz, double rate_hz) {
  return signal.size() >= 3 && cutoff_hz > 0 && rate_hz > 0 && std::isfinite(rate_hz) &&
         cutoff_hz < 0.45 * rate_hz &&
         std::all_of(signal.begin(), signal.end(), [](double v) { return std::isfinite(v); });
}

// `signal` with each end extended by its odd reflection, `pad` samples long.
void Extended(const std::vector<double>& signal, std::size_t pad, std::vector<double>& x) {
  const std::size_t n = signal.size();
  x.clear();
  x.reserve(n + 2 * pad);
  for (std::size_t k = pad; k >= 1; --k) x.push_back(2.0 * signal.front() - signal[k]);
  x.insert(x.end(), signal.begin(), signal.end());
  for (std::size_t k = 1; k <= pad; ++k) x.push_back(2.0 * signal.back() - signal[n - 1 - k]);
}

}  // namespace

void ZeroPhaseLowPass(std::vector<double>& signal, double cutoff_hz, double rate_hz) {
  ZeroPhaseLowPass(std::span<std::vector<double>>(&signal, 1), cutoff_hz, rate_hz);
}

void ZeroPhaseLowPass(std::span<std::vector<double>> signals, double cutoff_hz, double rate_hz) {
  // The poles of a fourth-order Butterworth filter come in two pairs of quality
  // 1 / (2 cos(pi / 8)) and 1 / (2 cos(3 pi / 8)).
  const double w0 = 2.0 * kPi * cutoff_hz / rate_hz;
  const std::array<Biquad, 2> sections = {LowPass(w0, 1.0 / (2.0 * std::cos(kPi / 8.0))),
                                          LowPass(w0, 1.0 / (2.0 * std::cos(3.0 * kPi / 8.0)))};

  // Signals of one length go through the lanes together.
  std::array<std::vector<double>, kLanes> padded;
  std::array<std::vector<double>*, kLanes> group{};
  std::array<std::vector<double>*, kLanes> lanes{};
  std::size_t used = 0;
  auto flush = [&] {
    if (used == 0) return;
    const std::size_t n = group[0]->size();
    // Three time constants of the slowest pole pair settle the filter to about 1e-3.
    const auto settle = static_cast<std::size_t>(std::ceil(3.0 * rate_hz / cutoff_hz));
    const std::size_t pad = std::min(n - 1, settle);
    for (std::size_t l = 0; l < used; ++l) {
      Extended(*group[l], pad, padded[l]);
      lanes[l] = &padded[l];
    }
    RunCascades(lanes, used, sections, false);
    RunCascades(lanes, used, sections, true);
    for (std::size_t l = 0; l < used; ++l) {
      std::copy(padded[l].begin() + static_cast<std::ptrdiff_t>(pad),
                padded[l].begin() + static_cast<std::ptrdiff_t>(pad + n), group[l]->begin());
    }
    used = 0;
  };
  for (std::vector<double>& signal : signals) {
    if (!Filters(signal, cutoff_hz, rate_hz)) continue;
    if (used > 0 && (used == kLanes || group[0]->size() != signal.size())) flush();
    group[used++] = &signal;
  }
  flush();
}

}  // namespace emotion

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
  double Step(double x) {
    const double y = b0 * x + z1;
    z1 = b1 * x - a1 * y + z2;
    z2 = b2 * x - a2 * y;
    return y;
  }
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

void RunCascade(std::vector<double>& x, std::array<Biquad, 2> sections) {
  for (Biquad& s : sections) s.Settle(x.front());
  for (double& v : x) v = sections[1].Step(sections[0].Step(v));
}

}  // namespace

void ZeroPhaseLowPass(std::vector<double>& signal, double cutoff_hz, double rate_hz) {
  const std::size_t n = signal.size();
  if (n < 3 || !(cutoff_hz > 0) || !(rate_hz > 0) || !std::isfinite(rate_hz) ||
      !(cutoff_hz < 0.45 * rate_hz)) {
    return;
  }
  if (!std::all_of(signal.begin(), signal.end(), [](double v) { return std::isfinite(v); })) return;

  // The poles of a fourth-order Butterworth filter come in two pairs of quality
  // 1 / (2 cos(pi / 8)) and 1 / (2 cos(3 pi / 8)).
  const double w0 = 2.0 * kPi * cutoff_hz / rate_hz;
  const std::array<Biquad, 2> sections = {LowPass(w0, 1.0 / (2.0 * std::cos(kPi / 8.0))),
                                          LowPass(w0, 1.0 / (2.0 * std::cos(3.0 * kPi / 8.0)))};

  // Three time constants of the slowest pole pair settle the filter to about 1e-3.
  const std::size_t settle = static_cast<std::size_t>(std::ceil(3.0 * rate_hz / cutoff_hz));
  const std::size_t pad = std::min(n - 1, settle);
  std::vector<double> x;
  x.reserve(n + 2 * pad);
  for (std::size_t k = pad; k >= 1; --k) x.push_back(2.0 * signal.front() - signal[k]);
  x.insert(x.end(), signal.begin(), signal.end());
  for (std::size_t k = 1; k <= pad; ++k) x.push_back(2.0 * signal.back() - signal[n - 1 - k]);

  RunCascade(x, sections);
  std::reverse(x.begin(), x.end());
  RunCascade(x, sections);
  std::reverse(x.begin(), x.end());
  std::copy(x.begin() + static_cast<std::ptrdiff_t>(pad),
            x.begin() + static_cast<std::ptrdiff_t>(pad + n), signal.begin());
}

}  // namespace emotion

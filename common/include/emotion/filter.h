// Zero-phase low-pass filtering of a sampled signal, for estimating angular speed from noisy
// orientations before SPARC and LDLJ (docs/coach.md, "Smoothness").
#pragma once

#include <span>
#include <vector>

namespace emotion {

// A fourth-order Butterworth low-pass, run forward and then backward over the signal, so that the
// result lags nothing and the magnitude response is the filter's squared: 1 / (1 + (f / fc)^8),
// half amplitude at the cut-off fc, 0.996 at fc / 2, 0.06 at 1.4 fc. The filter is two biquad
// sections from the bilinear transform, the cut-off prewarped so it is exact at rate_hz. Before
// it runs, each end is extended by its odd reflection (2 x[0] - x[k]), as long as the filter
// takes to settle, so that a level or a slope at the ends carries on instead of ringing: constant
// signals come out unchanged, linear ones to within 1% of a step at the very ends.
//
// The signal is left as it is when it has fewer than 3 samples, when a value is not finite, or
// when the cut-off is not below 0.45 times the rate (nothing to remove below Nyquist).
void ZeroPhaseLowPass(std::vector<double>& signal, double cutoff_hz, double rate_hz);
// The same for each of `signals`, with the same result as one call each; signals of one length
// that follow each other are filtered side by side, which is several times faster.
void ZeroPhaseLowPass(std::span<std::vector<double>> signals, double cutoff_hz, double rate_hz);

}  // namespace emotion

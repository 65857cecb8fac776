#include "emotion/drift.h"

#include <algorithm>
#include <cmath>

namespace emotion {

HeadingDriftEstimator::HeadingDriftEstimator(double start_s, DriftLimits limits)
    : limits_(limits), last_s_(std::isfinite(start_s) ? start_s : 0.0) {}

HeadingCorrection HeadingDriftEstimator::Update(const std::vector<Pose>& held_relative,
                                                const Pose& target_relative, const GateConfig& gate,
                                                double time_s) {
  HeadingCorrection out{};
  if (held_relative.empty() || !std::isfinite(time_s)) return out;
  const double since_s = std::max(0.0, time_s - last_s_);
  last_s_ = std::max(last_s_, time_s);

  // The mean global orientation of each segment over the hold: the sum of the quaternions, each
  // on the side of the first, normalised (good for the small spread of a held pose).
  Pose first = ToGlobal(held_relative.front());
  std::array<Quat, kSegmentCount> sum{};
  for (const Pose& relative : held_relative) {
    const Pose global = ToGlobal(relative);
    for (std::size_t i = 0; i < kSegmentCount; ++i) {
      sum[i] += glm::dot(global[i], first[i]) < 0 ? -global[i] : global[i];
    }
  }
  const Pose target = ToGlobal(target_relative);
  std::array<double, kSegmentCount> turn{};
  std::vector<double> weighed;
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    if (!(gate.weights[i] > 0) || !(glm::length(sum[i]) > 0)) continue;
    turn[i] = AligningHeadingDeg(glm::normalize(sum[i]), target[i]);
    weighed.push_back(turn[i]);
  }
  if (weighed.empty()) return out;
  // The median turn is the body's own heading, in degrees within +-180 of each other only when
  // the drifts are far below 180: unwrapped about the first turn.
  for (double& t : weighed) t = weighed.front() + AngleDifferenceDeg(t, weighed.front());
  std::sort(weighed.begin(), weighed.end());
  const std::size_t m = weighed.size();
  const double median = m % 2 == 1 ? weighed[m / 2] : 0.5 * (weighed[m / 2 - 1] + weighed[m / 2]);

  // The common turn left to the body: the median, so that one drifting sensor is corrected
  // alone, moved as little as needed for every sensor's correction to fit the bound (sensors
  // that drift apart both ways need it), or half way between the extremes when none fits.
  const double bound =
      std::min(limits_.max_step_deg, limits_.max_rate_deg_per_min * since_s / 60.0);
  const double lo = weighed.back() - bound, hi = weighed.front() + bound;
  const double common =
      lo <= hi ? std::clamp(median, lo, hi) : 0.5 * (weighed.front() + weighed.back());
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    if (!(gate.weights[i] > 0)) continue;
    out[i] = std::clamp(AngleDifferenceDeg(turn[i], common), -bound, bound);
    total_[i] += out[i];
  }
  return out;
}

}  // namespace emotion

#include "model/timeline.h"

#include <algorithm>

namespace emotion::render {

Pose PoseAt(const Take& take, double t) {
  const std::vector<Frame>& f = take.frames;
  if (t <= f.front().time_s) return f.front().pose;
  if (t >= f.back().time_s) return f.back().pose;
  const auto after = std::upper_bound(f.begin(), f.end(), t,
                                      [](double v, const Frame& fr) { return v < fr.time_s; });
  const Frame& b = *after;
  const Frame& a = *(after - 1);
  const double span = b.time_s - a.time_s;
  const double u = span > 0 ? (t - a.time_s) / span : 0.0;
  Pose p;
  for (std::size_t i = 0; i < kSegmentCount; ++i) p[i] = Slerp(a.pose[i], b.pose[i], u);
  return p;
}

std::vector<double> MilestoneTimes(const Take& take) {
  std::vector<double> times;
  for (const Frame& f : take.frames) {
    if (f.milestone != 0) times.push_back(f.time_s);
  }
  return times;
}

double ProgressAt(const std::vector<double>& marks, double start_s, double t) {
  if (marks.empty()) return 0.0;
  const double n = static_cast<double>(marks.size());
  double from = start_s;
  for (std::size_t k = 0; k < marks.size(); ++k) {
    if (t <= marks[k]) {
      const double span = marks[k] - from;
      const double u = span > 0 ? std::clamp((t - from) / span, 0.0, 1.0) : 1.0;
      return (static_cast<double>(k) + u) / n;
    }
    from = marks[k];
  }
  return 1.0;
}

double TimeAtProgress(const std::vector<double>& marks, double start_s, double progress) {
  if (marks.empty()) return start_s;
  const double n = static_cast<double>(marks.size());
  const double scaled = std::clamp(progress, 0.0, 1.0) * n;
  const auto k = std::min(static_cast<std::size_t>(scaled), marks.size() - 1);
  const double from = k == 0 ? start_s : marks[k - 1];
  return from + (scaled - static_cast<double>(k)) * (marks[k] - from);
}

JointCurves JointAngleCurves(const Take& take) {
  JointCurves curves;
  if (take.frames.empty()) return curves;
  const std::vector<double> marks = MilestoneTimes(take);
  const double start = take.frames.front().time_s;
  for (std::size_t i = 0; i < kCurveSamples; ++i) {
    const double progress = static_cast<double>(i) / static_cast<double>(kCurveSamples - 1);
    const double t = marks.empty() ? start + progress * take.DurationS()
                                   : TimeAtProgress(marks, start, progress);
    const Pose p = PoseAt(take, t);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      curves[s].push_back(static_cast<float>(GeodesicAngleDeg(Identity(), p[s])));
    }
  }
  return curves;
}

}  // namespace emotion::render

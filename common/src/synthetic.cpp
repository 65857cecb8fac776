#include "emotion/synthetic.h"

#include <algorithm>
#include <cmath>

#include "emotion/joint_angles.h"
#include "emotion/playback.h"
#include "emotion/routine.h"

namespace emotion {
namespace {

constexpr double kMinTempo = 0.05, kMaxTempo = 20.0;
constexpr double kFaultRampS = 0.3;  // faults fade in and out (minimum jerk) over this long

// splitmix64 (Steele, Lea & Flood, "Fast splittable pseudorandom number generators", 2014):
// the same sequence on every platform, unlike std::normal_distribution.
class Random {
 public:
  explicit Random(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double Normal() {                                                           // Box-Muller
    const double u = 1.0 - Uniform();                                         // (0, 1]
    const double v = Uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * kPi * v);
  }
  Vec3 UnitVector() {
    for (;;) {
      const Vec3 v(Normal(), Normal(), Normal());
      const double n = glm::length(v);
      if (n > 1e-6) return v / n;
    }
  }

 private:
  std::uint64_t state_;
};

double Tempo(double factor) {
  if (!std::isfinite(factor)) return 1.0;
  return std::clamp(factor, kMinTempo, kMaxTempo);
}

// A rotation of |v| radians about v.
Quat RotationVector(const Vec3& v) {
  const double angle = glm::length(v);
  if (angle < 1e-15) return Identity();
  return AxisAngleDeg(v / angle, angle * kDegPerRad);
}

Pose InterpolatedPose(const Take& take, double t) {
  const std::size_t j = FrameAtTime(take, t);
  if (j + 1 >= take.frames.size()) return take.frames[j].pose;
  const Frame& a = take.frames[j];
  const Frame& b = take.frames[j + 1];
  const double span = b.time_s - a.time_s;
  const double u = span > 0 ? std::clamp((t - a.time_s) / span, 0.0, 1.0) : 0.0;
  Pose p;
  for (std::size_t s = 0; s < kSegmentCount; ++s)
    p[s] = glm::normalize(Slerp(a.pose[s], b.pose[s], u));
  return p;
}

// Fault strength in [0, 1] at player time t: 1 inside runs of consecutive faulted routine
// segments, fading in and out at the ends of each run.
double FaultStrength(const JointFault& fault, const std::vector<double>& knots, double t) {
  if (fault.in_segments.empty()) return 1.0;
  const std::size_t n = knots.size() - 2;  // milestones; segment k spans [knots[k-1], knots[k]]
  auto faulted = [&](std::size_t k) {
    return k >= 1 && k <= n &&
           std::find(fault.in_segments.begin(), fault.in_segments.end(), k) !=
               fault.in_segments.end();
  };
  std::size_t k = 1;
  while (k <= n && t > knots[k]) ++k;
  if (!faulted(k)) return 0.0;
  std::size_t first = k, last = k;
  while (faulted(first - 1)) --first;
  while (faulted(last + 1)) ++last;
  const double start = knots[first - 1], end = knots[last];
  const double ramp = std::min(kFaultRampS, (end - start) / 4.0);
  if (ramp <= 0) return 1.0;
  return std::min({1.0, MinimumJerk(std::clamp((t - start) / ramp, 0.0, 1.0)),
                   MinimumJerk(std::clamp((end - t) / ramp, 0.0, 1.0))});
}

// The inverse of MinimumJerk on [0, 1], by bisection (it is increasing there).
double InverseMinimumJerk(double s) {
  double lo = 0, hi = 1;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (MinimumJerk(mid) < s ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// When the expert starts moving in the frames [begin, end]: the time of the last frame still in
// the first frame's pose (the hold of the previous milestone).
double MoveStart(const Take& expert, std::size_t begin, std::size_t end) {
  std::size_t f = begin;
  while (
      f + 1 <= end &&
      GeodesicAngleRad(expert.frames[begin].pose[0], expert.frames[f + 1].pose[0]) < 1e-9 && [&] {
        for (std::size_t s = 1; s < kSegmentCount; ++s) {
          if (GeodesicAngleRad(expert.frames[begin].pose[s], expert.frames[f + 1].pose[s]) >= 1e-9)
            return false;
        }
        return true;
      }()) {
    ++f;
  }
  return expert.frames[f].time_s;
}

// Expert time for player time `local` into a segment whose movement is made in two halves with a
// stop between: the hold before the movement at the segment's tempo, then the path fraction of
// each half along a minimum-jerk profile, mapped back through the expert's own (minimum-jerk)
// movement from move_start to end.
double PausedExpertTime(double local, double begin, double move_start, double end, double factor,
                        double pause_s) {
  const double hold = (move_start - begin) * factor;
  if (local <= hold) return begin + local / factor;
  const double half = 0.5 * (end - move_start) * factor;
  const double into = local - hold;
  double progress = 0.5;
  if (half <= 0) return end;
  if (into < half) {
    progress = 0.5 * MinimumJerk(into / half);
  } else if (into > half + pause_s) {
    progress = 0.5 + 0.5 * MinimumJerk((into - half - pause_s) / half);
  }
  return move_start + InverseMinimumJerk(progress) * (end - move_start);
}

}  // namespace

Take MakeSyntheticPlayer(const Take& expert, const SyntheticPlayerOptions& options) {
  Take player;
  player.info = expert.info;
  player.info.player = "synthetic";
  player.info.source = "synthetic";
  if (expert.frames.empty()) return player;
  const double rate =
      std::isfinite(expert.info.rate_hz) && expert.info.rate_hz > 0 ? expert.info.rate_hz : 100.0;
  player.info.rate_hz = rate;

  auto marked = MilestoneFrames(expert);
  const std::vector<std::size_t> milestones =
      marked.ok() ? marked.value() : std::vector<std::size_t>{};
  const std::size_t n = milestones.size();

  // Knots of the piecewise-linear time warp: the start, each milestone, the end.
  std::vector<double> expert_knots = {expert.frames.front().time_s};
  for (std::size_t m : milestones) expert_knots.push_back(expert.frames[m].time_s);
  expert_knots.push_back(expert.frames.back().time_s);
  std::vector<double> factors(n + 1);
  for (std::size_t k = 1; k <= n + 1; ++k) {
    const double own = k <= n && k - 1 < options.tempo.size() ? options.tempo[k - 1] : 1.0;
    factors[k - 1] = Tempo(Tempo(own) * Tempo(options.tempo_all));
  }
  // Segments made in two submovements get the stop added to their length.
  std::vector<double> pause(n + 1, 0.0), move_start(n + 1, 0.0);
  const double pause_s =
      std::isfinite(options.pause_s) ? std::clamp(options.pause_s, 0.0, 60.0) : 0.0;
  for (std::uint32_t k : options.pause_in) {
    if (k < 1 || k > n || pause_s <= 0) continue;
    pause[k - 1] = pause_s;
    move_start[k - 1] = MoveStart(expert, k == 1 ? 0 : milestones[k - 2], milestones[k - 1]);
  }
  std::vector<double> knots = {expert_knots[0]};
  for (std::size_t k = 1; k < expert_knots.size(); ++k) {
    knots.push_back(knots.back() + (expert_knots[k] - expert_knots[k - 1]) * factors[k - 1] +
                    pause[k - 1]);
  }

  const double dt = 1.0 / rate;
  const double t0 = knots.front();
  std::size_t frames = static_cast<std::size_t>(std::llround((knots.back() - t0) / dt)) + 1;
  std::vector<std::size_t> marker_frame(n);
  for (std::size_t k = 1; k <= n; ++k) {
    std::size_t f = static_cast<std::size_t>(std::llround((knots[k] - t0) / dt));
    if (k > 1) f = std::max(f, marker_frame[k - 2] + 1);
    marker_frame[k - 1] = f;
  }
  if (n > 0) frames = std::max(frames, marker_frame.back() + 1);

  Random random(options.seed);
  std::array<Vec3, kSegmentCount> tremor_axis{};
  std::array<double, kSegmentCount> tremor_phase{};
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    tremor_axis[s] = random.UnitVector();
    tremor_phase[s] = 2.0 * kPi * random.Uniform();
  }
  std::array<bool, kSegmentCount> limb = {false, false, true, true, true,
                                          true,  true,  true, true, true};
  if (!options.tremor_segments.empty()) {
    limb.fill(false);
    for (Segment s : options.tremor_segments) limb[Index(s)] = true;
  }
  JointFault tremor_window;  // only its segments are used, for the fade in and out
  tremor_window.in_segments = options.tremor_in;
  bool segment_drift = false;
  for (double r : options.segment_drift_deg_per_min) segment_drift |= r != 0 && std::isfinite(r);
  std::vector<Vec3> fault_axis;
  for (const JointFault& f : options.faults) {
    const double len = glm::length(f.axis);
    fault_axis.push_back(std::isfinite(len) && len > 1e-9 ? f.axis / len : Vec3(1, 0, 0));
  }

  player.frames.resize(frames);
  std::size_t next_marker = 0;
  for (std::size_t i = 0; i < frames; ++i) {
    Frame& out = player.frames[i];
    out.time_s = t0 + static_cast<double>(i) * dt;
    const double t = std::min(out.time_s, knots.back());
    std::size_t k = 1;
    while (k < knots.size() - 1 && t > knots[k]) ++k;
    const double e = pause[k - 1] > 0 ? PausedExpertTime(t - knots[k - 1], expert_knots[k - 1],
                                                         move_start[k - 1], expert_knots[k],
                                                         factors[k - 1], pause[k - 1])
                                      : expert_knots[k - 1] + (t - knots[k - 1]) / factors[k - 1];
    Pose pose = InterpolatedPose(expert, e);
    if (next_marker < n && marker_frame[next_marker] == i) {
      out.milestone = static_cast<std::uint32_t>(++next_marker);
      pose = expert.frames[milestones[next_marker - 1]].pose;
    }

    for (std::size_t f = 0; f < options.faults.size(); ++f) {
      const JointFault& fault = options.faults[f];
      const double strength = FaultStrength(fault, knots, t);
      if (strength <= 0 || !std::isfinite(fault.degrees)) continue;
      Quat& q = pose[Index(fault.segment)];
      q = fault.joint_angle
              ? MoveJoint(fault.segment, q, *fault.joint_angle, fault.degrees * strength)
              : AxisAngleDeg(fault_axis[f], fault.degrees * strength) * q;
    }
    const double tremor_strength =
        options.tremor_in.empty() ? 1.0 : FaultStrength(tremor_window, knots, t);
    if (options.tremor_deg > 0 && std::isfinite(options.tremor_deg) && tremor_strength > 0) {
      for (std::size_t s = 0; s < kSegmentCount; ++s) {
        if (!limb[s]) continue;
        const double a =
            tremor_strength * options.tremor_deg *
            std::sin(2.0 * kPi * options.tremor_hz * (out.time_s - t0) + tremor_phase[s]);
        pose[s] = AxisAngleDeg(tremor_axis[s], a) * pose[s];
      }
    }
    if (options.yaw_drift_deg_per_min != 0 && std::isfinite(options.yaw_drift_deg_per_min)) {
      Quat& root = pose[Index(Segment::kPelvis)];
      root = RotZDeg(options.yaw_drift_deg_per_min * (out.time_s - t0) / 60.0) * root;
    }
    const bool noisy = options.noise_deg > 0 && std::isfinite(options.noise_deg);
    if (segment_drift || noisy) {
      Pose global = ToGlobal(pose);
      for (std::size_t s = 0; s < kSegmentCount && segment_drift; ++s) {
        const double rate = options.segment_drift_deg_per_min[s];
        if (rate != 0 && std::isfinite(rate))
          global[s] = RotZDeg(rate * (out.time_s - t0) / 60.0) * global[s];
      }
      const double sigma = noisy ? options.noise_deg * kRadPerDeg : 0.0;
      for (Quat& q : global) {
        if (noisy)
          q = q * RotationVector(Vec3(random.Normal(), random.Normal(), random.Normal()) * sigma);
      }
      pose = ToRelative(global);
    }
    for (Quat& q : pose) q = glm::normalize(q);
    out.pose = pose;
  }
  return player;
}

}  // namespace emotion

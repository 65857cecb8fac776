// Offline feedback. Definitions and score mappings: docs/coach.md, "Feedback".
#include "emotion/feedback.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <optional>
#include <string>
#include <tuple>

#include "emotion/dtw.h"
#include "emotion/filter.h"
#include "emotion/gate.h"
#include "vector_math.h"

namespace emotion {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Score mappings (docs/coach.md, "Scores"): 50 points at these values.
// The pose: the cubic mean of the body segments' error_deg (SegmentErrorDeg along the path), so
// that one limb far off counts as it should and small spread errors do not add up; calibrated on
// real repetitions.
// 100 / (1 + (e / 20)^4): a real repetition's 5-12 degrees keep 85 to 100 points, a pose 20
// degrees off has 50, one limb 50 degrees off (a cubic mean near 25) at most 30.
constexpr double kPoseHalfScoreDeg = 20.0;
constexpr double kPoseCurveExponent = 4.0;
constexpr double kPosePower = 3.0;
// A part whose milestone was skipped scores at most this: the pose was not reached.
constexpr double kSkippedCap = 50.0;
// The overall scores: 100 less the cubic mean of the parts' shortfalls from 100, so that a part
// that failed shows in the session's score and is not averaged away.
constexpr double kOverallPower = 3.0;
constexpr double kTempoHalfScoreRatio = 1.5;   // player duration / expert duration, or inverse
constexpr double kSmoothnessScaleSparc = 3.0;  // SPARC deficit for 100 e^-1 points
// A body segment whose expert rotates less than this in a routine segment does not move there;
// its smoothness is not rated (the SPARC of a still segment is that of its sensor noise).
constexpr double kMovingDeg = 10.0;
constexpr double kPoseShare = 0.5, kTimingShare = 0.25, kSmoothnessShare = 0.25;

// One take, prepared once: per frame the global pose in float (for the alignment and, back in
// double, the pose error), and per body segment the angular speed of its global orientation
// between consecutive frames (what a gyroscope sees), in rad/s, taken after the zero-phase
// low-pass filter (SmoothedSpeeds).
struct PreparedTake {
  const Take* take = nullptr;
  OrientationSequence sequence;
  std::array<std::vector<double>, kSegmentCount> speed;  // frames - 1 values
  std::vector<double> time_s;
  std::vector<std::size_t> milestones;
  double rate_hz = 100;
};

// The angular speed of every body segment (docs/coach.md, "Smoothness"): each quaternion
// component is low-pass filtered forward and backward (after choosing the signs so that
// consecutive quaternions are on the same side), the result renormalised, and the speed is the
// geodesic angle between consecutive filtered orientations over the filtered time step. Sensor
// noise is white and so spread over every frequency up to the Nyquist rate, while movement sits
// below a few hertz: the frame-to-frame speed of a still segment with 0.5 degrees of noise is
// over 100 degrees a second, after the filter a few.
void SmoothedSpeeds(PreparedTake& p, double cutoff_hz) {
  const std::size_t n = p.time_s.size();
  std::vector<double> t = p.time_s;
  ZeroPhaseLowPass(t, cutoff_hz, p.rate_hz);
  std::array<std::vector<double>, 4> c;
  for (auto& v : c) v.resize(n);
  std::vector<double> half_y(n), half_x(n);
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    Quat previous = p.sequence.Get(0, s);
    for (std::size_t f = 0; f < n; ++f) {
      Quat q = p.sequence.Get(f, s);
      if (glm::dot(q, previous) < 0) q = -q;
      previous = q;
      c[0][f] = q.w;
      c[1][f] = q.x;
      c[2][f] = q.y;
      c[3][f] = q.z;
    }
    ZeroPhaseLowPass(c, cutoff_hz, p.rate_hz);
    // GeodesicAngleRad between consecutive orientations, its atan2 evaluated for all at once.
    Quat before = glm::normalize(Quat(c[0][0], c[1][0], c[2][0], c[3][0]));
    for (std::size_t f = 1; f < n; ++f) {
      const Quat q = glm::normalize(Quat(c[0][f], c[1][f], c[2][f], c[3][f]));
      std::tie(half_y[f - 1], half_x[f - 1]) = GeodesicHalfAngleArgs(before, q);
      before = q;
    }
    std::vector<double>& speed = p.speed[s];
    Atan2Many(half_y.data(), half_x.data(), speed.data(), n - 1);
    for (std::size_t f = 1; f < n; ++f) {
      const double dt = t[f] - t[f - 1];
      speed[f - 1] = 2.0 * speed[f - 1] / (dt > 0 ? dt : 1.0 / p.rate_hz);
    }
  }
}

Result<PreparedTake> Prepare(const Take& take, const char* which, const FeedbackOptions& options) {
  const std::string where = std::string(which) + " take";
  if (take.frames.empty()) return Status::InvalidArgument("the " + where + " has no frames");
  if (take.frames.size() > options.max_frames) {
    return Status::InvalidArgument("the " + where + " has " + std::to_string(take.frames.size()) +
                                   " frames; feedback takes at most " +
                                   std::to_string(options.max_frames));
  }
  if (Status s = ValidateInfo(take.info); !s.ok()) return s.WithContext(where);
  auto milestones = MilestoneFrames(take);
  if (!milestones.ok()) return milestones.status().WithContext(where);

  PreparedTake p;
  p.take = &take;
  p.milestones = std::move(milestones.value());
  p.rate_hz = take.info.rate_hz;
  const std::size_t n = take.frames.size();
  p.sequence = OrientationSequence(n);
  p.time_s.resize(n);
  for (auto& s : p.speed) s.resize(n - 1);
  double previous_time = 0;
  for (std::size_t f = 0; f < n; ++f) {
    Frame frame = take.frames[f];
    if (Status s = ValidateFrame(frame, previous_time); !s.ok()) {
      return s.WithContext(where + ": frame " + std::to_string(f));
    }
    previous_time = frame.time_s;
    p.time_s[f] = frame.time_s;
    p.sequence.Set(f, ToGlobal(frame.pose));
  }
  SmoothedSpeeds(p, options.speed_cutoff_hz);
  return p;
}

// The seed's metric, made independent of the pose: the Euler angles (docs/conventions.md §4) of
// the rotation that takes the expert's relative orientation to the player's, in the parent's
// frame (for the pelvis, the heading-aligned global one in the world's), |yaw| + |pitch| + |roll|
// over 3. The difference of the two orientations' own Euler angles, which the seed compared,
// jumps where a pose nears pitch 90 degrees (a forward bend, downward dog); this does not, and
// the same error reads the same in every pose.
double SeedEulerDeg(const Quat& player, const Quat& expert) {
  const EulerDeg e = EulerFromQuat(player * Inverse(expert));
  return (std::abs(e.yaw) + std::abs(e.pitch) + std::abs(e.roll)) / 3.0;
}

// Frames of routine segment k (1-based): milestone k-1 (the first frame for k = 1) to milestone
// k inclusive; the whole take when it has no milestones.
FrameRange SegmentRange(const PreparedTake& p, std::size_t k) {
  if (p.milestones.empty()) return {0, p.time_s.size()};
  const std::size_t begin = k == 1 ? 0 : p.milestones[k - 2];
  return {begin, p.milestones[k - 1] + 1};
}

double HalfScore(double x, double half) { return 100.0 / (1.0 + (x / half) * (x / half)); }

double PoseScore(double error_deg) {
  if (!std::isfinite(error_deg)) return 0.0;
  return 100.0 / (1.0 + std::pow(error_deg / kPoseHalfScoreDeg, kPoseCurveExponent));
}

// (sum w x^p / sum w)^(1/p) over the finite values.
double PowerMean(const std::vector<std::pair<double, double>>& weighted, double power) {
  double sum = 0, weights = 0;
  for (const auto& [w, x] : weighted) {
    if (!std::isfinite(x) || !(w > 0)) continue;
    sum += w * std::pow(std::abs(x), power);
    weights += w;
  }
  return weights > 0 ? std::pow(sum / weights, 1.0 / power) : kNaN;
}

// 100 less the power mean of the shortfalls from 100.
double OverallOf(const std::vector<double>& scores) {
  std::vector<std::pair<double, double>> shortfalls;
  for (double x : scores) shortfalls.emplace_back(1.0, 100.0 - x);
  const double m = PowerMean(shortfalls, kOverallPower);
  return std::isfinite(m) ? 100.0 - m : 0.0;
}

double TimingScore(double tempo_ratio) {
  if (!std::isfinite(tempo_ratio) || tempo_ratio <= 0) return 0.0;
  return HalfScore(std::log(tempo_ratio), std::log(kTempoHalfScoreRatio));
}

double SmoothnessScore(double player_sparc, double expert_sparc) {
  if (!std::isfinite(player_sparc) || !std::isfinite(expert_sparc)) return 100.0;
  const double deficit = std::max(0.0, expert_sparc - player_sparc);
  return 100.0 * std::exp(-deficit / kSmoothnessScaleSparc);
}

std::vector<double> Slice(const std::vector<double>& speed, FrameRange r) {
  // Speeds between consecutive frames of the range: r.size() - 1 values.
  if (r.size() < 2) return {};
  return {speed.begin() + static_cast<std::ptrdiff_t>(r.begin),
          speed.begin() + static_cast<std::ptrdiff_t>(r.end - 1)};
}

// Mean of the finite values, NaN if there are none.
double FiniteMean(const std::vector<double>& v) {
  double sum = 0;
  std::size_t n = 0;
  for (double x : v) {
    if (std::isfinite(x)) {
      sum += x;
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<double>(n) : kNaN;
}

// atan2 and asin calls gathered, then evaluated all at once (vector_math.h, several times faster
// than one at a time), then read back in the order they were asked for.
class AngleBatch {
 public:
  void Atan2(double y, double x) {
    atan2_y_.push_back(y);
    atan2_x_.push_back(x);
  }
  void Asin(double x) { asin_x_.push_back(x); }
  void Evaluate() {
    atan2_.resize(atan2_y_.size());
    asin_.resize(asin_x_.size());
    Atan2Many(atan2_y_.data(), atan2_x_.data(), atan2_.data(), atan2_.size());
    AsinMany(asin_x_.data(), asin_.data(), asin_.size());
    next_atan2_ = next_asin_ = 0;
  }
  double NextAtan2() { return atan2_[next_atan2_++]; }
  double NextAsin() { return asin_[next_asin_++]; }
  void Clear() {
    for (auto* v : {&atan2_y_, &atan2_x_, &asin_x_}) v->clear();
  }

 private:
  std::vector<double> atan2_y_, atan2_x_, asin_x_, atan2_, asin_;
  std::size_t next_atan2_ = 0, next_asin_ = 0;
};

// The seed's Euler metric (SeedEulerDeg) through the batch: asked for with Ask, read back with
// Take in the same order. Near gimbal lock EulerFromQuat itself is used, at once.
struct SeedEulerBatch {
  AngleBatch& angles;
  std::vector<double> exact;  // the values of those near gimbal lock, in order
  std::vector<bool> near;     // per Ask, whether it was near gimbal lock
  std::size_t next = 0, next_exact = 0;

  void Ask(const Quat& player, const Quat& expert) {
    const Quat d = player * Inverse(expert);
    const EulerArgs a = EulerArgsOf(d);
    near.push_back(a.near_gimbal_lock);
    if (a.near_gimbal_lock) {
      exact.push_back(SeedEulerDeg(player, expert));
      return;
    }
    angles.Asin(a.sin_pitch);
    angles.Atan2(a.yaw_y, a.yaw_x);
    angles.Atan2(a.roll_y, a.roll_x);
  }
  double Take() {
    if (near[next++]) return exact[next_exact++];
    const double pitch = angles.NextAsin();
    const double yaw = angles.NextAtan2();
    const EulerDeg e = EulerFromAngles(pitch, yaw, angles.NextAtan2());
    return (std::abs(e.yaw) + std::abs(e.pitch) + std::abs(e.roll)) / 3.0;
  }
  void Clear() {
    exact.clear();
    near.clear();
    next = next_exact = 0;
  }
};

// Pose per body segment along the warping path, and the segment's weighted means and score. In
// every pair of frames the player is turned about world Z by the heading that best aligns the
// pelvises (AligningHeadingDeg). The path is taken in chunks: for each, every angle's arguments
// first, then the angles all at once, then their sums.
void RatePose(SegmentFeedback& seg, const DtwPath& path, const PreparedTake& expert, FrameRange re,
              const PreparedTake& player, FrameRange rp, const FeedbackOptions& options,
              double weight_sum) {
  constexpr std::size_t pelvis = Index(Segment::kPelvis);
  constexpr std::size_t kChunkSteps = 256;
  std::array<double, kSegmentCount> geodesic{}, error{}, euler{};
  thread_local AngleBatch angles;
  SeedEulerBatch seed{angles, {}, {}};
  for (std::size_t first = 0; first < path.steps.size(); first += kChunkSteps) {
    const std::size_t last = std::min(path.steps.size(), first + kChunkSteps);
    angles.Clear();
    seed.Clear();
    for (std::size_t k = first; k < last; ++k) {
      const std::size_t pf = rp.begin + path.steps[k].first, ef = re.begin + path.steps[k].second;
      // In double from the float orientations: exact to float precision.
      const Quat expert_pelvis = expert.sequence.Get(ef, pelvis);
      const Quat turn = RotZDeg(AligningHeadingDeg(player.sequence.Get(pf, pelvis), expert_pelvis));
      const Pose& player_relative = player.take->frames[pf].pose;
      const Pose& expert_relative = expert.take->frames[ef].pose;
      for (std::size_t s = 0; s < kSegmentCount; ++s) {
        const Quat aligned = turn * player.sequence.Get(pf, s);
        const Quat target = expert.sequence.Get(ef, s);
        const auto [gy, gx] = GeodesicHalfAngleArgs(target, aligned);
        angles.Atan2(gy, gx);
        // SegmentErrorDeg is the geodesic angle where the twist counts whole: not taken twice.
        const auto segment = static_cast<Segment>(s);
        if (TwistWeight(segment) != 1.0) {
          const auto [ey, ex] = SegmentErrorArgs(segment, aligned, target);
          angles.Atan2(ey, ex);
        }
        if (s == pelvis) {
          seed.Ask(aligned, expert_pelvis);
        } else {
          seed.Ask(player_relative[s], expert_relative[s]);
        }
      }
    }
    angles.Evaluate();
    for (std::size_t k = first; k < last; ++k) {
      for (std::size_t s = 0; s < kSegmentCount; ++s) {
        const double g = 2.0 * angles.NextAtan2() * kDegPerRad;
        geodesic[s] += g;
        error[s] +=
            TwistWeight(static_cast<Segment>(s)) == 1.0 ? g : 2.0 * angles.NextAtan2() * kDegPerRad;
        euler[s] += seed.Take();
      }
    }
  }
  const double steps = static_cast<double>(path.steps.size());
  std::vector<std::pair<double, double>> weighted;
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    BoneFeedback& b = seg.bones[i];
    b.geodesic_deg = geodesic[i] / steps;
    b.error_deg = error[i] / steps;
    b.euler_deg = euler[i] / steps;
    const double w = options.weights[i] / weight_sum;
    seg.pose.geodesic_deg += w * b.geodesic_deg;
    seg.pose.euler_deg += w * b.euler_deg;
    weighted.emplace_back(w, b.error_deg);
  }
  seg.pose.error_deg = PowerMean(weighted, kPosePower);
  seg.pose.score = PoseScore(seg.pose.error_deg);

  std::vector<Segment> order;
  for (Segment s : kAllSegments) {
    if (options.weights[Index(s)] > 0) order.push_back(s);
  }
  std::stable_sort(order.begin(), order.end(), [&](Segment a, Segment b) {
    return seg.bones[Index(a)].error_deg > seg.bones[Index(b)].error_deg;
  });
  order.resize(std::min(order.size(), options.worst_bones));
  seg.worst_bones = std::move(order);
}

// The joints that were off as the player reached milestone k, each joint angle's deviation
// averaged: in a live take over the player's hold at the gate (the last min(wait, gate hold)
// seconds of the segment) against the milestone pose the gate compared it with; otherwise along
// the warping path over the expert's last half second of the segment, its arrival in the pose.
void RateDeviations(SegmentFeedback& seg, std::uint32_t k, const DtwPath& path,
                    const PreparedTake& expert, FrameRange re, const PreparedTake& player,
                    FrameRange rp, const FeedbackOptions& options) {
  constexpr double kWindowS = 0.5;
  double hold_s = 0;
  if (k - 1 < options.wait_s.size() && k - 1 < options.gate_hold_s.size() &&
      std::isfinite(options.wait_s[k - 1]) && std::isfinite(options.gate_hold_s[k - 1])) {
    hold_s = std::min(options.wait_s[k - 1], options.gate_hold_s[k - 1]);
  }
  std::vector<std::pair<std::size_t, std::size_t>> pairs;  // (player frame, expert frame)
  if (hold_s > 0) {
    const double from_s = player.time_s[rp.end - 1] - hold_s;
    for (std::size_t f = rp.begin; f < rp.end; ++f) {
      if (player.time_s[f] >= from_s) pairs.emplace_back(f, re.end - 1);
    }
  } else {
    const double from_s = expert.time_s[re.end - 1] - kWindowS;
    for (const auto& [pi, ei] : path.steps) {
      if (expert.time_s[re.begin + ei] >= from_s) pairs.emplace_back(rp.begin + pi, re.begin + ei);
    }
  }
  std::vector<JointDeviation> mean;
  for (const auto& [pf, ef] : pairs) {
    const std::vector<JointDeviation> d =
        JointDeviations(player.take->frames[pf].pose, expert.take->frames[ef].pose);
    if (mean.empty()) {
      mean = d;
    } else {
      for (std::size_t i = 0; i < d.size(); ++i) mean[i].degrees += d[i].degrees;
    }
  }
  for (JointDeviation& d : mean) {
    d.degrees /= static_cast<double>(pairs.size());
    if (options.weights[Index(d.segment)] > 0 && std::abs(d.degrees) >= kDeviationDeg) {
      seg.deviations.push_back(d);
    }
  }
  std::stable_sort(seg.deviations.begin(), seg.deviations.end(),
                   [](const JointDeviation& a, const JointDeviation& b) {
                     return std::abs(a.degrees) > std::abs(b.degrees);
                   });
  if (seg.deviations.size() > 3) seg.deviations.resize(3);
}

// SPARC and LDLJ of every body segment that moves, and the segment's means and score.
void RateSmoothness(SegmentFeedback& seg, const PreparedTake& expert, FrameRange re,
                    const PreparedTake& player, FrameRange rp, const FeedbackOptions& options) {
  std::vector<double> p_sparc, e_sparc, p_ldlj, e_ldlj, scores;
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    BoneFeedback& b = seg.bones[i];
    b.player_sparc = b.expert_sparc = b.player_ldlj = b.expert_ldlj = kNaN;
    const std::vector<double> es = Slice(expert.speed[i], re);
    const double expert_travel_deg =
        std::accumulate(es.begin(), es.end(), 0.0) / expert.rate_hz * kDegPerRad;
    if (!(options.weights[i] > 0) || expert_travel_deg < kMovingDeg) continue;
    const std::vector<double> ps = Slice(player.speed[i], rp);
    b.player_sparc = Sparc(ps, player.rate_hz);
    b.expert_sparc = Sparc(es, expert.rate_hz);
    b.player_ldlj = Ldlj(ps, player.rate_hz);
    b.expert_ldlj = Ldlj(es, expert.rate_hz);
    p_sparc.push_back(b.player_sparc);
    e_sparc.push_back(b.expert_sparc);
    p_ldlj.push_back(b.player_ldlj);
    e_ldlj.push_back(b.expert_ldlj);
    scores.push_back(SmoothnessScore(b.player_sparc, b.expert_sparc));
  }
  seg.smoothness.player_sparc = FiniteMean(p_sparc);
  seg.smoothness.expert_sparc = FiniteMean(e_sparc);
  seg.smoothness.player_ldlj = FiniteMean(p_ldlj);
  seg.smoothness.expert_ldlj = FiniteMean(e_ldlj);
  seg.smoothness.score = scores.empty() ? 100.0 : FiniteMean(scores);
}

// Tempo ratio, the wait at the gate, and the timing score (docs/coach.md, "Timing").
void RateTiming(SegmentFeedback& seg, std::uint32_t k, const FeedbackOptions& options) {
  const double expert_s = seg.expert_end_s - seg.expert_start_s;
  const double player_s = seg.player_end_s - seg.player_start_s;
  seg.timing.tempo_ratio = expert_s > 0 ? player_s / expert_s : (player_s > 0 ? kNaN : 1.0);
  if (k - 1 < options.wait_s.size() && std::isfinite(options.wait_s[k - 1])) {
    seg.timing.wait_s = std::max(0.0, options.wait_s[k - 1]);
  }
  double required_hold_s = 0;
  if (k - 1 < options.gate_hold_s.size() && std::isfinite(options.gate_hold_s[k - 1])) {
    required_hold_s = std::clamp(options.gate_hold_s[k - 1], 0.0, seg.timing.wait_s);
  }
  const double scored_s = std::max(0.0, player_s - required_hold_s);
  seg.timing.score = TimingScore(expert_s > 0 ? scored_s / expert_s : seg.timing.tempo_ratio);
}

// The player's orientations in a segment as the alignment sees them: with the posture held
// through the segment taken out. During a movement, a posture held off along the direction of the
// movement (the whole body 10 degrees further into a forward bend) looks exactly like being ahead
// in time, and the warping path would take it for that and hide most of it. So each joint's
// offset from the expert, P_rel E_rel^-1 in its parent's frame (the pelvis heading-aligned, in the
// world's), is measured at both ends of the segment, where both stand in the milestone poses, and
// their mean is removed from every frame before aligning. A player who is only ahead or behind
// has no offset there, and one who holds a joint off keeps it in what is reported, which is
// computed from the recorded orientations along the path.
OrientationSequence PostureRemoved(const PreparedTake& player, FrameRange rp,
                                   const PreparedTake& expert, FrameRange re) {
  constexpr std::size_t pelvis = Index(Segment::kPelvis);
  constexpr std::size_t kEndFrames = 10;
  const std::size_t ends =
      std::max<std::size_t>(1, std::min({kEndFrames, rp.size() / 4, re.size() / 4}));
  // The offsets of frame pairs (player f, expert g) summed into `sum`, and the heading turn.
  std::array<Quat, kSegmentCount> start{}, end{};
  double start_turn = 0, end_turn = 0;
  auto add = [&](std::size_t f, std::size_t g, std::array<Quat, kSegmentCount>& sum, double& turn) {
    const Pose& p = player.take->frames[f].pose;
    const Pose& e = expert.take->frames[g].pose;
    const double psi = AligningHeadingDeg(p[pelvis], e[pelvis]);
    turn += AngleDifferenceDeg(psi, 0.0);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      const Quat mine = s == pelvis ? RotZDeg(psi) * p[s] : p[s];
      const Quat offset = mine * Inverse(e[s]);
      sum[s] += glm::dot(offset, sum[s]) < 0 ? -offset : offset;
    }
  };
  for (std::size_t i = 0; i < ends; ++i) {
    add(rp.begin + i, re.begin + i, start, start_turn);
    add(rp.end - 1 - i, re.end - 1 - i, end, end_turn);
  }
  Pose offset;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    offset[s] = Slerp(glm::normalize(start[s]), glm::normalize(end[s]), 0.5);
  }
  // The pelvis's offset is in the expert's heading; the player's frames are in their own.
  const double psi = (start_turn + end_turn) / (2.0 * static_cast<double>(ends));
  offset[pelvis] = RotZDeg(-psi) * offset[pelvis] * RotZDeg(psi);

  OrientationSequence out(rp.size());
  for (std::size_t f = rp.begin; f < rp.end; ++f) {
    Pose relative = player.take->frames[f].pose;
    for (std::size_t s = 0; s < kSegmentCount; ++s) relative[s] = Inverse(offset[s]) * relative[s];
    out.Set(f - rp.begin, ToGlobal(relative));
  }
  return out;
}

SegmentFeedback RateSegment(std::uint32_t k, const PreparedTake& expert, const PreparedTake& player,
                            const FeedbackOptions& options, double weight_sum,
                            DtwWorkspace& workspace) {
  const FrameRange re = SegmentRange(expert, k);
  const FrameRange rp = SegmentRange(player, k);
  SegmentFeedback seg;
  seg.index = k;
  seg.expert_start_s = expert.time_s[re.begin];
  seg.expert_end_s = expert.time_s[re.end - 1];
  seg.player_start_s = player.time_s[rp.begin];
  seg.player_end_s = player.time_s[rp.end - 1];

  DtwOptions dtw;
  dtw.band_fraction = options.band_fraction;
  dtw.coarse_factor = options.coarse_factor;
  dtw.refine_radius = options.refine_radius;
  dtw.weights = options.weights;
  if (std::isfinite(options.band_min_s) && options.band_min_s > 0) {
    dtw.min_half_width =
        static_cast<std::size_t>(std::ceil(std::min(options.band_min_s, 3600.0) * player.rate_hz));
  }
  if (k - 1 < options.wait_s.size() && std::isfinite(options.wait_s[k - 1]) &&
      options.wait_s[k - 1] > 0) {
    // A live take: the player's segment ends when the gate completed, wait_s after the expert
    // stopped at the milestone.
    dtw.end_hold_rows = static_cast<std::size_t>(
        std::llround(std::min(options.wait_s[k - 1], 3600.0) * player.rate_hz));
  }
  const OrientationSequence aligned = PostureRemoved(player, rp, expert, re);
  const DtwPath path = Align(aligned, {0, rp.size()}, expert.sequence, re, dtw, &workspace);
  RatePose(seg, path, expert, re, player, rp, options, weight_sum);
  RateDeviations(seg, k, path, expert, re, player, rp, options);
  RateSmoothness(seg, expert, re, player, rp, options);
  RateTiming(seg, k, options);
  const auto& skipped = player.take->info.skipped_milestones;
  seg.skipped = std::find(skipped.begin(), skipped.end(), k) != skipped.end();
  seg.gate_tolerance_deg =
      k - 1 < options.gate_tolerance_deg.size() ? options.gate_tolerance_deg[k - 1] : kNaN;
  if (seg.skipped) seg.pose.score = std::min(seg.pose.score, kSkippedCap);
  // Good timing and smoothness do not make up for a pose that was not there.
  seg.score =
      std::min(seg.pose.score, kPoseShare * seg.pose.score + kTimingShare * seg.timing.score +
                                   kSmoothnessShare * seg.smoothness.score);
  return seg;
}

}  // namespace

Result<Feedback> ComputeFeedback(const Take& expert_take, const Take& player_take,
                                 const FeedbackOptions& given_options) {
  // A segment either take did not wear is left out as one of weight 0 is (§11).
  FeedbackOptions options = given_options;
  double weight_sum = 0;
  for (Segment s : kAllSegments) {
    double& w = options.weights[Index(s)];
    if (!std::isfinite(w) || w < 0) {
      return Status::InvalidArgument("weight of " + std::string(SegmentName(s)) + " is " +
                                     std::to_string(w) + "; weights must be finite and >= 0");
    }
    if (!expert_take.info.worn.Has(s) || !player_take.info.worn.Has(s)) w = 0;
    weight_sum += w;
  }
  if (!(weight_sum > 0)) {
    return Status::InvalidArgument("every body segment has weight 0 or is not worn (expert: " +
                                   SegmentSetNames(expert_take.info.worn) +
                                   "; player: " + SegmentSetNames(player_take.info.worn) + ")");
  }
  if (!(options.speed_cutoff_hz >= 0) || !std::isfinite(options.speed_cutoff_hz)) {
    return Status::InvalidArgument(
        "speed_cutoff_hz must be 0 (no filter) or a positive number of hertz");
  }
  if (!expert_take.info.routine.empty() && !player_take.info.routine.empty() &&
      expert_take.info.routine != player_take.info.routine) {
    return Status::InvalidArgument("the player take is of routine '" + player_take.info.routine +
                                   "', the expert take of '" + expert_take.info.routine + "'");
  }
  // Both takes on the segments both wore, so that their relative orientations (the words, the
  // Euler differences) mean the same joints (OnWornSegments, take.h).
  const SegmentSet both =
      *SegmentSet::FromBits(expert_take.info.worn.bits() & player_take.info.worn.bits());
  std::optional<Take> expert_on_both, player_on_both;
  const auto on_both = [&](const Take& take, std::optional<Take>& copy) -> const Take& {
    if (take.info.worn == both) return take;
    copy = take;
    copy->info.worn = both;
    for (Frame& f : copy->frames) f.pose = OnWornSegments(f.pose, both);
    return *copy;
  };
  auto expert = Prepare(on_both(expert_take, expert_on_both), "expert", options);
  if (!expert.ok()) return expert.status();
  auto player = Prepare(on_both(player_take, player_on_both), "player", options);
  if (!player.ok()) return player.status();
  if (expert->milestones.size() != player->milestones.size()) {
    return Status::InvalidArgument("the expert take has " +
                                   std::to_string(expert->milestones.size()) +
                                   " milestones and the player take " +
                                   std::to_string(player->milestones.size()) + "; they must match");
  }

  Feedback fb;
  const std::size_t count = std::max<std::size_t>(1, expert->milestones.size());
  fb.segments.reserve(count);
  DtwWorkspace workspace;
  for (std::size_t k = 1; k <= count; ++k) {
    fb.segments.push_back(RateSegment(static_cast<std::uint32_t>(k), *expert, *player, options,
                                      weight_sum, workspace));
  }
  double worst = std::numeric_limits<double>::infinity();
  std::vector<double> pose, timing, smoothness, combined;
  for (const SegmentFeedback& s : fb.segments) {
    pose.push_back(s.pose.score);
    timing.push_back(s.timing.score);
    smoothness.push_back(s.smoothness.score);
    combined.push_back(s.score);
    if (s.score < worst) {
      worst = s.score;
      fb.worst_segment = s.index;
    }
  }
  fb.overall.pose_score = OverallOf(pose);
  fb.overall.timing_score = OverallOf(timing);
  fb.overall.smoothness_score = OverallOf(smoothness);
  fb.overall.score = OverallOf(combined);
  return fb;
}

std::string JsonString(std::string_view v) {
  std::string out;
  out += '"';
  for (const char ch : v) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\b':
        out += "\\b";
        break;
      case '\f':
        out += "\\f";
        break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += ch;
        }
    }
  }
  out += '"';
  return out;
}

namespace {

// A minimal JSON writer: objects and arrays with commas placed for us, strings escaped
// (RFC 8259 section 7), non-finite numbers written as null.
class JsonWriter {
 public:
  JsonWriter& Open(char bracket) {
    Separate();
    out_ += bracket;
    first_ = true;
    return *this;
  }
  JsonWriter& Close(char bracket) {
    out_ += bracket;
    first_ = false;
    return *this;
  }
  JsonWriter& Key(std::string_view key) {
    Separate();
    String(key);
    out_ += ':';
    first_ = true;  // the value follows without a comma
    return *this;
  }
  JsonWriter& Number(double v, int decimals = 4) {
    Separate();
    if (!std::isfinite(v)) {
      out_ += "null";
    } else {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
      out_ += buf;
    }
    return *this;
  }
  JsonWriter& Integer(std::uint64_t v) {
    Separate();
    out_ += std::to_string(v);
    return *this;
  }
  JsonWriter& Bool(bool v) {
    Separate();
    out_ += v ? "true" : "false";
    return *this;
  }
  JsonWriter& Text(std::string_view v) {
    Separate();
    String(v);
    return *this;
  }
  JsonWriter& Field(std::string_view key, double v, int decimals = 4) {
    return Key(key).Number(v, decimals);
  }
  std::string Take() { return std::move(out_); }

 private:
  void Separate() {
    if (!first_) out_ += ',';
    first_ = false;
  }
  void String(std::string_view v) { out_ += JsonString(v); }
  std::string out_;
  bool first_ = true;
};

}  // namespace

std::string FeedbackToJson(const Feedback& fb) {
  JsonWriter j;
  j.Open('{');
  j.Key("overall").Open('{');
  j.Field("score", fb.overall.score, 2).Field("pose_score", fb.overall.pose_score, 2);
  j.Field("timing_score", fb.overall.timing_score, 2);
  j.Field("smoothness_score", fb.overall.smoothness_score, 2).Close('}');
  j.Key("worst_segment").Integer(fb.worst_segment);
  j.Key("segments").Open('[');
  for (const SegmentFeedback& s : fb.segments) {
    j.Open('{');
    j.Key("index").Integer(s.index);
    j.Key("score").Number(s.score, 2);
    j.Key("expert")
        .Open('{')
        .Field("start_s", s.expert_start_s, 3)
        .Field("end_s", s.expert_end_s, 3)
        .Close('}');
    j.Key("player")
        .Open('{')
        .Field("start_s", s.player_start_s, 3)
        .Field("end_s", s.player_end_s, 3)
        .Close('}');
    j.Key("pose")
        .Open('{')
        .Field("euler_deg", s.pose.euler_deg)
        .Field("geodesic_deg", s.pose.geodesic_deg);
    j.Field("error_deg", s.pose.error_deg).Field("score", s.pose.score, 2).Close('}');
    j.Key("timing")
        .Open('{')
        .Field("tempo_ratio", s.timing.tempo_ratio)
        .Field("wait_s", s.timing.wait_s, 3);
    j.Field("score", s.timing.score, 2).Close('}');
    j.Key("smoothness").Open('{');
    j.Field("player_sparc", s.smoothness.player_sparc)
        .Field("expert_sparc", s.smoothness.expert_sparc);
    j.Field("player_ldlj", s.smoothness.player_ldlj).Field("expert_ldlj", s.smoothness.expert_ldlj);
    j.Field("score", s.smoothness.score, 2).Close('}');
    j.Key("bones").Open('{');
    for (Segment seg : kAllSegments) {
      const BoneFeedback& b = s.bones[Index(seg)];
      j.Key(SegmentName(seg)).Open('{');
      j.Field("geodesic_deg", b.geodesic_deg)
          .Field("error_deg", b.error_deg)
          .Field("euler_deg", b.euler_deg);
      j.Field("player_sparc", b.player_sparc).Field("expert_sparc", b.expert_sparc);
      j.Field("player_ldlj", b.player_ldlj).Field("expert_ldlj", b.expert_ldlj).Close('}');
    }
    j.Close('}');
    j.Key("worst_bones").Open('[');
    for (Segment seg : s.worst_bones) j.Text(SegmentName(seg));
    j.Close(']');
    j.Key("skipped").Bool(s.skipped);
    j.Field("gate_tolerance_deg", s.gate_tolerance_deg, 1);
    j.Key("deviations").Open('[');
    for (const JointDeviation& d : s.deviations) {
      j.Open('{');
      j.Key("bone").Text(SegmentName(d.segment));
      j.Key("joint").Text(JointName(d.segment));
      j.Key("angle").Text(AngleNames(d.segment)[d.angle]);
      j.Field("degrees", d.degrees, 1);
      j.Key("text").Text(DeviationText(d));
      j.Close('}');
    }
    j.Close(']');
    j.Close('}');
  }
  j.Close(']');
  j.Close('}');
  return j.Take() + "\n";
}

namespace {

std::string Fixed(double v, int width, int decimals) {
  char buf[64];
  if (!std::isfinite(v)) {
    std::snprintf(buf, sizeof buf, "%*s", width, "-");
  } else {
    std::snprintf(buf, sizeof buf, "%*.*f", width, decimals, v);
  }
  return buf;
}

}  // namespace

std::string FeedbackTable(const Feedback& fb) {
  std::string out;
  out += "Overall score " + Fixed(fb.overall.score, 0, 1) + "   pose " +
         Fixed(fb.overall.pose_score, 0, 1) + "   timing " + Fixed(fb.overall.timing_score, 0, 1) +
         "   smoothness " + Fixed(fb.overall.smoothness_score, 0, 1) + "   worst segment " +
         std::to_string(fb.worst_segment) + "\n\n";
  out +=
      "  seg  expert s         player s        | pose  err deg geo deg | tempo  wait s timing"
      " | SPARC pl/ex    smooth | score | worst body segments (mean error deg) | what was off\n";
  for (const SegmentFeedback& s : fb.segments) {
    char idx[16];
    std::snprintf(idx, sizeof idx, "%5u", s.index);
    out += idx;
    out += Fixed(s.expert_start_s, 8, 2) + "-" + Fixed(s.expert_end_s, 7, 2);
    out += Fixed(s.player_start_s, 8, 2) + "-" + Fixed(s.player_end_s, 7, 2) + " |";
    out += Fixed(s.pose.score, 5, 1) + Fixed(s.pose.error_deg, 8, 1) +
           Fixed(s.pose.geodesic_deg, 8, 1) + " |";
    out += Fixed(s.timing.tempo_ratio, 6, 2) + Fixed(s.timing.wait_s, 7, 1) +
           Fixed(s.timing.score, 7, 1) + " |";
    out += Fixed(s.smoothness.player_sparc, 6, 2) + "/" + Fixed(s.smoothness.expert_sparc, 5, 2) +
           Fixed(s.smoothness.score, 10, 1) + " |";
    out += Fixed(s.score, 6, 1) + " | ";
    for (std::size_t i = 0; i < s.worst_bones.size(); ++i) {
      if (i > 0) out += ", ";
      out += std::string(SegmentSpokenName(s.worst_bones[i])) + " " +
             Fixed(s.bones[Index(s.worst_bones[i])].error_deg, 0, 1);
    }
    if (s.skipped) out += " | skipped";
    for (std::size_t i = 0; i < s.deviations.size(); ++i) {
      out += (i == 0 ? " | " : "; ") + DeviationText(s.deviations[i]);
    }
    out += "\n";
  }
  return out;
}

}  // namespace emotion

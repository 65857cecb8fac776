#include "emotion/gate.h"

#include <algorithm>
#include <cmath>

#include "emotion/correction.h"

namespace emotion {
namespace {

// Times within this of the hold time count as having reached it, so that a hold sampled at
// 100 Hz completes on the frame where the sum of 0.01 s steps reaches 1 s.
constexpr double kHoldEpsilonS = 1e-9;

// docs/coach.md, "Swing and twist", says how these were measured.
constexpr std::array<double, kSegmentCount> kTwistWeights = {
    1.0,       // pelvis
    1.0,       // chest
    0.5, 0.5,  // upper_arm_l, forearm_l
    0.5, 0.5,  // upper_arm_r, forearm_r
    1.0, 1.0,  // thigh_l, shank_l
    1.0, 1.0,  // thigh_r, shank_r
};

}  // namespace

namespace {

// docs/conventions.md §10, from the difference's components without its angles: d = T^-1 P in the
// target's own frame, where the bone is BoneDirection(s), is S W with the twist W about the bone
// and the swing S about an axis at right angles to it. (cos, sin) of half the swing, and of half
// the twist taken with w >= 0 (q and -q are one rotation), so that the twist is in [-180, 180];
// no twist at a swing of 180 degrees, where it is undefined.
struct HalfAngles {
  double cos_swing = 1, sin_swing = 0;
  double cos_twist = 1, sin_twist = 0;
};

HalfAngles HalfAnglesOf(Segment s, const Quat& player_global, const Quat& target_global) {
  const Quat d = glm::normalize(Inverse(target_global) * player_global);
  const Vec3 bone = BoneDirection(s);
  const Vec3 v(d.x, d.y, d.z);
  const double along = glm::dot(v, bone);
  HalfAngles h;
  h.cos_swing = std::hypot(d.w, along);
  h.sin_swing = glm::length(v - along * bone);
  if (h.cos_swing > 1e-12) {
    const double sign = d.w < 0 ? -1.0 : 1.0;
    h.cos_twist = sign * d.w / h.cos_swing;
    h.sin_twist = sign * along / h.cos_swing;
  }
  return h;
}

}  // namespace

SwingTwist SwingTwistDeg(Segment s, const Quat& player_global, const Quat& target_global) {
  const HalfAngles h = HalfAnglesOf(s, player_global, target_global);
  return {2.0 * std::atan2(h.sin_swing, h.cos_swing) * kDegPerRad,
          AngleDifferenceDeg(2.0 * std::atan2(h.sin_twist, h.cos_twist) * kDegPerRad, 0.0)};
}

double TwistWeight(Segment s) { return kTwistWeights[Index(s)]; }

std::pair<double, double> SegmentErrorArgs(Segment s, const Quat& player_global,
                                           const Quat& target_global) {
  const double weight = TwistWeight(s);
  if (weight == 1.0) return GeodesicHalfAngleArgs(target_global, player_global);
  const HalfAngles h = HalfAnglesOf(s, player_global, target_global);
  // (cos, sin) of the weighed half twist: for a weight of 1/2 by the half-angle formulas (the
  // feedback's inner loop calls this for every arm segment and step), otherwise by its angle.
  double cos_b, sin_b;
  if (weight == 0.5) {
    cos_b = std::sqrt(0.5 * (1.0 + h.cos_twist));
    sin_b = cos_b > 0 ? 0.5 * h.sin_twist / cos_b : 1.0;
  } else {
    const double b = weight * std::atan2(h.sin_twist, h.cos_twist);
    cos_b = std::cos(b);
    sin_b = std::sin(b);
  }
  // cos(e/2) = cos(swing/2) cos(b); sin^2(e/2) = sin^2(swing/2) + sin^2(b) - both multiplied, a
  // form that keeps small angles exact.
  const double sa2 = h.sin_swing * h.sin_swing, sb2 = sin_b * sin_b;
  const double sin2 = sa2 + sb2 - sa2 * sb2;
  return {std::sqrt(std::max(0.0, sin2)), h.cos_swing * cos_b};
}

double SegmentErrorDeg(Segment s, const Quat& player_global, const Quat& target_global) {
  const auto [y, x] = SegmentErrorArgs(s, player_global, target_global);
  return 2.0 * std::atan2(y, x) * kDegPerRad;
}

Pose HeadingAlignedGlobal(const Pose& player_global, const Pose& target_global) {
  const std::size_t pelvis = Index(Segment::kPelvis);
  const Quat turn = RotZDeg(AligningHeadingDeg(player_global[pelvis], target_global[pelvis]));
  Pose aligned;
  for (std::size_t i = 0; i < kSegmentCount; ++i) aligned[i] = turn * player_global[i];
  return aligned;
}

std::array<double, kSegmentCount> PoseErrorsDeg(const Pose& player_relative,
                                                const Pose& target_relative) {
  const Pose target = ToGlobal(target_relative);
  const Pose player = HeadingAlignedGlobal(ToGlobal(player_relative), target);
  std::array<double, kSegmentCount> errors{};
  for (Segment s : kAllSegments) {
    errors[Index(s)] = SegmentErrorDeg(s, player[Index(s)], target[Index(s)]);
  }
  return errors;
}

Pose HeadingNormalisedGlobal(const Pose& relative) {
  Pose global = ToGlobal(relative);
  const Quat unturn = RotZDeg(-TwistHeadingDeg(global[Index(Segment::kPelvis)]));
  for (Quat& q : global) q = unturn * q;
  return global;
}

GateConfig WornOnly(const GateConfig& config, SegmentSet worn) {
  GateConfig out = config;
  for (Segment s : kAllSegments) {
    if (!worn.Has(s)) out.weights[Index(s)] = 0;
  }
  return out;
}

bool WeighsAny(const GateConfig& config, SegmentSet worn) {
  for (Segment s : kAllSegments) {
    if (worn.Has(s) && config.weights[Index(s)] > 0) return true;
  }
  return false;
}

MilestoneGate::MilestoneGate(std::uint32_t milestone, const Pose& target_relative,
                             const GateConfig& config)
    : milestone_(milestone),
      target_relative_(target_relative),
      target_global_(ToGlobal(target_relative)),
      config_(config) {}

GateState MilestoneGate::Update(double time_s, const Pose& player_relative) {
  if (updated_ && !(time_s >= last_time_s_)) time_s = last_time_s_;  // also catches NaN
  if (!updated_) first_time_s_ = std::isfinite(time_s) ? time_s : 0.0;
  if (!std::isfinite(time_s)) time_s = first_time_s_;
  last_time_s_ = time_s;
  updated_ = true;

  GateState state;
  state.milestone = milestone_;
  state.tried_s = time_s - first_time_s_;
  // Each assist_after_s of trying is one step of the policy: a hint, and the tolerance widened.
  const double assist_s = config_.assist_after_s;
  const auto steps =
      assist_s > 0
          ? static_cast<std::uint32_t>(std::floor(state.tried_s / assist_s + kHoldEpsilonS))
          : 0u;
  state.tolerance_deg = config_.tolerance_deg;
  if (config_.widen_step_deg > 0 && config_.widen_max_deg > config_.tolerance_deg) {
    state.tolerance_deg =
        std::min(config_.widen_max_deg, config_.tolerance_deg + config_.widen_step_deg * steps);
  }

  const Pose player = HeadingAlignedGlobal(ToGlobal(player_relative), target_global_);
  state.all_within = true;
  for (Segment s : kAllSegments) {
    SegmentError& e = state.segments[Index(s)];
    e.error_deg = SegmentErrorDeg(s, player[Index(s)], target_global_[Index(s)]);
    e.weighed = config_.weights[Index(s)] > 0;
    // Written so that a NaN error is out of tolerance.
    e.within = !e.weighed || e.error_deg <= state.tolerance_deg;
    if (!e.within) state.all_within = false;
  }

  if (!state.all_within) {
    holding_ = false;
  } else {
    if (!holding_) {
      holding_ = true;
      hold_start_s_ = time_s;
    }
    state.held_s = time_s - hold_start_s_;
    const double hold_s = std::max(0.0, config_.hold_s);
    state.complete = state.held_s + kHoldEpsilonS >= hold_s;
    state.hold_progress = hold_s > 0 ? std::clamp(state.held_s / hold_s, 0.0, 1.0) : 1.0;
    if (state.complete) state.hold_progress = 1.0;
  }

  if (steps > 0 && !state.all_within) {
    if (const auto c = MainCorrection(player_relative, target_relative_, state.segments)) {
      state.hint = CorrectionInstruction(*c);
    }
    state.hint_due = steps > hints_given_ && !state.hint.empty();
  }
  hints_given_ = std::max(hints_given_, steps);

  if (!state.complete && config_.skip_after_s > 0 &&
      state.tried_s + kHoldEpsilonS >= config_.skip_after_s) {
    state.complete = true;
    state.skipped = true;
    state.hint_due = false;  // the player goes on: nothing more to change here
  }
  return state;
}

}  // namespace emotion

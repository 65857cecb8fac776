#include "emotion/calibration.h"

#include <cmath>

namespace emotion {

BodyCalibration::BodyCalibration(const Pose& mounting) : alignment_(mounting) {}

Pose BodyCalibration::SegmentsFromSensors(const Pose& sensors) const {
  Pose global;
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    global[i] = glm::normalize(drift_[i] * heading_ * sensors[i] * alignment_[i]);
  }
  return global;
}

void BodyCalibration::FullReset(const Pose& sensors) {
  const std::size_t pelvis = Index(Segment::kPelvis);
  // The pelvis's heading seen through the mounting offset defines forward; a yaw of the pelvis
  // sensor on the body cannot be told apart from the player's own heading (docs/conventions.md §5).
  heading_ = RotZDeg(-TwistHeadingDeg(sensors[pelvis] * alignment_[pelvis]));
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    alignment_[i] = glm::normalize(Inverse(heading_ * sensors[i]));
  }
  drift_ = IdentityPose();
}

void BodyCalibration::CorrectDrift(const std::array<double, kSegmentCount>& turn_deg) {
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    if (std::isfinite(turn_deg[i])) drift_[i] = glm::normalize(RotZDeg(turn_deg[i]) * drift_[i]);
  }
}

void BodyCalibration::HeadingReset(const Pose& sensors) {
  const std::size_t pelvis = Index(Segment::kPelvis);
  const Quat pelvis_now = drift_[pelvis] * heading_ * sensors[pelvis] * alignment_[pelvis];
  // The twist heading, not the Euler yaw: the yaw jumps by 180 degrees once the pelvis tilts past
  // 90 (downward dog), and the reset would then turn the player round (docs/conventions.md §5).
  heading_ = glm::normalize(RotZDeg(-TwistHeadingDeg(pelvis_now)) * heading_);
}

Result<Take> WithStandingReset(const Take& take, double from_s, double to_s, StandingPose arms) {
  Pose sum;
  sum.fill(Quat(0, 0, 0, 0));
  std::size_t n = 0;
  for (const Frame& f : take.frames) {
    if (!(f.time_s >= from_s && f.time_s <= to_s)) continue;
    const Pose g = ToGlobal(f.pose);
    for (std::size_t i = 0; i < kSegmentCount; ++i)
      sum[i] += glm::dot(g[i], sum[i]) < 0 ? -g[i] : g[i];
    ++n;
  }
  if (n == 0) {
    return Status::InvalidArgument("no frame between " + std::to_string(from_s) + " and " +
                                   std::to_string(to_s) + " s to stand in");
  }
  const Quat heading = RotZDeg(TwistHeadingDeg(glm::normalize(sum[Index(Segment::kPelvis)])));
  // Where each segment stands: the origin pose (§6) turned to the pelvis's heading, the arms
  // hanging for kArmsDown (the left arm's +Y bone turned to -Z about +X, the right's -Y likewise).
  Pose stands = IdentityPose();
  for (Segment s : kAllSegments) stands[Index(s)] = heading;
  std::vector<Segment> reset = {Segment::kPelvis, Segment::kChest,  Segment::kThighL,
                                Segment::kShankL, Segment::kThighR, Segment::kShankR};
  if (arms == StandingPose::kArmsDown) {
    for (Segment s : {Segment::kUpperArmL, Segment::kForearmL})
      stands[Index(s)] = heading * RotXDeg(-90);
    for (Segment s : {Segment::kUpperArmR, Segment::kForearmR})
      stands[Index(s)] = heading * RotXDeg(90);
    reset.insert(reset.end(), {Segment::kUpperArmL, Segment::kForearmL, Segment::kUpperArmR,
                               Segment::kForearmR});
  }
  Pose offset = IdentityPose();
  for (Segment s : reset) {
    if (!take.info.worn.Has(s)) continue;
    offset[Index(s)] = glm::normalize(Inverse(glm::normalize(sum[Index(s)])) * stands[Index(s)]);
  }
  Take out = take;
  for (Frame& f : out.frames) {
    Pose g = ToGlobal(f.pose);
    for (std::size_t i = 0; i < kSegmentCount; ++i) g[i] = glm::normalize(g[i] * offset[i]);
    CarryUnworn(out.info.worn, g);
    f.pose = ToRelative(g);
    KeepWorn(out.info.worn, f.pose);  // exactly the identity, not to rounding
  }
  return out;
}

}  // namespace emotion

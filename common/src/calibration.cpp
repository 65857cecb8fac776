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

}  // namespace emotion

#include "scene/avatar.h"

#include <algorithm>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

namespace emotion::render {
namespace {

glm::vec3 ToVec3(const Vec3& v) {
  return glm::vec3(static_cast<float>(v.x), static_cast<float>(v.y), static_cast<float>(v.z));
}

}  // namespace

AvatarPlacement PlaceAvatar(const Pose& relative, const BodyDimensions& body,
                            const glm::vec3& offset) {
  AvatarPlacement a;
  a.global = ToGlobal(relative);
  const Vec3 root = GroundedRoot(a.global, body) + Vec3(offset.x, offset.y, offset.z);
  a.root = ToVec3(root);
  a.points = ForwardKinematics(a.global, body, root);
  for (Segment s : kAllSegments) {
    const glm::mat4 rotation = glm::mat4_cast(glm::quat(a.global[Index(s)]));
    a.segment_to_world[Index(s)] =
        glm::translate(glm::mat4(1.0f), ToVec3(a.points.proximal[Index(s)])) * rotation;
  }
  return a;
}

glm::vec3 SegmentMidpoint(const AvatarPlacement& avatar, Segment s) {
  return 0.5f * (ToVec3(avatar.points.proximal[Index(s)]) + ToVec3(avatar.points.distal[Index(s)]));
}

glm::vec3 PoseCentre(const AvatarPlacement& avatar) {
  glm::vec3 lo(1e9f), hi(-1e9f);
  for (Segment s : kAllSegments) {
    for (const Vec3& p : {avatar.points.proximal[Index(s)], avatar.points.distal[Index(s)]}) {
      lo = glm::min(lo, ToVec3(p));
      hi = glm::max(hi, ToVec3(p));
    }
  }
  return 0.5f * (lo + hi);
}

}  // namespace emotion::render

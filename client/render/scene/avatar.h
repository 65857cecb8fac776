// Placing an avatar: relative orientations composed down the hierarchy (skeleton.h ToGlobal),
// the body stood on the floor (GroundedRoot) and moved sideways by an offset, giving one model
// matrix per segment for the meshes of body_mesh.h.
#pragma once

#include <array>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "emotion/skeleton.h"

namespace emotion::render {

struct AvatarPlacement {
  Pose global = IdentityPose();
  BodyPoints points;  // world coordinates
  std::array<glm::mat4, kSegmentCount> segment_to_world{};
  glm::vec3 root{0.0f};  // pelvis origin in the world
};

// `relative`: parent-relative orientations (conventions §3). `offset`: added to the grounded
// root, e.g. (0, 1.2, 0) to stand the expert on the player's left.
AvatarPlacement PlaceAvatar(const Pose& relative, const BodyDimensions& body,
                            const glm::vec3& offset = glm::vec3(0.0f));

// The world point halfway along a segment's bone.
glm::vec3 SegmentMidpoint(const AvatarPlacement& avatar, Segment s);

// The point between the lowest and highest joint, a good camera target for this pose.
glm::vec3 PoseCentre(const AvatarPlacement& avatar);

}  // namespace emotion::render

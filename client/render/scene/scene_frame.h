// What one frame shows in 3-D: the camera and the avatars with a colour per segment. Built by the
// mode logic (model/), drawn by the renderer (gl/); neither knows the other.
#pragma once

#include <array>
#include <glm/vec4.hpp>
#include <vector>

#include "scene/avatar.h"
#include "scene/camera.h"

namespace emotion::render {

struct AvatarDraw {
  AvatarPlacement placement;
  std::array<glm::vec4, kSegmentCount> colours{};  // alpha < 1: drawn blended, after the opaque
};

struct SceneFrame {
  OrbitCamera camera;
  std::vector<AvatarDraw> avatars;
};

// Whether the two frames draw the same picture: the same camera, and the avatars placed and
// coloured alike.
bool SameScene(const SceneFrame& a, const SceneFrame& b);

}  // namespace emotion::render

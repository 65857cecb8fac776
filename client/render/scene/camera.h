// The orbit camera: it circles a target point on the floor's vertical axis. World frame Z up,
// X forward, Y left (docs/conventions.md §2); the player faces +X after a reset, so azimuth 0
// puts the camera in front of the player, looking back at them.
#pragma once

#include <glm/mat4x4.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <optional>
#include <string_view>

namespace emotion::render {

enum class CameraPreset { kFront, kSide, kThreeQuarter };

// "front", "side", "three-quarter"; nullopt for anything else.
std::optional<CameraPreset> CameraPresetFromName(std::string_view name);
std::string_view CameraPresetName(CameraPreset preset);

struct OrbitCamera {
  glm::vec3 target{0.0f, 0.0f, 0.95f};  // metres, world frame
  float azimuth_deg = 35.0f;            // about world Z, from +X towards +Y
  float elevation_deg = 12.0f;          // above the horizontal, clamped to [-5, 85] by Orbit()
  float distance_m = 3.9f;              // clamped to [1, 20] by Zoom()
  float fov_y_deg = 40.0f;
  float near_m = 0.05f;
  float far_m = 100.0f;

  static OrbitCamera ForPreset(CameraPreset preset);

  glm::vec3 Eye() const;
  glm::mat4 View() const;
  glm::mat4 Projection(float aspect) const;

  // Mouse drag: degrees of azimuth and elevation; wheel: factor on the distance (<1 closer).
  void Orbit(float d_azimuth_deg, float d_elevation_deg);
  void Zoom(float factor);
};

// Where a world point lands in a width x height picture: pixel coordinates with (0, 0) at the
// top-left corner, x to the right, y down. nullopt for points behind the camera.
std::optional<glm::vec2> ProjectToPixel(const OrbitCamera& camera, const glm::vec3& world,
                                        int width, int height);

}  // namespace emotion::render

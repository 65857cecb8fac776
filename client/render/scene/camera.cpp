#include "scene/camera.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

namespace emotion::render {

std::optional<CameraPreset> CameraPresetFromName(std::string_view name) {
  if (name == "front") return CameraPreset::kFront;
  if (name == "side") return CameraPreset::kSide;
  if (name == "three-quarter") return CameraPreset::kThreeQuarter;
  return std::nullopt;
}

std::string_view CameraPresetName(CameraPreset preset) {
  switch (preset) {
    case CameraPreset::kFront:
      return "front";
    case CameraPreset::kSide:
      return "side";
    case CameraPreset::kThreeQuarter:
      return "three-quarter";
  }
  return "front";
}

OrbitCamera OrbitCamera::ForPreset(CameraPreset preset) {
  OrbitCamera c;
  switch (preset) {
    case CameraPreset::kFront:
      c.azimuth_deg = 0.0f;
      c.elevation_deg = 8.0f;
      break;
    case CameraPreset::kSide:
      // From the player's left, where downward dog and the lunges read best.
      c.azimuth_deg = 90.0f;
      c.elevation_deg = 8.0f;
      break;
    case CameraPreset::kThreeQuarter:
      c.azimuth_deg = 40.0f;
      c.elevation_deg = 15.0f;
      break;
  }
  return c;
}

glm::vec3 OrbitCamera::Eye() const {
  const float az = glm::radians(azimuth_deg);
  const float el = glm::radians(elevation_deg);
  return target + distance_m * glm::vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                         std::sin(el));
}

glm::mat4 OrbitCamera::View() const {
  return glm::lookAt(Eye(), target, glm::vec3(0.0f, 0.0f, 1.0f));
}

glm::mat4 OrbitCamera::Projection(float aspect) const {
  return glm::perspective(glm::radians(fov_y_deg), aspect, near_m, far_m);
}

void OrbitCamera::Orbit(float d_azimuth_deg, float d_elevation_deg) {
  azimuth_deg = std::fmod(azimuth_deg + d_azimuth_deg, 360.0f);
  elevation_deg = std::clamp(elevation_deg + d_elevation_deg, -5.0f, 85.0f);
}

void OrbitCamera::Zoom(float factor) {
  if (!(factor > 0.0f) || !std::isfinite(factor)) return;
  distance_m = std::clamp(distance_m * factor, 1.0f, 20.0f);
}

std::optional<glm::vec2> ProjectToPixel(const OrbitCamera& camera, const glm::vec3& world,
                                        int width, int height) {
  const float aspect = static_cast<float>(width) / static_cast<float>(height);
  const glm::vec4 clip = camera.Projection(aspect) * camera.View() * glm::vec4(world, 1.0f);
  if (clip.w <= 0.0f) return std::nullopt;
  const glm::vec3 ndc = glm::vec3(clip) / clip.w;
  return glm::vec2((ndc.x * 0.5f + 0.5f) * static_cast<float>(width),
                   (0.5f - ndc.y * 0.5f) * static_cast<float>(height));
}

}  // namespace emotion::render

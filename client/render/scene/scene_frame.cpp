#include "scene/scene_frame.h"

namespace emotion::render {

bool SameScene(const SceneFrame& a, const SceneFrame& b) {
  const OrbitCamera& c = a.camera;
  const OrbitCamera& d = b.camera;
  if (c.target != d.target || c.azimuth_deg != d.azimuth_deg ||
      c.elevation_deg != d.elevation_deg || c.distance_m != d.distance_m ||
      c.fov_y_deg != d.fov_y_deg || c.near_m != d.near_m || c.far_m != d.far_m ||
      a.avatars.size() != b.avatars.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.avatars.size(); ++i) {
    const AvatarDraw& p = a.avatars[i];
    const AvatarDraw& q = b.avatars[i];
    // The shadow sits under PoseCentre, which the model matrices do not fix alone.
    if (p.colours != q.colours || p.placement.segment_to_world != q.placement.segment_to_world ||
        PoseCentre(p.placement) != PoseCentre(q.placement)) {
      return false;
    }
  }
  return true;
}

}  // namespace emotion::render

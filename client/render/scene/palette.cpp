#include "scene/palette.h"

#include <algorithm>
#include <cmath>
#include <glm/common.hpp>

namespace emotion::render {

glm::vec3 SegmentErrorColour(double error_deg, double tolerance_deg, bool weighed) {
  if (!weighed) return kPlayerColour;
  if (!std::isfinite(error_deg)) return kOffColour;
  if (error_deg <= tolerance_deg) return kWithinColour;
  const double span = std::max(tolerance_deg, 1.0);
  const auto t = static_cast<float>(std::clamp((error_deg - tolerance_deg) / span, 0.0, 1.0));
  return glm::mix(kNearColour, kOffColour, t);
}

}  // namespace emotion::render

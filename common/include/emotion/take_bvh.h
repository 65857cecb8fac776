// BVH export (Biovision hierarchy) for Blender and three.js's BVHLoader. The hierarchy follows the
// skeleton; BVH is Y-up, so axes change as docs/conventions.md §8 describes; every joint has
// Zrotation Xrotation Yrotation channels, the root also three position channels; offsets are in
// centimetres; the frame time is 1 / rate.
#pragma once

#include <string>

#include "emotion/take.h"

namespace emotion {

std::string TakeToBvh(const Take& take, const BodyDimensions& body = BodyDimensions::ForHeight(1.75));

}  // namespace emotion

// BVH export (Biovision hierarchy) for Blender and three.js's BVHLoader. The hierarchy follows the
// skeleton; BVH is Y-up, so axes change as docs/conventions.md §8 describes; every joint has
// Zrotation Xrotation Yrotation channels, the root also three position channels; offsets are in
// centimetres; the frame time is 1 / rate.
#pragma once

#include <span>
#include <string>

#include "emotion/take.h"

namespace emotion {

std::string TakeToBvh(const Take& take,
                      const BodyDimensions& body = BodyDimensions::ForHeight(1.75));

// The same in pieces, for a take streamed out page by page: the header (hierarchy and motion
// header, which needs the frame count), then the frames of each page in order.
std::string BvhHeader(std::size_t frame_count, double rate_hz,
                      const BodyDimensions& body = BodyDimensions::ForHeight(1.75));
void AppendBvhFrames(std::span<const Frame> frames, std::string& out,
                     const BodyDimensions& body = BodyDimensions::ForHeight(1.75));

}  // namespace emotion

// Triangle meshes of the avatar: each body segment is one or more capsules in the segment's own
// coordinates, with the origin at its proximal joint (skeleton.h JointOffset, BoneDirection), so
// that one model matrix per segment (avatar.h) places it.
#pragma once

#include <array>
#include <cstdint>
#include <glm/vec3.hpp>
#include <vector>

#include "emotion/skeleton.h"

namespace emotion::render {

struct MeshVertex {
  glm::vec3 position;
  glm::vec3 normal;  // unit, pointing out of the surface
};

struct MeshData {
  std::vector<MeshVertex> vertices;
  std::vector<std::uint32_t> indices;  // triangles, counter-clockwise seen from outside
};

// A capsule: the points within `radius` of the line from a to b, as `slices` around the axis and
// `stacks` rings per hemispherical cap. a == b gives a sphere. Requires slices >= 3, stacks >= 1.
void AppendCapsule(MeshData& mesh, const glm::vec3& a, const glm::vec3& b, float radius,
                   int slices = 16, int stacks = 4);

// Radius of a segment's main capsule for a body of this height, in metres.
float SegmentRadius(Segment s, const BodyDimensions& body);

// The mesh of one segment: limbs a capsule each (forearms with a hand, shanks with a foot), the
// pelvis with a bar between the hip joints, the chest with the shoulder bar, neck and head.
MeshData BuildSegmentMesh(Segment s, const BodyDimensions& body);

using BodyMeshes = std::array<MeshData, kSegmentCount>;
BodyMeshes BuildBodyMeshes(const BodyDimensions& body);

}  // namespace emotion::render

#include "scene/body_mesh.h"

#include <cmath>
#include <glm/geometric.hpp>

namespace emotion::render {
namespace {

constexpr float kPiF = 3.14159265358979f;

glm::vec3 ToVec3(const Vec3& v) {
  return glm::vec3(static_cast<float>(v.x), static_cast<float>(v.y), static_cast<float>(v.z));
}

// Two unit vectors that complete `axis` to a right-handed orthonormal frame.
void Basis(const glm::vec3& axis, glm::vec3& u, glm::vec3& v) {
  const glm::vec3 helper =
      std::abs(axis.z) < 0.9f ? glm::vec3(0.0f, 0.0f, 1.0f) : glm::vec3(1.0f, 0.0f, 0.0f);
  u = glm::normalize(glm::cross(helper, axis));
  v = glm::cross(axis, u);
}

}  // namespace

void AppendCapsule(MeshData& mesh, const glm::vec3& a, const glm::vec3& b, float radius, int slices,
                   int stacks) {
  const glm::vec3 ab = b - a;
  const float length = glm::length(ab);
  const glm::vec3 axis = length > 1e-6f ? ab / length : glm::vec3(0.0f, 0.0f, 1.0f);
  glm::vec3 u, v;
  Basis(axis, u, v);

  // Rings from the tip at a (polar angle 0) to the tip at b (polar angle pi). The rings of the
  // cap around a sit at a, those of the cap around b at b; the cylinder joins the two equators.
  const auto first = static_cast<std::uint32_t>(mesh.vertices.size());
  const int rings = 2 * stacks + 2;  // stacks+1 rings per cap, equators included
  for (int r = 0; r < rings; ++r) {
    const bool cap_a = r <= stacks;
    const int k = cap_a ? r : r - 1;  // polar step 0..2*stacks, the equator counted twice
    const float polar = kPiF * static_cast<float>(k) / static_cast<float>(2 * stacks);
    const glm::vec3 centre = cap_a ? a : b;
    const float along = -std::cos(polar);  // -1 at a's tip, +1 at b's tip
    const float around = std::sin(polar);
    for (int s = 0; s <= slices; ++s) {
      const float phi = 2.0f * kPiF * static_cast<float>(s) / static_cast<float>(slices);
      const glm::vec3 n =
          glm::normalize(along * axis + around * (std::cos(phi) * u + std::sin(phi) * v));
      mesh.vertices.push_back({centre + radius * n, n});
    }
  }
  const auto row = static_cast<std::uint32_t>(slices + 1);
  for (int r = 0; r + 1 < rings; ++r) {
    for (int s = 0; s < slices; ++s) {
      const std::uint32_t i0 =
          first + static_cast<std::uint32_t>(r) * row + static_cast<std::uint32_t>(s);
      const std::uint32_t i1 = i0 + 1;
      const std::uint32_t j0 = i0 + row;
      const std::uint32_t j1 = j0 + 1;
      // Rings advance along +axis and slices turn right-handed about it, so (i0, i1, j0) faces out.
      mesh.indices.insert(mesh.indices.end(), {i0, i1, j1, i0, j1, j0});
    }
  }
}

float SegmentRadius(Segment s, const BodyDimensions& body) {
  const auto h = static_cast<float>(body.height);
  switch (s) {
    case Segment::kPelvis:
      return 0.060f * h;
    case Segment::kChest:
      return 0.062f * h;
    case Segment::kUpperArmL:
    case Segment::kUpperArmR:
      return 0.025f * h;
    case Segment::kForearmL:
    case Segment::kForearmR:
      return 0.021f * h;
    case Segment::kThighL:
    case Segment::kThighR:
      return 0.036f * h;
    case Segment::kShankL:
    case Segment::kShankR:
      return 0.027f * h;
  }
  return 0.03f * h;
}

MeshData BuildSegmentMesh(Segment s, const BodyDimensions& body) {
  MeshData mesh;
  const auto h = static_cast<float>(body.height);
  const float r = SegmentRadius(s, body);
  const glm::vec3 bone = ToVec3(BoneDirection(s));
  const glm::vec3 tip = bone * static_cast<float>(body.Length(s));
  switch (s) {
    case Segment::kPelvis: {
      const auto hip = static_cast<float>(body.hip_half);
      AppendCapsule(mesh, glm::vec3(0.0f, hip, 0.0f), glm::vec3(0.0f, -hip, 0.0f), 0.045f * h);
      AppendCapsule(mesh, glm::vec3(0.0f, 0.0f, 0.25f * tip.z), tip, r);
      break;
    }
    case Segment::kChest: {
      const auto sh = static_cast<float>(body.shoulder_half);
      AppendCapsule(mesh, glm::vec3(0.0f), tip - glm::vec3(0.0f, 0.0f, 0.04f * h), r);
      AppendCapsule(mesh, tip + glm::vec3(0.0f, sh, 0.0f), tip + glm::vec3(0.0f, -sh, 0.0f),
                    0.028f * h);
      AppendCapsule(mesh, tip, tip + glm::vec3(0.0f, 0.0f, 0.05f * h), 0.022f * h);
      AppendCapsule(mesh, tip + glm::vec3(0.01f * h, 0.0f, 0.105f * h),
                    tip + glm::vec3(0.01f * h, 0.0f, 0.115f * h), 0.056f * h, 20, 6);
      break;
    }
    case Segment::kForearmL:
    case Segment::kForearmR:
      AppendCapsule(mesh, glm::vec3(0.0f), tip, r);
      AppendCapsule(mesh, tip + bone * 0.03f * h, tip + bone * 0.045f * h, 0.024f * h);
      break;
    case Segment::kShankL:
    case Segment::kShankR: {
      AppendCapsule(mesh, glm::vec3(0.0f), tip, r);
      // The foot: forward (+X in the origin pose) under the ankle, its sole on the floor when the
      // ankle stands ankle_height above it (skeleton.h GroundedRoot).
      const float foot_r = 0.021f * h;
      const glm::vec3 sole_centre = tip + bone * (static_cast<float>(body.ankle_height) - foot_r);
      AppendCapsule(mesh, sole_centre - glm::vec3(0.02f * h, 0.0f, 0.0f),
                    sole_centre + glm::vec3(0.08f * h, 0.0f, 0.0f), foot_r);
      break;
    }
    default:
      AppendCapsule(mesh, glm::vec3(0.0f), tip, r);
      break;
  }
  return mesh;
}

BodyMeshes BuildBodyMeshes(const BodyDimensions& body) {
  BodyMeshes meshes;
  for (Segment s : kAllSegments) meshes[Index(s)] = BuildSegmentMesh(s, body);
  return meshes;
}

}  // namespace emotion::render

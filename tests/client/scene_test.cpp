// Scene math without a window: the orbit camera, capsule meshes, avatar placement, colours.
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include "scene/avatar.h"
#include "scene/body_mesh.h"
#include "scene/camera.h"
#include "scene/palette.h"
#include "scene/scene_frame.h"

using namespace emotion;
using namespace emotion::render;

namespace {

// Distance from p to the segment a-b.
float DistanceToSegment(const glm::vec3& p, const glm::vec3& a, const glm::vec3& b) {
  const glm::vec3 ab = b - a;
  const float len2 = glm::dot(ab, ab);
  const float t = len2 > 0 ? glm::clamp(glm::dot(p - a, ab) / len2, 0.0f, 1.0f) : 0.0f;
  return glm::length(p - (a + t * ab));
}

}  // namespace

TEST_CASE("the camera target projects to the middle of the picture", "[camera]") {
  for (CameraPreset p : {CameraPreset::kFront, CameraPreset::kSide, CameraPreset::kThreeQuarter}) {
    const OrbitCamera c = OrbitCamera::ForPreset(p);
    const auto px = ProjectToPixel(c, c.target, 1280, 720);
    REQUIRE(px);
    CHECK(px->x == Approx(640.0f).margin(0.01));
    CHECK(px->y == Approx(360.0f).margin(0.01));
  }
}

TEST_CASE("the front camera looks at the player's face, their left is on the picture's right",
          "[camera]") {
  const OrbitCamera front = OrbitCamera::ForPreset(CameraPreset::kFront);
  CHECK(front.Eye().x > front.target.x + 1.0f);  // in front: the player faces +X
  const auto left_hand = ProjectToPixel(front, front.target + glm::vec3(0, 0.5f, 0), 800, 600);
  const auto above = ProjectToPixel(front, front.target + glm::vec3(0, 0, 0.5f), 800, 600);
  REQUIRE(left_hand);
  REQUIRE(above);
  CHECK(left_hand->x > 400.0f);
  CHECK(above->y < 300.0f);  // up in the world is up in the picture (y counts down)

  const OrbitCamera side = OrbitCamera::ForPreset(CameraPreset::kSide);
  CHECK(side.Eye().y > side.target.y + 1.0f);  // on the player's left
}

TEST_CASE("points behind the camera do not project", "[camera]") {
  const OrbitCamera c = OrbitCamera::ForPreset(CameraPreset::kFront);
  const glm::vec3 behind = c.Eye() + (c.Eye() - c.target);
  CHECK_FALSE(ProjectToPixel(c, behind, 640, 480));
}

TEST_CASE("orbit and zoom stay within their limits", "[camera]") {
  OrbitCamera c;
  c.Orbit(0, 500);
  CHECK(c.elevation_deg == Approx(85));
  c.Orbit(0, -1000);
  CHECK(c.elevation_deg == Approx(-5));
  c.Zoom(1e-6f);
  CHECK(c.distance_m == Approx(1));
  c.Zoom(1e6f);
  CHECK(c.distance_m == Approx(20));
  c.Zoom(std::numeric_limits<float>::quiet_NaN());
  CHECK(c.distance_m == Approx(20));
  CHECK(CameraPresetFromName("side") == CameraPreset::kSide);
  CHECK_FALSE(CameraPresetFromName("top"));
}

TEST_CASE("a capsule's surface is its radius from its axis, normals point out", "[mesh]") {
  MeshData m;
  const glm::vec3 a(0.1f, -0.2f, 0.3f), b(0.4f, 0.5f, -0.2f);
  const float r = 0.07f;
  AppendCapsule(m, a, b, r, 16, 5);
  CHECK(m.vertices.size() == static_cast<std::size_t>((2 * 5 + 2) * 17));
  CHECK(m.indices.size() == static_cast<std::size_t>((2 * 5 + 1) * 16 * 6));
  for (const MeshVertex& v : m.vertices) {
    REQUIRE(DistanceToSegment(v.position, a, b) == Approx(r).margin(1e-5));
    REQUIRE(glm::length(v.normal) == Approx(1.0f).margin(1e-5));
    // The normal points away from the axis: a small step along it moves further out.
    REQUIRE(DistanceToSegment(v.position + 0.01f * v.normal, a, b) > r);
  }
  for (std::uint32_t i : m.indices) REQUIRE(i < m.vertices.size());
}

TEST_CASE("capsule triangles wind counter-clockwise seen from outside", "[mesh]") {
  MeshData m;
  AppendCapsule(m, glm::vec3(0), glm::vec3(0, 0, 1), 0.2f, 12, 4);
  int checked = 0;
  for (std::size_t i = 0; i < m.indices.size(); i += 3) {
    const glm::vec3 p0 = m.vertices[m.indices[i]].position;
    const glm::vec3 p1 = m.vertices[m.indices[i + 1]].position;
    const glm::vec3 p2 = m.vertices[m.indices[i + 2]].position;
    const glm::vec3 n = glm::cross(p1 - p0, p2 - p0);
    if (glm::length(n) < 1e-6f) continue;  // the degenerate ones at the tips
    const glm::vec3 outward = m.vertices[m.indices[i]].normal +
                              m.vertices[m.indices[i + 1]].normal +
                              m.vertices[m.indices[i + 2]].normal;
    REQUIRE(glm::dot(n, outward) > 0);
    ++checked;
  }
  CHECK(checked > 100);
}

TEST_CASE("a sphere is a capsule of zero length", "[mesh]") {
  MeshData m;
  AppendCapsule(m, glm::vec3(1, 2, 3), glm::vec3(1, 2, 3), 0.5f, 8, 4);
  for (const MeshVertex& v : m.vertices) {
    REQUIRE(glm::length(v.position - glm::vec3(1, 2, 3)) == Approx(0.5f).margin(1e-5));
  }
}

TEST_CASE("each segment's mesh reaches along its bone", "[mesh]") {
  const BodyDimensions body = BodyDimensions::ForHeight(1.75);
  for (Segment s : kAllSegments) {
    const MeshData m = BuildSegmentMesh(s, body);
    REQUIRE_FALSE(m.vertices.empty());
    const glm::vec3 dir(BoneDirection(s));
    float reach = -1e9f;
    for (const MeshVertex& v : m.vertices) reach = std::max(reach, glm::dot(v.position, dir));
    INFO(SegmentName(s));
    CHECK(reach >= static_cast<float>(body.Length(s)) * 0.95f);
  }
}

TEST_CASE("a placed avatar stands on the floor, the offset moves it", "[avatar]") {
  const BodyDimensions body = BodyDimensions::ForHeight(1.75);
  const AvatarPlacement a = PlaceAvatar(IdentityPose(), body);
  // Origin pose: ankles at ankle height, the pelvis at hip height.
  CHECK(a.points.distal[Index(Segment::kShankL)].z == Approx(body.ankle_height).margin(1e-6));
  CHECK(a.root.z == Approx(body.ankle_height + body.thigh + body.shank).margin(1e-5));
  const AvatarPlacement b = PlaceAvatar(IdentityPose(), body, glm::vec3(0, 1.3f, 0));
  CHECK(b.root.y == Approx(a.root.y + 1.3f));
  CHECK(b.root.z == Approx(a.root.z));
  // The model matrix takes the bone's tip in segment coordinates to the distal point.
  for (Segment s : kAllSegments) {
    const glm::vec4 tip = b.segment_to_world[Index(s)] *
                          glm::vec4(glm::vec3(BoneDirection(s) * body.Length(s)), 1.0f);
    const glm::vec3 distal(b.points.distal[Index(s)]);
    REQUIRE(glm::length(glm::vec3(tip) - distal) < 1e-5f);
  }
}

TEST_CASE("segments are green within tolerance, amber to red when off", "[palette]") {
  const glm::vec3 within = SegmentErrorColour(10, 15, true);
  CHECK(within == kWithinColour);
  CHECK(within.g > within.r);
  const glm::vec3 just_off = SegmentErrorColour(16, 15, true);
  const glm::vec3 far_off = SegmentErrorColour(40, 15, true);
  CHECK(far_off == kOffColour);
  CHECK(far_off.r > far_off.g + 0.5f);
  CHECK(just_off.g > far_off.g);  // redder the further off
  CHECK(SegmentErrorColour(std::numeric_limits<double>::quiet_NaN(), 15, true) == kOffColour);
  CHECK(SegmentErrorColour(90, 15, false) == kPlayerColour);
}

TEST_CASE("two scene frames are the same only with the same camera, placements and colours",
          "[frame]") {
  const BodyDimensions body = BodyDimensions::ForHeight(1.75);
  Pose bent = IdentityPose();
  bent[Index(Segment::kForearmL)] = RotXDeg(40);
  SceneFrame a;
  a.camera = OrbitCamera::ForPreset(CameraPreset::kThreeQuarter);
  AvatarDraw player;
  player.placement = PlaceAvatar(IdentityPose(), body);
  player.colours.fill(glm::vec4(kPlayerColour, 1.0f));
  a.avatars.push_back(player);
  CHECK(SameScene(a, a));

  SceneFrame b = a;
  b.camera.Orbit(0.5f, 0.0f);
  CHECK_FALSE(SameScene(a, b));
  b = a;
  b.avatars[0].colours[Index(Segment::kThighR)] = glm::vec4(kOffColour, 1.0f);
  CHECK_FALSE(SameScene(a, b));
  b = a;
  b.avatars[0].placement = PlaceAvatar(bent, body);
  CHECK_FALSE(SameScene(a, b));
  b = a;
  b.avatars.push_back(player);
  CHECK_FALSE(SameScene(a, b));
  b = a;
  b.avatars[0].placement = PlaceAvatar(IdentityPose(), body);  // placed again, alike
  CHECK(SameScene(a, b));
}

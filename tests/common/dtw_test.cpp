#include <catch2/catch.hpp>

#include <cmath>

#include "emotion/dtw.h"

using namespace emotion;
using Catch::Detail::Approx;

namespace {

// A movement of every segment: a turn about a fixed axis per segment, by `deg(t)`.
Pose PoseAt(double deg) {
  Pose p;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    const Vec3 axis = glm::normalize(Vec3(1.0 + static_cast<double>(s), 2.0, -1.0 * static_cast<double>(s % 3)));
    p[s] = AxisAngleDeg(axis, deg);
  }
  return p;
}

// `n` frames of a smooth turn from 0 to 90 degrees.
std::vector<Pose> Movement(std::size_t n) {
  std::vector<Pose> v;
  for (std::size_t i = 0; i < n; ++i) {
    const double u = static_cast<double>(i) / static_cast<double>(n - 1);
    v.push_back(PoseAt(90.0 * (3 * u * u - 2 * u * u * u)));
  }
  return v;
}

void CheckPathShape(const DtwPath& path, std::size_t na, std::size_t nb) {
  REQUIRE_FALSE(path.steps.empty());
  CHECK(path.steps.front() == std::pair<std::uint32_t, std::uint32_t>(0, 0));
  CHECK(path.steps.back() ==
        std::pair<std::uint32_t, std::uint32_t>(static_cast<std::uint32_t>(na - 1),
                                                static_cast<std::uint32_t>(nb - 1)));
  for (std::size_t k = 1; k < path.steps.size(); ++k) {
    const auto [i0, j0] = path.steps[k - 1];
    const auto [i1, j1] = path.steps[k];
    REQUIRE(i1 >= i0);
    REQUIRE(j1 >= j0);
    REQUIRE(i1 - i0 + j1 - j0 >= 1);
    REQUIRE(i1 - i0 <= 1);
    REQUIRE(j1 - j0 <= 1);
  }
}

}  // namespace

TEST_CASE("The DTW local cost is the weighted sum of geodesic angles") {
  const OrientationSequence a(std::vector<Pose>{PoseAt(0), PoseAt(10)});
  const OrientationSequence b(std::vector<Pose>{PoseAt(3), PoseAt(40)});
  std::array<float, kSegmentCount> w{};
  w.fill(1.0f);
  CHECK(LocalCost(a, 0, b, 0, w) == Approx(10 * 3 * kRadPerDeg).margin(1e-3));
  CHECK(LocalCost(a, 1, b, 1, w) == Approx(10 * 30 * kRadPerDeg).margin(1e-3));
  w.fill(0.0f);
  w[4] = 2.0f;
  CHECK(LocalCost(a, 1, b, 0, w) == Approx(2 * 7 * kRadPerDeg).margin(1e-4));
  CHECK(LocalCost(a, 0, a, 0, w) == 0.0f);
}

TEST_CASE("Identical runs align on the diagonal at no cost") {
  const OrientationSequence a(Movement(300));
  const DtwPath path = Align(a, {0, 300}, a, {0, 300}, DtwOptions{});
  CheckPathShape(path, 300, 300);
  CHECK(path.steps.size() < 310);
  // Not zero: the float cost has a floor of about 1e-3 rad per segment where acos nears 1. A
  // path one frame off the diagonal would cost about 15 (0.3 degrees a frame, 10 segments).
  CHECK(path.cost < 1.5);
}

TEST_CASE("A slower run of the same movement aligns frame to matching frame") {
  const OrientationSequence fast(Movement(200));
  const OrientationSequence slow(Movement(400));
  DtwWorkspace ws;
  const DtwPath path = Align(slow, {0, 400}, fast, {0, 200}, DtwOptions{}, &ws);
  CheckPathShape(path, 400, 200);
  // Slow frame i shows the movement where fast frame i * 199 / 399 does.
  for (const auto& [i, j] : path.steps) {
    REQUIRE(std::abs(static_cast<double>(j) - static_cast<double>(i) * 199.0 / 399.0) <= 1.5);
  }
  // Sub-ranges of longer sequences, with the workspace reused.
  const DtwPath again = Align(slow, {100, 300}, fast, {50, 150}, DtwOptions{}, &ws);
  CheckPathShape(again, 200, 100);
}

TEST_CASE("The band keeps the path near the diagonal, and is widened so a path exists") {
  const OrientationSequence a(Movement(100));
  const OrientationSequence b(Movement(1000));
  DtwOptions narrow;
  narrow.band_fraction = 0;  // the minimum that still connects: about slope / 2 + 1
  const DtwPath path = Align(a, {0, 100}, b, {0, 1000}, narrow);
  CheckPathShape(path, 100, 1000);
  for (const auto& [i, j] : path.steps) {
    REQUIRE(std::abs(static_cast<double>(j) - static_cast<double>(i) * 999.0 / 99.0) <= 7.0);
  }
  DtwOptions small;
  small.max_cells = 1;  // narrowed as far as possible, still a path
  CheckPathShape(Align(a, {0, 100}, b, {0, 1000}, small), 100, 1000);
  CheckPathShape(Align(a, {0, 1}, b, {0, 1000}, DtwOptions{}), 1, 1000);
  CheckPathShape(Align(b, {0, 1000}, a, {0, 1}, DtwOptions{}), 1000, 1);
}

#include "emotion/dtw.h"

#include <catch2/catch.hpp>
#include <cmath>

#include "cmu_rounds.h"
#include "emotion/take.h"

using namespace emotion;
using Catch::Detail::Approx;

namespace {

// A movement of every segment: a turn about a fixed axis per segment, by `deg(t)`.
Pose PoseAt(double deg) {
  Pose p;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    const Vec3 axis =
        glm::normalize(Vec3(1.0 + static_cast<double>(s), 2.0, -1.0 * static_cast<double>(s % 3)));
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

namespace {

std::vector<Pose> GlobalPoses(const Take& take, std::size_t begin, std::size_t end) {
  std::vector<Pose> poses;
  for (std::size_t f = begin; f < end; ++f) poses.push_back(ToGlobal(take.frames[f].pose));
  return poses;
}

// Coarse to fine and the whole band on the same pair: the same path cost (it cannot be lower,
// the corridor lies inside the band), on far fewer cells when the band is wide.
void CheckCoarseToFine(const OrientationSequence& a, const OrientationSequence& b,
                       DtwOptions options, std::size_t& fine_cells, std::size_t& band_cells) {
  DtwOptions exact = options;
  exact.coarse_factor = 1;
  REQUIRE(options.coarse_factor > 1);
  const DtwPath whole = Align(a, {0, a.frames()}, b, {0, b.frames()}, exact);
  const DtwPath fast = Align(a, {0, a.frames()}, b, {0, b.frames()}, options);
  CheckPathShape(fast, a.frames(), b.frames());
  CHECK(fast.cost >= whole.cost * (1 - 1e-6));
  CHECK(fast.cost <= whole.cost * (1 + 1e-6) + 1e-6);
  fine_cells += fast.cells;
  band_cells += whole.cells;
}

}  // namespace

TEST_CASE("Coarse to fine finds the whole band's path between a real person's two rounds") {
  // Each part of round 2 of CMU subject 144's sun salutation against the same part of round 1,
  // with the coach's band (a quarter of the part, at least 2 s).
  const Take& one = testing::CmuRound(1);
  const Take& two = testing::CmuRound(2);
  const auto m1 = MilestoneFrames(one);
  const auto m2 = MilestoneFrames(two);
  REQUIRE(m1.ok());
  REQUIRE(m2.ok());
  REQUIRE(m1->size() == m2->size());
  std::size_t fine = 0, band = 0;
  for (std::size_t k = 0; k < m1->size(); ++k) {
    INFO("part " << k + 1);
    const std::size_t b1 = k == 0 ? 0 : (*m1)[k - 1], b2 = k == 0 ? 0 : (*m2)[k - 1];
    const OrientationSequence player(GlobalPoses(two, b2, (*m2)[k] + 1));
    const OrientationSequence expert(GlobalPoses(one, b1, (*m1)[k] + 1));
    DtwOptions options;
    options.min_half_width = 200;
    options.coarse_factor = 4;
    CheckCoarseToFine(player, expert, options, fine, band);
  }
  // The whole band is at least 2 s wide; the corridor about half a second. (At 1/8 of the rate
  // instead of 1/4 the coarse path missed part 8's by 1% of its cost: the defaults are measured
  // on this pair.)
  CHECK(fine * 3 < band);
}

TEST_CASE("Coarse to fine follows a player who holds the pose while the expert waits") {
  // The player keeps the expert's clock, then holds the last pose for 2 s (a live take's wait at
  // the gate), with the band's second line for it; and a player who is slower throughout.
  std::vector<Pose> held = Movement(400);
  for (int i = 0; i < 200; ++i) held.push_back(held.back());
  const OrientationSequence expert(Movement(400));
  DtwOptions live;
  live.end_hold_rows = 200;
  live.coarse_factor = 4;
  DtwOptions slower;
  slower.coarse_factor = 4;
  std::size_t fine = 0, band = 0;
  CheckCoarseToFine(OrientationSequence(held), expert, live, fine, band);
  CheckCoarseToFine(OrientationSequence(Movement(700)), expert, slower, fine, band);
  CHECK(fine * 2 < band);
}

TEST_CASE("Ranges too short to coarsen are aligned through the whole band") {
  const OrientationSequence a(Movement(20));
  const OrientationSequence b(Movement(30));
  DtwOptions exact;
  exact.coarse_factor = 1;
  DtwOptions coarse;
  coarse.coarse_factor = 4;
  const DtwPath whole = Align(a, {0, 20}, b, {0, 30}, exact);
  const DtwPath path = Align(a, {0, 20}, b, {0, 30}, coarse);
  CHECK(path.cells == whole.cells);
  CHECK(path.steps == whole.steps);
}

#include "emotion/synthetic.h"

#include <catch2/catch.hpp>
#include <cmath>

#include "emotion/gate.h"
#include "emotion/routine.h"
#include "sun_salutation.h"

using namespace emotion;
using namespace emotion::testing;
using Catch::Detail::Approx;

namespace {

// The frame of `take` in the middle of routine segment k.
std::size_t Middle(const Take& take, std::size_t k) {
  const auto m = Markers(take);
  const std::size_t begin = k == 1 ? 0 : m[k - 2];
  return (begin + m[k - 1]) / 2;
}

double GlobalError(const Frame& a, const Frame& b, Segment s) {
  return GeodesicAngleDeg(ToGlobal(a.pose)[Index(s)], ToGlobal(b.pose)[Index(s)]);
}

}  // namespace

TEST_CASE("With no faults the synthetic player is the expert") {
  const Take p = MakeSyntheticPlayer(SunExpert(), {});
  REQUIRE(p.frames.size() == SunExpert().frames.size());
  CHECK(p.info.routine == SunExpert().info.routine);
  CHECK(p.info.player == "synthetic");
  for (std::size_t i = 0; i < p.frames.size(); ++i) {
    CHECK(p.frames[i].time_s == Approx(SunExpert().frames[i].time_s));
    CHECK(p.frames[i].milestone == SunExpert().frames[i].milestone);
    for (Segment s : kAllSegments) {
      REQUIRE(GeodesicAngleDeg(p.frames[i].pose[Index(s)], SunExpert().frames[i].pose[Index(s)]) <
              1e-6);
    }
  }
}

TEST_CASE("The synthetic player is deterministic for a seed") {
  SyntheticPlayerOptions o;
  o.noise_deg = 1;
  o.tremor_deg = 0.5;
  const Take a = MakeSyntheticPlayer(SunExpert(), o);
  const Take b = MakeSyntheticPlayer(SunExpert(), o);
  REQUIRE(a.frames.size() == b.frames.size());
  bool same = true;
  for (std::size_t i = 0; i < a.frames.size(); ++i) {
    for (std::size_t s = 0; s < kSegmentCount; ++s)
      same = same && a.frames[i].pose[s] == b.frames[i].pose[s];
  }
  CHECK(same);
  o.seed = 2;
  const Take c = MakeSyntheticPlayer(SunExpert(), o);
  CHECK(c.frames[100].pose[3] != a.frames[100].pose[3]);
}

TEST_CASE("Tempo stretches each routine segment, markers moving with their frames") {
  SyntheticPlayerOptions o;
  o.tempo = {1, 2, 0.5};
  const Take p = MakeSyntheticPlayer(SunExpert(), o);
  const auto em = Markers(SunExpert());
  const auto pm = Markers(p);
  REQUIRE(pm.size() == em.size());
  auto expert_len = [&](std::size_t k) {
    return SunExpert().frames[em[k - 1]].time_s -
           (k == 1 ? 0.0 : SunExpert().frames[em[k - 2]].time_s);
  };
  auto player_len = [&](std::size_t k) {
    return p.frames[pm[k - 1]].time_s - (k == 1 ? 0.0 : p.frames[pm[k - 2]].time_s);
  };
  CHECK(player_len(1) == Approx(expert_len(1)).margin(0.011));
  CHECK(player_len(2) == Approx(2 * expert_len(2)).margin(0.011));
  CHECK(player_len(3) == Approx(0.5 * expert_len(3)).margin(0.011));
  CHECK(player_len(4) == Approx(expert_len(4)).margin(0.011));
  // The milestone frames carry the expert's milestone poses.
  for (std::size_t k = 0; k < pm.size(); ++k) {
    CHECK(GeodesicAngleDeg(p.frames[pm[k]].pose[3], SunExpert().frames[em[k]].pose[3]) < 1e-9);
  }
  const double ratio = 1.0 / (SunExpert().info.rate_hz);
  for (std::size_t i = 1; i < p.frames.size(); ++i) {
    REQUIRE(p.frames[i].time_s - p.frames[i - 1].time_s == Approx(ratio));
  }
}

TEST_CASE("A fault turns one body segment by its angle, only where it was put") {
  SyntheticPlayerOptions o;
  JointFault f;
  f.segment = Segment::kForearmL;
  f.degrees = 25;
  f.in_segments = {4};
  o.faults.push_back(f);
  const Take p = MakeSyntheticPlayer(SunExpert(), o);
  const std::size_t mid = Middle(SunExpert(), 4);
  CHECK(GlobalError(p.frames[mid], SunExpert().frames[mid], Segment::kForearmL) ==
        Approx(25).margin(1e-6));
  CHECK(GlobalError(p.frames[mid], SunExpert().frames[mid], Segment::kUpperArmL) < 1e-6);
  for (std::size_t k : {1u, 3u, 5u, 12u}) {
    const std::size_t m = Middle(SunExpert(), k);
    CHECK(GlobalError(p.frames[m], SunExpert().frames[m], Segment::kForearmL) < 1e-6);
  }
}

TEST_CASE("Tremor shakes the limbs by its amplitude and leaves the trunk") {
  SyntheticPlayerOptions o;
  o.tremor_deg = 2;
  o.tremor_hz = 5;
  const Take p = MakeSyntheticPlayer(SunExpert(), o);
  double limb_max = 0, trunk_max = 0;
  for (std::size_t i = 0; i < p.frames.size(); ++i) {
    const Frame& a = p.frames[i];
    const Frame& b = SunExpert().frames[i];
    limb_max = std::max(limb_max, GeodesicAngleDeg(a.pose[Index(Segment::kShankL)],
                                                   b.pose[Index(Segment::kShankL)]));
    trunk_max = std::max(trunk_max, GlobalError(a, b, Segment::kChest));
  }
  CHECK(limb_max == Approx(2).margin(0.01));
  CHECK(trunk_max < 1e-6);
}

TEST_CASE("Sensor noise has the requested size") {
  SyntheticPlayerOptions o;
  o.noise_deg = 1;
  const Take p = MakeSyntheticPlayer(SunExpert(), o);
  double sum = 0;
  for (std::size_t i = 0; i < p.frames.size(); ++i)
    sum += GlobalError(p.frames[i], SunExpert().frames[i], Segment::kForearmR);
  // The angle of a rotation vector with N(0, sigma) components has mean 2 sigma sqrt(2 / pi).
  CHECK(sum / static_cast<double>(p.frames.size()) == Approx(2 * std::sqrt(2 / kPi)).epsilon(0.05));
}

TEST_CASE("Yaw drift turns the whole body slowly and nothing else") {
  SyntheticPlayerOptions o;
  o.yaw_drift_deg_per_min = 12;
  const Take p = MakeSyntheticPlayer(SunExpert(), o);
  const Frame& last = p.frames.back();
  const Pose global = ToGlobal(last.pose);
  const Pose expert_global = ToGlobal(SunExpert().frames.back().pose);
  const double expected = 12 * last.time_s / 60;
  CHECK(TwistHeadingDeg(global[0]) - TwistHeadingDeg(expert_global[0]) ==
        Approx(expected).margin(1e-6));
  const Pose a = HeadingNormalisedGlobal(last.pose);
  const Pose b = HeadingNormalisedGlobal(SunExpert().frames.back().pose);
  for (std::size_t s = 0; s < kSegmentCount; ++s) CHECK(GeodesicAngleDeg(a[s], b[s]) < 1e-6);
}

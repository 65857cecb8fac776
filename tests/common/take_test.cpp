#include "emotion/take.h"

#include <catch2/catch.hpp>
#include <limits>

using namespace emotion;
using Catch::Detail::Approx;

TEST_CASE("ValidateFrame renormalises near-unit quaternions and names the bad segment") {
  Frame f;
  f.time_s = 1.0;
  f.pose[Index(Segment::kChest)] = Quat(1.0004, 0, 0, 0);
  REQUIRE(ValidateFrame(f, 0.5).ok());
  CHECK(f.pose[Index(Segment::kChest)].w == Approx(1.0).epsilon(1e-15));

  f.pose[Index(Segment::kForearmL)] = Quat(0.5, 0, 0, 0);
  const Status s = ValidateFrame(f, 0.5);
  REQUIRE_FALSE(s.ok());
  CHECK_THAT(s.message(), Catch::StartsWith("segment forearm_l:"));
}

TEST_CASE("ValidateFrame refuses times that go back, are negative, not finite or too late") {
  Frame f;
  f.time_s = 0.9;
  CHECK_FALSE(ValidateFrame(f, 1.0).ok());
  f.time_s = -0.1;
  CHECK_FALSE(ValidateFrame(f, 0.0).ok());
  f.time_s = std::numeric_limits<double>::infinity();
  CHECK_FALSE(ValidateFrame(f, 0.0).ok());
  f.time_s = 1.0;
  CHECK(ValidateFrame(f, 1.0).ok());  // equal times are allowed
  f.time_s = kMaxFrameTimeS;
  CHECK(ValidateFrame(f, 0.0).ok());
  f.time_s = 1e300;  // would overflow a clock's nanoseconds in playback
  const Status late = ValidateFrame(f, 0.0);
  CHECK(late.message().find("past the limit of 1000000 s") != std::string::npos);
}

TEST_CASE("MilestoneFrames wants 1..N in order") {
  Take t;
  t.frames.resize(10);
  t.frames[2].milestone = 1;
  t.frames[5].milestone = 2;
  auto ok = MilestoneFrames(t);
  REQUIRE(ok.ok());
  CHECK(*ok == std::vector<std::size_t>{2, 5});
  t.frames[7].milestone = 4;
  auto bad = MilestoneFrames(t);
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.status().message() == "milestone 4 at frame 7 follows milestone 2");
}

TEST_CASE("ValidateInfo bounds the metadata") {
  TakeInfo info;
  CHECK(ValidateInfo(info).ok());
  TakeInfo long_name;
  long_name.player = std::string(300, 'x');
  CHECK_FALSE(ValidateInfo(long_name).ok());
  TakeInfo no_rate;
  no_rate.rate_hz = 0;
  CHECK_FALSE(ValidateInfo(no_rate).ok());
}

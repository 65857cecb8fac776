// Replay of a take file, the sensor map file, and how samples become frames.
#include <catch2/catch.hpp>

#include "capture-agent/pose/pose_assembler.h"
#include "capture-agent/pose/sensor_map.h"
#include "capture-agent/sources/replay/replay_source.h"
#include "emotion/take_file.h"
#include "recording_sink.h"
#include "temp_dir.h"

namespace emotion::agent {
namespace {

double MaxAngleDeg(const Pose& a, const Pose& b) {
  double worst = 0;
  for (std::size_t i = 0; i < kSegmentCount; ++i)
    worst = std::max(worst, GeodesicAngleDeg(a[i], b[i]));
  return worst;
}

Take SmallTake(int frames) {
  Take take;
  take.info.routine = "sun-salutation";
  take.info.player = "test";
  take.info.recorded_at = "2026-12-13T10:00:00Z";
  take.info.source = "test";
  for (int k = 0; k < frames; ++k) {
    Frame f;
    f.time_s = k * 0.01;
    f.pose[Index(Segment::kForearmL)] = RotZDeg(k);
    f.pose[Index(Segment::kPelvis)] = RotYDeg(k * 0.5);
    take.frames.push_back(f);
  }
  return take;
}

TEST_CASE("Replay: frames come back through the calibration path unchanged", "[replay]") {
  emotion::testing::TempDir dir;
  const Take take = SmallTake(50);
  REQUIRE(WriteTakeFile(dir.file("t.take"), take).ok());
  auto replay = ReplaySource::Open(dir.file("t.take"), 10.0);
  REQUIRE(replay.ok());
  testing::RecordingSink sink;
  REQUIRE((*replay)->Start(sink).ok());
  REQUIRE(sink.WaitForSets(50));
  REQUIRE(sink.WaitFor([&] { return !sink.notices_locked().empty(); }));
  CHECK_THAT(sink.notices()[0], Catch::Contains("finished (50 frames)"));
  PoseAssembler body{SensorMap{}};
  std::vector<std::string> notices;
  const auto sets = sink.sets();
  for (int k = 0; k < 50; ++k) {
    auto frame = body.Add(sets[k].samples, sets[k].complete, notices);
    REQUIRE(frame);
    CHECK(MaxAngleDeg(frame->relative, take.frames[k].pose) < 1e-9);
  }
}

TEST_CASE("Replay: a missing or broken file is refused with its name", "[replay]") {
  emotion::testing::TempDir dir;
  auto missing = ReplaySource::Open(dir.file("none.take"), 1.0);
  REQUIRE_FALSE(missing.ok());
  CHECK_THAT(missing.status().message(), Catch::Contains("none.take"));
  CHECK_FALSE(ReplaySource::Open(dir.file("none.take"), 0).ok());
}

TEST_CASE("Sensor map: parse and format, errors name the line", "[map]") {
  const std::string text =
      "# a comment\n"
      "pelvis xsens:00500100\n"
      "forearm_l   slimevr:02:11:22:33:44:00/1   offset 0 0 90  # strapped on sideways\n"
      "\n"
      "chest xsens:bus2\n";
  auto map = SensorMap::Parse(text, "body.map");
  REQUIRE(map.ok());
  REQUIRE(map->entries().size() == 3);
  CHECK(GeodesicAngleDeg(map->Mounting()[Index(Segment::kForearmL)], RotXDeg(90)) < 1e-9);
  auto again = SensorMap::Parse(map->Format(), "formatted");
  REQUIRE(again.ok());
  CHECK(again->Format() == map->Format());

  auto bad_segment = SensorMap::Parse("pelvis xsens:1\nelbow xsens:2\n", "body.map");
  REQUIRE_FALSE(bad_segment.ok());
  CHECK_THAT(bad_segment.status().message(),
             Catch::Contains("body.map:2: unknown segment 'elbow'"));
  CHECK_FALSE(SensorMap::Parse("pelvis xsens:1\npelvis xsens:2\n", "m").ok());
  CHECK_FALSE(SensorMap::Parse("pelvis xsens:1\nchest xsens:1\n", "m").ok());
  CHECK_FALSE(SensorMap::Parse("pelvis xsens:1 offset 0 0 nan\n", "m").ok());
  CHECK_FALSE(SensorMap::Parse("pelvis nocolon\n", "m").ok());
  CHECK_FALSE(SensorMap::Parse(std::string(kMaxMapFileBytes + 1, '#'), "m").ok());
}

TEST_CASE("Sensor map: resolution by key or position or name or arrival order", "[map]") {
  auto map = *SensorMap::Parse("chest xsens:bus2\npelvis xsens:00500100\n", "m");
  CHECK(map.Resolve({"xsens:00500100", "xsens:bus1", Identity(), {}}) == Segment::kPelvis);
  CHECK(map.Resolve({"xsens:00500177", "xsens:bus2", Identity(), {}}) == Segment::kChest);
  CHECK_FALSE(map.Resolve({"xsens:00500178", "xsens:bus3", Identity(), {}}));

  SensorMap none;
  CHECK(none.Resolve({"sim:shank_l", "", Identity(), {}}) == Segment::kShankL);
  CHECK(none.Resolve({"xsens:00500100", "xsens:bus3", Identity(), {}}) == Segment::kUpperArmL);
  bool assigned = false;
  CHECK(none.Resolve({"slimevr:aa/0", "", Identity(), {}}, &assigned) == Segment::kPelvis);
  CHECK(assigned);
  CHECK(none.Resolve({"slimevr:aa/1", "", Identity(), {}}) == Segment::kChest);
  CHECK(none.Resolve({"slimevr:aa/0", "", Identity(), {}}, &assigned) == Segment::kPelvis);
  CHECK_FALSE(assigned);

  // --segments of a knee patient: the bus positions and arrivals go on the worn segments only.
  const SegmentSet knee = *ParseSegmentSet("pelvis,thigh_l,shank_l,thigh_r,shank_r");
  SensorMap five;
  CHECK(five.Resolve({"xsens:00500100", "xsens:bus2", Identity(), {}}, nullptr, knee) ==
        Segment::kThighL);
  CHECK_FALSE(five.Resolve({"xsens:00500100", "xsens:bus6", Identity(), {}}, nullptr, knee));
  CHECK(five.Resolve({"slimevr:aa/0", "", Identity(), {}}, nullptr, knee) == Segment::kPelvis);
  CHECK(five.Resolve({"slimevr:aa/1", "", Identity(), {}}, nullptr, knee) == Segment::kThighL);
  CHECK(five.Resolve({"slimevr:aa/2", "", Identity(), {}}, nullptr, knee) == Segment::kShankL);
}

TEST_CASE("Assembler: single-sensor sets wait for every live sensor but not for silent ones",
          "[assembler]") {
  auto map = *SensorMap::Parse("pelvis slimevr:a/0\nchest slimevr:a/1\n", "m");
  PoseAssembler body(map, 0.5);
  std::vector<std::string> notices;
  const SteadyTime t0 = std::chrono::steady_clock::now();
  auto at = [&](int ms) { return t0 + std::chrono::milliseconds(ms); };
  auto add = [&](const char* key, int ms, double yaw) {
    SensorSample s{key, "", RotZDeg(yaw), at(ms)};
    return body.Add(std::span<const SensorSample>(&s, 1), false, notices);
  };
  CHECK(add("slimevr:a/0", 0, 0));        // the first sample: nobody else is live yet
  CHECK_FALSE(add("slimevr:a/1", 1, 0));  // the pelvis is live: wait for it
  CHECK(add("slimevr:a/0", 10, 10));
  CHECK_FALSE(add("slimevr:a/0", 20, 10));  // waits for the chest
  auto frame = add("slimevr:a/1", 21, 30);
  REQUIRE(frame);
  CHECK(TwistHeadingDeg(frame->relative[Index(Segment::kChest)]) == Approx(20).margin(1e-6));
  CHECK(frame->arrival == at(21));
  // The chest goes quiet: after max_wait (15 ms) the pelvis alone makes frames.
  CHECK_FALSE(add("slimevr:a/0", 30, 0));
  CHECK_FALSE(add("slimevr:a/0", 40, 0));
  CHECK(add("slimevr:a/0", 46, 0));
  // After the silence time it no longer holds anything back.
  CHECK(add("slimevr:a/0", 700, 0));
  CHECK(add("slimevr:a/0", 710, 0));
  auto report = body.Report(at(1000), notices);
  CHECK(report[Index(Segment::kChest)].silent);
  CHECK_FALSE(report[Index(Segment::kPelvis)].silent);
  bool named = false;
  for (const auto& n : notices)
    named |= n.find("slimevr:a/1 (chest) is silent") != std::string::npos;
  CHECK(named);
  // Unmapped sensors are ignored and said once.
  notices.clear();
  add("slimevr:b/0", 1001, 0);
  add("slimevr:b/0", 1002, 0);
  CHECK(notices.size() == 1);
}

TEST_CASE("Assembler: dropped counts and health and heading reset", "[assembler]") {
  PoseAssembler body{SensorMap{}};
  std::vector<std::string> notices;
  std::vector<SensorSample> set;
  for (Segment s : kAllSegments)
    set.push_back(
        {"sim:" + std::string(SegmentName(s)), "", RotZDeg(40), std::chrono::steady_clock::now()});
  REQUIRE(body.Add(set, true, notices));
  body.Dropped("sim:chest");
  body.Dropped("sim:chest");
  body.Dropped("xsens:/dev/ttyUSB0");
  body.Health({"sim:chest", 0.5f, -70});
  auto report = body.Report(std::chrono::steady_clock::now(), notices);
  CHECK(report[1].dropped == 2);
  CHECK(report[1].battery == 0.5f);
  CHECK(report[1].signal_dbm == -70);
  CHECK(body.dropped_total() == 3);
  body.HeadingReset();
  auto frame = body.Add(set, true, notices);
  CHECK(TwistHeadingDeg(frame->relative[0]) == Approx(0).margin(1e-9));
}

}  // namespace
}  // namespace emotion::agent

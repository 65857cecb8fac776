// `emotionctl take import --format mtmanager`, run as the real program on OpenSim's OpenSense
// recording (tests/data/opensense-mtw/README.md).
#include <catch2/catch.hpp>
#include <fstream>
#include <string>

#include "emotion/take_file.h"
#include "real_motion.h"
#include "shell.h"
#include "temp_dir.h"

namespace {

emotion::testing::ShellRun Ctl(const std::string& args) {
  return emotion::testing::RunShell(std::string(EMOTIONCTL_PATH) + " " + args + " 2>&1");
}

void Write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

}  // namespace

TEST_CASE("take import --format mtmanager reads a folder of MTw exports with OpenSim's map",
          "[mtmanager]") {
  emotion::testing::TempDir dir;
  const std::string mtw = emotion::testing::OpenSenseMtwDir();
  const std::string take = dir.file("walk.take");
  const auto r = Ctl("take import --format mtmanager " + mtw + " " + take + " --map " + mtw +
                     "/myIMUMappings.xml --routine walk --player opensense");
  INFO(r.out);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::StartsWith(
                        "MT Manager exports: 6 sensors at 100 Hz, filter profile human (46.1), "
                        "2452 frames (24.51 s)"));
  CHECK_THAT(r.out, Catch::Contains(
                        "  pelvis       00B42279: 2493 samples, packets 472..2964, 0 missing"));
  CHECK_THAT(r.out, Catch::Contains("device 00B421EF (calcn_r_imu) is on no segment of ours"));
  CHECK_THAT(r.out, Catch::Contains("  not worn: upper_arm_l,forearm_l,upper_arm_r,forearm_r"));
  auto read = emotion::ReadTakeFile(take);
  REQUIRE(read.ok());
  CHECK(read->frames.size() == 2452);
  CHECK(read->info.routine == "walk");

  const auto info = Ctl("take info " + take);
  CHECK_THAT(info.out, Catch::Contains(
                           "worn:        pelvis,chest,thigh_l,shank_l,thigh_r,shank_r (6 of 10)"));

  // Two files named on the command line, with our own map: a take of the two.
  Write(dir.file("map.txt"), "00B42279 pelvis\n00B4227C thigh_r  # right femur\n");
  const std::string two = dir.file("two.take");
  const auto pair =
      Ctl("take import --format mtmanager " + mtw + "/MT_012005D6_009-001_00B42279.txt " + mtw +
          "/MT_012005D6_009-001_00B4227C.txt " + two + " --map " + dir.file("map.txt") +
          " --standing 0:2");
  INFO(pair.out);
  REQUIRE(pair.exit_code == 0);
  CHECK_THAT(pair.out, Catch::Contains("2 sensors at 100 Hz"));
}

TEST_CASE("take import --format mtmanager says what is wrong and writes nothing", "[mtmanager]") {
  emotion::testing::TempDir dir;
  const std::string mtw = emotion::testing::OpenSenseMtwDir();
  const std::string take = dir.file("x.take");
  Write(dir.file("map.txt"), "00B42279 pelvis\n00B4227C femur_r\n");
  auto r =
      Ctl("take import --format mtmanager " + mtw + " " + take + " --map " + dir.file("map.txt"));
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.out, Catch::Contains("map.txt:2: 'femur_r' is not a segment"));

  r = Ctl("take import --format mtmanager " + mtw + " " + take);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.out, Catch::Contains("--format mtmanager needs --map"));

  Write(dir.file("MT_x_00B42279.txt"),
        "// Update Rate: 100Hz\nPacketCounter\tQuat_q0\tQuat_q1\tQuat_q2\tQuat_q3\n"
        "1\t1\t0\t0\t0\n2\t1\t0\tzero\t0\n");
  Write(dir.file("map.txt"), "00B42279 pelvis\n");
  r = Ctl("take import --format mtmanager " + dir.file("MT_x_00B42279.txt") + " " + take +
          " --map " + dir.file("map.txt"));
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.out,
             Catch::Contains("MT_x_00B42279.txt:4, column 4 (Quat_q2): 'zero' is not a number"));
  CHECK_FALSE(std::ifstream(take).good());
}

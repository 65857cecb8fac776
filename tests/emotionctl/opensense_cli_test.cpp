// `emotionctl take export|import --format opensense`, run as the real program in a temporary
// folder.
#include <algorithm>
#include <catch2/catch.hpp>
#include <fstream>
#include <string>

#include "emotion/take_file.h"
#include "shell.h"
#include "temp_dir.h"

using emotion::testing::TempDir;

namespace {

emotion::testing::ShellRun Ctl(const std::string& args) {
  return emotion::testing::RunShell(std::string(EMOTIONCTL_PATH) + " " + args + " 2>&1");
}

TEST_CASE(
    "take export --format opensense writes OpenSim's orientations, and import reads them back") {
  TempDir dir;
  const std::string take = dir.file("expert.take"), sto = dir.file("expert.sto"),
                    back = dir.file("back.take");
  REQUIRE(Ctl("routine export sun-salutation -o " + take).exit_code == 0);
  REQUIRE(Ctl("take export --format opensense " + take + " " + sto).exit_code == 0);
  const std::string text = emotion::testing::ReadFileText(sto);
  CHECK(text.starts_with(
      "DataRate=100.000000\nDataType=Quaternion\nversion=3\nOpenSimVersion=4.5\nendheader\n"
      "time\tpelvis_imu\ttorso_imu\thumerus_l_imu\tradius_l_imu\t"));

  const auto r = Ctl("take import --format opensense " + sto + " " + back +
                     " --routine sun-salutation --player expert");
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains(sto + ": 10 IMUs -> ") &&
                        Catch::Contains(" frames at 100 Hz (DataRate)"));
  CHECK_THAT(r.out, Catch::Contains("  used: pelvis_imu, torso_imu, humerus_l_imu, radius_l_imu,"));
  auto a = emotion::ReadTakeFile(take);
  auto b = emotion::ReadTakeFile(back);
  REQUIRE(a.ok());
  REQUIRE(b.ok());
  CHECK(b->info.routine == "sun-salutation");
  CHECK(b->info.source == "opensense:" + sto);
  CHECK(b->info.worn.IsAll());
  REQUIRE(a->frames.size() == b->frames.size());
  double worst_rad = 0;
  std::size_t other_times = 0;
  for (std::size_t i = 0; i < a->frames.size(); ++i) {
    if (a->frames[i].time_s != b->frames[i].time_s) ++other_times;
    for (std::size_t s = 0; s < emotion::kSegmentCount; ++s) {
      worst_rad = std::max(worst_rad,
                           emotion::GeodesicAngleRad(a->frames[i].pose[s], b->frames[i].pose[s]));
    }
  }
  CHECK(other_times == 0);
  CHECK(worst_rad < 1e-9);
}

TEST_CASE(
    "take import --format opensense reports the columns it leaves out and the segments without "
    "one") {
  TempDir dir;
  const std::string sto = dir.file("walk.sto"), out = dir.file("walk.take");
  std::ofstream(sto)
      << "DataRate=50.000000\nDataType=Quaternion\nversion=3\nOpenSimVersion=4.1\nendheader\n"
         "time\tpelvis_imu\tcalcn_r_imu\tfemur_r_imu\ttibia_r_imu\n"
         "0\t1,0,0,0\t1,0,0,0\t1,0,0,0\t1,0,0,0\n"
         "0.02\t1,0,0,0\t1,0,0,0\t1,0,0,0\t1,0,0,0\n";
  const auto r = Ctl("take import --format opensense " + sto + " " + out);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains(sto + ": 3 IMUs -> 2 frames at 50 Hz (DataRate)"));
  CHECK_THAT(r.out, Catch::Contains("  ignored (no segment of ours): calcn_r_imu"));
  CHECK_THAT(r.out,
             Catch::Contains("  unworn (no column): "
                             "chest,upper_arm_l,forearm_l,upper_arm_r,forearm_r,thigh_l,shank_l"));
  auto take = emotion::ReadTakeFile(out);
  REQUIRE(take.ok());
  CHECK(take->info.worn.Count() == 3);

  // Out again: only the worn segments have a column.
  const std::string again = dir.file("again.sto");
  REQUIRE(Ctl("take export --format opensense " + out + " " + again).exit_code == 0);
  CHECK_THAT(emotion::testing::ReadFileText(again),
             Catch::Contains("endheader\ntime\tpelvis_imu\tfemur_r_imu\ttibia_r_imu\n"));
}

TEST_CASE(
    "take import --format opensense of a bad file names the file, line and column and writes "
    "nothing") {
  TempDir dir;
  const std::string sto = dir.file("walk.sto"), out = dir.file("out.take");
  std::ofstream(sto)
      << "DataRate=100\nDataType=Quaternion\nendheader\ntime\tpelvis_imu\tfemur_l_imu\n"
         "0\t1,0,0,0\t1,0,0,0\n0.01\t1,0,0,0\t0.5,0.5,0.5,0.4\n";
  auto r = Ctl("take import --format opensense " + sto + " " + out);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.out, Catch::Contains(
                        sto + ":6, column 3 (femur_l_imu): '0.5,0.5,0.5,0.4': quaternion norm"));
  CHECK_FALSE(std::ifstream(out).good());
  CHECK_FALSE(std::ifstream(out + ".tmp").good());

  r = Ctl("take import --format opensense " + sto + " " + out + " --rate 50");
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.out, Catch::Contains("--skeleton and --rate are for --format bvh"));
  r = Ctl("take import --format sto " + sto + " " + out);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.out, Catch::Contains("opensense") && Catch::Contains("not 'sto'"));
}

}  // namespace

// emotionctl's local commands, run as the real program in a temporary folder.
#include <sys/wait.h>

#include <array>
#include <catch2/catch.hpp>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "emotion/routine.h"
#include "emotion/take_csv.h"
#include "emotion/take_file.h"
#include "real_motion.h"
#include "shell.h"
#include "temp_dir.h"

using emotion::testing::TempDir;

namespace {

using Run = emotion::testing::ShellRun;

// Runs emotionctl with a shell-quoted argument string; captures both streams.
Run Ctl(const std::string& args) {
  return emotion::testing::RunShell(std::string(EMOTIONCTL_PATH) + " " + args + " 2>&1");
}

std::string Slurp(const std::string& path) { return emotion::testing::ReadFileText(path); }

}  // namespace

TEST_CASE("routine list names the sun salutation with its twelve milestones") {
  const Run r = Ctl("routine list");
  CHECK(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::StartsWith("sun-salutation\t12 milestones\t"));
}

TEST_CASE("routine show lists every milestone with its expert time") {
  const Run r = Ctl("routine show sun-salutation");
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains("Downward-facing dog (Adho Mukha Svanasana)"));
  CHECK_THAT(r.out, Catch::Contains(" 12 "));
}

TEST_CASE("routine export writes the expert take, and take info reads it back") {
  TempDir dir;
  const std::string take = dir.file("expert.take");
  REQUIRE(Ctl("routine export sun-salutation -o " + take).exit_code == 0);
  auto read = emotion::ReadTakeFile(take);
  REQUIRE(read.ok());
  const auto expected = emotion::MakeExpertTake(*emotion::BuiltinRoutine("sun-salutation"));
  CHECK(read->frames.size() == expected.frames.size());
  CHECK(read->info.routine == "sun-salutation");

  const Run info = Ctl("take info " + take);
  REQUIRE(info.exit_code == 0);
  CHECK_THAT(info.out, Catch::Contains("routine:     sun-salutation"));
  CHECK_THAT(info.out, Catch::Contains("milestones:  12"));
  CHECK_THAT(info.out, Catch::Contains("frames:      " + std::to_string(expected.frames.size())));
}

TEST_CASE("take export to CSV and import back gives the same take") {
  TempDir dir;
  const std::string take = dir.file("expert.take"), csv = dir.file("expert.csv"),
                    back = dir.file("back.take"), bvh = dir.file("expert.bvh");
  REQUIRE(Ctl("routine export sun-salutation -o " + take).exit_code == 0);
  REQUIRE(Ctl("take export --format csv " + take + " " + csv).exit_code == 0);
  CHECK(Slurp(csv).rfind(emotion::CsvHeader() + "\n", 0) == 0);
  REQUIRE(
      Ctl("take import --format csv " + csv + " " + back + " --routine sun-salutation").exit_code ==
      0);
  auto a = emotion::ReadTakeFile(take);
  auto b = emotion::ReadTakeFile(back);
  REQUIRE(a.ok());
  REQUIRE(b.ok());
  REQUIRE(a->frames.size() == b->frames.size());
  for (std::size_t i = 0; i < a->frames.size(); ++i) {
    REQUIRE(a->frames[i].time_s == b->frames[i].time_s);
    REQUIRE(a->frames[i].milestone == b->frames[i].milestone);
    for (std::size_t j = 0; j < emotion::kSegmentCount; ++j) {
      REQUIRE(emotion::GeodesicAngleDeg(a->frames[i].pose[j], b->frames[i].pose[j]) < 1e-6);
    }
  }
  REQUIRE(Ctl("take export --format bvh " + take + " " + bvh).exit_code == 0);
  CHECK(Slurp(bvh).rfind("HIERARCHY", 0) == 0);
}

TEST_CASE("take import names the line and column of a bad value and writes nothing") {
  TempDir dir;
  const std::string csv = dir.file("bad.csv"), out = dir.file("out.take");
  std::string row = "0.01,0";
  for (int i = 0; i < 10; ++i) row += ",1,0,0,0";
  std::string bad_row = "0.02,0";
  for (int i = 0; i < 10; ++i) bad_row += i == 2 ? ",abc,0,0,0" : ",1,0,0,0";
  std::ofstream(csv) << emotion::CsvHeader() << "\n" << row << "\n" << bad_row << "\n";
  const Run r = Ctl("take import --format csv " + csv + " " + out);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.out, Catch::Contains("line 3"));
  CHECK_THAT(r.out, Catch::Contains("upper_arm_l_qw"));
  CHECK_FALSE(std::ifstream(out).good());
}

TEST_CASE("take import --format bvh reads the CMU sun salutation, and take info shows its frames") {
  TempDir dir;
  const std::string take = dir.file("cmu.take");
  const std::string bvh = emotion::testing::CmuSunSalutationBvhPath();
  Run r = Ctl("take import --format bvh " + bvh + " " + take +
              " --routine sun-salutation --player cmu");
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains(
                        "skeleton cmu (by its joint names), 4956 BVH frames at 120 Hz (the first, "
                        "a rest pose, dropped) -> 4129 frames at 100 Hz"));
  CHECK_THAT(r.out, Catch::Contains("forearm_l hinge: bent up to"));
  r = Ctl("take info " + take);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains("frames:      4129 at 100 Hz, 41.28 s"));
  CHECK_THAT(r.out, Catch::Contains("source:      bvh:" + bvh));
  CHECK_THAT(r.out, Catch::Contains("player:      cmu"));

  const std::string map = dir.file("cmu.map");
  std::ofstream(map)
      << "pelvis Hips\nchest Spine1\nupper_arm_l LeftArm\nforearm_l LeftForeArm\n"
         "upper_arm_r RightArm\nforearm_r RightForeArm\nthigh_l LeftUpLeg\nshank_l LeftLeg\n"
         "thigh_r RightUpLeg\nshank_r RightLeg\n";
  r = Ctl("take import --format bvh " + bvh + " " + take + " --skeleton " + map + " --rate 50");
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains("skeleton " + map + ", 4956 BVH frames"));
  r = Ctl("take info " + take);
  CHECK_THAT(r.out, Catch::Contains("frames:      2065 at 50 Hz"));
}

TEST_CASE("take import refuses a map past its bound without reading on") {
  // /dev/zero never ends: read whole, it would fill memory; `timeout` ends a regression.
  TempDir dir;
  const std::string bvh = emotion::testing::CmuSunSalutationBvhPath(), out = dir.file("out.take");
  Run r = emotion::testing::RunShell("timeout 60 " + std::string(EMOTIONCTL_PATH) +
                                     " take import --format bvh " + bvh + " " + out +
                                     " --skeleton /dev/zero 2>&1");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.out, Catch::Contains("/dev/zero: larger than 65536 bytes"));
  r = emotion::testing::RunShell("timeout 60 " + std::string(EMOTIONCTL_PATH) +
                                 " take import --format mtmanager " + dir.path().string() + " " +
                                 out + " --map /dev/zero 2>&1");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.out, Catch::Contains("/dev/zero: larger than 1048576 bytes"));
  CHECK_FALSE(std::ifstream(out).good());
}

TEST_CASE("take import --format bvh of a bad file names the line and writes nothing") {
  TempDir dir;
  const std::string bvh = dir.file("cut.bvh"), out = dir.file("out.take");
  const std::string whole = Slurp(emotion::testing::CmuSunSalutationBvhPath());
  std::ofstream(bvh) << whole.substr(0, whole.size() / 2);
  Run r = Ctl("take import --format bvh " + bvh + " " + out);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.out, Catch::Contains(bvh + ":"));
  CHECK_THAT(r.out, Catch::Contains("frame"));
  CHECK_FALSE(std::ifstream(out).good());
  CHECK_FALSE(std::ifstream(out + ".tmp").good());

  r = Ctl("take import --format bvh " + emotion::testing::CmuSunSalutationBvhPath() + " " + out +
          " --skeleton " + dir.file("no-such.map"));
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.out, Catch::Contains("not a built-in skeleton") && Catch::Contains("no-such.map"));
  CHECK_FALSE(std::ifstream(out).good());
  r = Ctl("take import --format bvh " + bvh + " " + out + " --rate 5000");
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.out, Catch::Contains("--rate needs a number from 1 to 1000"));
  r = Ctl("take import --format csv " + bvh + " " + out + " --skeleton cmu");
  CHECK(r.exit_code == 2);
}

TEST_CASE("usage errors exit 2 and say what was wrong, failures exit 1") {
  Run r = Ctl("take export " + std::string("in out"));
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.out, Catch::Contains("--format is required"));
  r = Ctl("frobnicate");
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.out, Catch::Contains("unknown command 'frobnicate'"));
  r = Ctl("routine export sun-salutation");
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.out, Catch::Contains("-o FILE is required"));
  r = Ctl("routine show moon-salutation");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.out, Catch::Contains("no built-in routine 'moon-salutation'"));
  r = Ctl("take info /nonexistent/x.take");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.out, Catch::Contains("/nonexistent/x.take"));
}

TEST_CASE("routine check reports the first error of a routine file") {
  TempDir dir;
  const std::string file = dir.file("mine.routine");
  std::ofstream(file) << "routine mine\nmilestone a\n  knee_l bend 30\n";
  const Run r = Ctl("routine check " + file);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.out, Catch::Contains("mine.routine:3: joint knee_l has no angle 'bend'"));
}

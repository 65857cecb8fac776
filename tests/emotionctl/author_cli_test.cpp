// `emotionctl routine author`: a routine from a recording, run as the real program in a temporary
// folder on the CMU sun salutation (tests/data/cmu-144_30/README.md).
#include <catch2/catch.hpp>
#include <filesystem>
#include <string>

#include "emotion/routine.h"
#include "emotion/take_file.h"
#include "real_motion.h"
#include "shell.h"
#include "temp_dir.h"

using emotion::testing::TempDir;

namespace {

using Run = emotion::testing::ShellRun;

Run Ctl(const std::string& args) {
  return emotion::testing::RunShell(std::string(EMOTIONCTL_PATH) + " " + args + " 2>&1");
}

}  // namespace

TEST_CASE("routine author makes a routine and its expert take from round 2, like sun-salutation-a",
          "[authoring]") {
  TempDir dir;
  const std::string bvh = emotion::testing::CmuSunSalutationBvhPath();
  REQUIRE(std::filesystem::exists(bvh));
  const std::string whole = dir.file("whole.take"), round = dir.file("round2.take");
  REQUIRE(Ctl("take import --format bvh " + bvh + " " + whole +
              " --skeleton cmu --rate 100 --standing 0.2:0.6")
              .exit_code == 0);
  REQUIRE(Ctl("take cut " + whole + " " + round + " --from 24.7 --to 40.6").exit_code == 0);

  const std::string out = dir.file("mine.routine");
  const Run r = Ctl("routine author --take " + round +
                    " --like sun-salutation-a --still 40 --min-hold 0 -o " + out);
  CAPTURE(r.out);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains("12 holds found, matched to sun-salutation-a"));
  CHECK_THAT(r.out, Catch::Contains("1 raised-arms"));
  CHECK_THAT(r.out, Catch::Contains("not found in the recording: 7 downward-dog"));
  CHECK_THAT(r.out,
             Catch::Contains("wrote " + out + " and its expert take " + dir.file("mine.take")));

  // What `routine upload FILE --expert-take mine.take` sends: the file parses, the take fits it.
  const Run check = Ctl("routine check " + out);
  CHECK(check.exit_code == 0);
  CHECK_THAT(check.out, Catch::Contains("ok, 10 milestones"));
  auto routine = emotion::ParseRoutine(emotion::testing::ReadFileText(out), out);
  REQUIRE(routine.ok());
  CHECK(routine->id == "mine");
  CHECK(routine->title == "Sun salutation A (recorded)");
  auto expert = emotion::ReadTakeFile(dir.file("mine.take"));
  REQUIRE(expert.ok());
  CHECK(expert->info.routine == "mine");
  auto marks = emotion::MilestoneFrames(*expert);
  REQUIRE(marks.ok());
  CHECK(marks->size() == routine->milestones.size());
}

TEST_CASE("routine author says when a take has no holds, and what to try", "[authoring]") {
  TempDir dir;
  const std::string take = dir.file("expert.take");
  REQUIRE(Ctl("routine export sun-salutation -o " + take).exit_code == 0);
  const Run none =
      Ctl("routine author --take " + take + " --min-hold 30 -o " + dir.file("x.routine"));
  CHECK(none.exit_code == 1);
  CHECK_THAT(none.out, Catch::Contains("no holds found"));
  CHECK_THAT(none.out, Catch::Contains("a shorter --min-hold"));
  CHECK_FALSE(std::filesystem::exists(dir.file("x.routine")));

  // Without --like: pose-1, pose-2, ..., the id from the file's name.
  const Run plain = Ctl("routine author --take " + take + " -o " + dir.file("made.routine"));
  REQUIRE(plain.exit_code == 0);
  CHECK_THAT(plain.out, Catch::Contains("13 holds found"));
  CHECK_THAT(plain.out, Catch::Contains("start"));
  CHECK_THAT(plain.out, Catch::Contains("12 pose-12"));
  CHECK(Ctl("routine check " + dir.file("made.routine")).exit_code == 0);

  const Run usage = Ctl("routine author -o " + dir.file("y.routine"));
  CHECK(usage.exit_code == 2);
  CHECK_THAT(usage.out, Catch::Contains("--take T.take is required"));
}

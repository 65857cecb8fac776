// `emotionctl feedback` and `emotionctl synth`, run as the real program on take files in a
// temporary folder.
#include <sys/wait.h>

#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "emotion/feedback_json.h"
#include "emotion/feedback_options.h"
#include "emotion/routine.h"
#include "emotion/synthetic.h"
#include "emotion/take_file.h"
#include "shell.h"
#include "temp_dir.h"

using emotion::testing::TempDir;

namespace {

struct Run {
  int exit_code = -1;
  std::string out;  // standard output
  std::string err;  // standard error
};

// Runs emotionctl with a shell-quoted argument string; standard error goes to a file.
Run Ctl(const TempDir& dir, const std::string& args) {
  const std::string err_path = dir.file("stderr.txt");
  const auto run =
      emotion::testing::RunShell(std::string(EMOTIONCTL_PATH) + " " + args + " 2>" + err_path);
  return {run.exit_code, run.out, emotion::testing::ReadFileText(err_path)};
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

emotion::Take SunExpert() {
  auto routine = emotion::BuiltinRoutine("sun-salutation");
  REQUIRE(routine.ok());
  return emotion::MakeExpertTake(*routine);
}

// A folder with the sun salutation's expert take in it, as expert.take.
struct Folder {
  TempDir dir;
  std::string expert = dir.file("expert.take");
  Folder() { REQUIRE(emotion::WriteTakeFile(expert, SunExpert()).ok()); }
};

}  // namespace

TEST_CASE("synth puts a fault where asked and feedback --json finds it there") {
  Folder f;
  const std::string player = f.dir.file("player.take");
  const Run synth = Ctl(
      f.dir, "synth --expert " + f.expert + " -o " + player + " --fault forearm_l:25:4 --seed 7");
  INFO(synth.err);
  REQUIRE(synth.exit_code == 0);
  CHECK_THAT(synth.out, Catch::Contains("12 milestones"));

  const Run fb = Ctl(f.dir, "feedback --expert " + f.expert + " --player " + player + " --json");
  INFO(fb.err);
  REQUIRE(fb.exit_code == 0);
  auto parsed = emotion::FeedbackFromJson(fb.out);
  REQUIRE(parsed.ok());
  CHECK(parsed->worst_segment == 4);
  REQUIRE(parsed->segments.size() == 12);
  REQUIRE_FALSE(parsed->segments[3].worst_bones.empty());
  CHECK(parsed->segments[3].worst_bones[0] == emotion::Segment::kForearmL);
  CHECK(parsed->overall.score < 100);
}

TEST_CASE("feedback and report rate a live take with what its gate did, as the server does") {
  Folder f;
  // A player a third slower than the expert, who kept it waiting 2.5 s at every gate (the gate
  // asked for a hold of 1 s), passed milestone 4 at a widened 20 degrees and skipped milestone 9.
  emotion::SyntheticPlayerOptions o;
  o.tempo_all = 1.3;
  o.noise_deg = 0.3;
  emotion::Take live = emotion::MakeSyntheticPlayer(SunExpert(), o);
  for (std::uint32_t k = 1; k <= 12; ++k) {
    emotion::AddGateRecord(live.info, {k, 2.5, 1.0, k == 4 ? 20.0 : 15.0, k == 9});
  }
  const std::string player = f.dir.file("live.take");
  REQUIRE(emotion::WriteTakeFile(player, live).ok());
  // The takes as emotionctl reads them.
  auto expert = emotion::ReadTakeFile(f.expert);
  REQUIRE(expert.ok());
  auto read = emotion::ReadTakeFile(player);
  REQUIRE(read.ok());
  REQUIRE(read->info.gate == live.info.gate);
  auto expected = emotion::ComputeFeedback(*expert, *read, emotion::FeedbackOptionsFor(read->info));
  REQUIRE(expected.ok());
  auto offline = emotion::ComputeFeedback(*expert, *read);
  REQUIRE(offline.ok());
  REQUIRE(emotion::FeedbackToJson(*offline) != emotion::FeedbackToJson(*expected));

  const Run json = Ctl(f.dir, "feedback --expert " + f.expert + " --player " + player + " --json");
  INFO(json.err);
  REQUIRE(json.exit_code == 0);
  CHECK(json.out == emotion::FeedbackToJson(*expected));
  const Run table = Ctl(f.dir, "feedback --expert " + f.expert + " --player " + player);
  REQUIRE(table.exit_code == 0);
  CHECK(table.out == emotion::FeedbackTable(*expected));
  auto parsed = emotion::FeedbackFromJson(json.out);
  REQUIRE(parsed.ok());
  CHECK(parsed->segments[3].gate_tolerance_deg == 20.0);
  CHECK(parsed->segments[8].skipped);
  CHECK(parsed->segments[0].timing.wait_s == 2.5);
  // --band and --worst still apply on top of the take's own options.
  const Run worst =
      Ctl(f.dir, "feedback --expert " + f.expert + " --player " + player + " --json --worst 1");
  REQUIRE(worst.exit_code == 0);
  auto one = emotion::FeedbackFromJson(worst.out);
  REQUIRE(one.ok());
  CHECK(one->segments[0].worst_bones.size() == 1);
  CHECK(one->overall.score == parsed->overall.score);

  // The report on the same takes shows the same overall score.
  const std::string html = f.dir.file("report.html");
  const Run report =
      Ctl(f.dir, "report --expert " + f.expert + " --player " + player + " -o " + html);
  INFO(report.err);
  REQUIRE(report.exit_code == 0);
  char card[64];
  std::snprintf(card, sizeof card, "<div>Score</div><div class=\"score\">%.0f</div>",
                expected->overall.score);
  CHECK_THAT(Slurp(html), Catch::Contains(card));
}

TEST_CASE("feedback prints a table, and a take against itself scores 100") {
  Folder f;
  const Run r = Ctl(f.dir, "feedback --expert " + f.expert + " --player " + f.expert);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::StartsWith("Overall score 100.0"));
  CHECK_THAT(r.out, Catch::Contains("worst body segments"));
}

TEST_CASE("synth is deterministic for a seed and follows its tempo") {
  Folder f;
  const std::string a = f.dir.file("a.take"), b = f.dir.file("b.take"), c = f.dir.file("c.take");
  const std::string opts = " --noise 0.5 --tremor 1 --drift 20 --segment-tempo 2:1.5,3:0.8";
  REQUIRE(Ctl(f.dir, "synth --expert " + f.expert + " -o " + a + opts + " --seed 3").exit_code ==
          0);
  REQUIRE(Ctl(f.dir, "synth --expert " + f.expert + " -o " + b + opts + " --seed 3").exit_code ==
          0);
  REQUIRE(Ctl(f.dir, "synth --expert " + f.expert + " -o " + c + opts + " --seed 4").exit_code ==
          0);
  CHECK(Slurp(a) == Slurp(b));
  CHECK(Slurp(a) != Slurp(c));

  const Run fb = Ctl(f.dir, "feedback --expert " + f.expert + " --player " + a + " --json");
  REQUIRE(fb.exit_code == 0);
  auto parsed = emotion::FeedbackFromJson(fb.out);
  REQUIRE(parsed.ok());
  CHECK(parsed->segments[1].timing.tempo_ratio == Approx(1.5).margin(0.01));
  CHECK(parsed->segments[2].timing.tempo_ratio == Approx(0.8).margin(0.01));
  CHECK(parsed->segments[3].timing.tempo_ratio == Approx(1.0).margin(0.01));
}

TEST_CASE(
    "synth --fault pelvis:5 reads as 5 degrees of lean in the forward bends, past 90 degrees of "
    "tilt") {
  // The pelvis turned 5 degrees about the world's forward axis into and through the forward bends
  // (milestones 3 and 10, pelvis tilt 92): once read as "leaning 20 degrees" (docs/coach.md,
  // "Words").
  Folder f;
  const std::string player = f.dir.file("player.take");
  REQUIRE(Ctl(f.dir, "synth --expert " + f.expert + " -o " + player + " --fault pelvis:5:3,4,10,11")
              .exit_code == 0);
  const Run fb = Ctl(f.dir, "feedback --expert " + f.expert + " --player " + player + " --json");
  REQUIRE(fb.exit_code == 0);
  auto parsed = emotion::FeedbackFromJson(fb.out);
  REQUIRE(parsed.ok());
  for (const emotion::SegmentFeedback& s : parsed->segments) {
    CAPTURE(s.index);
    for (const emotion::JointDeviation& d : s.deviations) {
      CHECK(d.segment == emotion::Segment::kPelvis);
      CHECK(d.angle == 1);  // the lean, never the tilt
      CHECK(std::abs(d.degrees) == Approx(5).margin(1));
    }
    if (s.index == 3 || s.index == 10) CHECK(s.deviations.size() == 1);
  }
}

TEST_CASE("feedback and synth usage errors exit 2 with the usage") {
  Folder f;
  const std::string e = " --expert " + f.expert;
  for (const std::string& args :
       {"feedback" + e, "feedback --player " + f.expert,
        "feedback" + e + " --player x --colour red", "feedback" + e + " --player x --band 2",
        "feedback" + e + " --player x extra", "synth" + e, std::string("synth -o x.take"),
        "synth" + e + " -o x --fault elbow:10", "synth" + e + " -o x --fault forearm_l",
        "synth" + e + " -o x --fault forearm_l:500", "synth" + e + " -o x --fault forearm_l:5:0",
        "synth" + e + " -o x --tempo fast", "synth" + e + " -o x --segment-tempo 3",
        "synth" + e + " -o x --seed -1", "synth" + e + " -o x --noise nan"}) {
    CAPTURE(args);
    const Run r = Ctl(f.dir, args);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Catch::StartsWith("emotionctl: "));
    CHECK_THAT(r.err, Catch::Contains("usage:"));
  }
}

TEST_CASE("feedback and synth failures name the file and exit 1") {
  Folder f;
  const std::string missing = f.dir.file("missing.take");
  Run r = Ctl(f.dir, "feedback --expert " + missing + " --player " + f.expert);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.err, Catch::StartsWith("emotionctl: " + missing + ": "));

  // A player take whose milestones 4 and 5 are swapped.
  emotion::Take swapped = SunExpert();
  auto markers = emotion::MilestoneFrames(swapped);
  REQUIRE(markers.ok());
  std::swap(swapped.frames[(*markers)[3]].milestone, swapped.frames[(*markers)[4]].milestone);
  const std::string bad = f.dir.file("swapped.take");
  REQUIRE(emotion::WriteTakeFile(bad, swapped).ok());
  r = Ctl(f.dir, "feedback --expert " + f.expert + " --player " + bad);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.err, Catch::StartsWith("emotionctl: " + bad + ": player take: milestone 5"));

  emotion::Take other = SunExpert();
  other.info.routine = "moon-salutation";
  const std::string moon = f.dir.file("moon.take");
  REQUIRE(emotion::WriteTakeFile(moon, other).ok());
  r = Ctl(f.dir, "feedback --expert " + f.expert + " --player " + moon);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.err, Catch::Contains("routine 'moon-salutation'"));

  r = Ctl(f.dir,
          "synth --expert " + f.expert + " -o " + f.dir.file("x.take") + " --fault shank_r:10:13");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.err, Catch::StartsWith("emotionctl: " + f.expert + ": has 12 routine segments"));

  r = Ctl(f.dir, "synth --expert " + missing + " -o " + f.dir.file("x.take"));
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.err, Catch::StartsWith("emotionctl: " + missing + ": "));
}

// End to end: the demo's live session, run by deploy/demo.sh exactly as `make demo` runs it, in a
// temporary folder, accelerated, with screenshots instead of a window.
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "emotion/feedback_json.h"
#include "emotion/take_file.h"
#include "png_reader.h"
#include "shell.h"
#include "temp_dir.h"

using namespace emotion;

namespace {

using Run = emotion::testing::ShellRun;

Run Shell(const std::string& cmd) { return emotion::testing::RunShell(cmd + " 2>&1"); }

std::string Slurp(const std::filesystem::path& path) {
  return emotion::testing::ReadFileText(path.string());
}

bool Named(const SegmentFeedback& s, Segment bone) {
  for (Segment b : s.worst_bones) {
    if (b == bone) return true;
  }
  return false;
}

}  // namespace

TEST_CASE("make demo's live session: milestones, feedback, the fault, access, report") {
  emotion::testing::TempDir dir;
  const std::string demo_dir = dir.file("demo");
  const Run demo =
      Shell("DEMO_DIR=" + demo_dir +
            " DEMO_SPEED=10 DEMO_CLIENT=screenshots DEMO_WEB=127.0.0.1:0 DEMO_WAIT=0 " +
            "bash " EMOTION_SOURCE_DIR "/deploy/demo.sh " EMOTION_BUILD_DIR);
  INFO(demo.out);
  REQUIRE(demo.exit_code == 0);

  // The demo coaches sun-salutation-a, a real person's recording: eleven milestones completed, in
  // order, marked in the stored player take, which is 100 Hz in sensor time however fast the demo
  // ran (the simulator's own clock, not the wall's).
  auto player = ReadTakeFile(demo_dir + "/player.take");
  REQUIRE(player.ok());
  CHECK(player->info.routine == "sun-salutation-a");
  auto at = MilestoneFrames(*player);
  REQUIRE(at.ok());
  CHECK(at->size() == 11);
  CHECK(player->info.rate_hz == 100);
  const double rate = static_cast<double>(player->frames.size() - 1) / player->DurationS();
  CHECK(rate == Catch::Detail::Approx(100).epsilon(0.005));
  for (std::size_t f = 1; f < player->frames.size(); ++f) {
    REQUIRE(player->frames[f].time_s - player->frames[f - 1].time_s ==
            Catch::Detail::Approx(0.01).margin(1e-9));
  }

  // The feedback, as the therapist retrieved it, finds the fault: the left arm held low in the
  // poses with the arms overhead (milestones 1, raised arms, and 10, the chair). A part runs from
  // one milestone to the next, and the player holds pose k after completing it, so the fault shows
  // in parts 1-2 and 10-11. The simulated player follows the recorded expert's own movement, so
  // everywhere else its pose is within a few degrees.
  auto fb = FeedbackFromJson(Slurp(demo_dir + "/feedback.json"));
  REQUIRE(fb.ok());
  REQUIRE(fb->segments.size() == 11);
  auto arm_off = [&](std::size_t k) {
    return fb->segments[k - 1].bones[Index(Segment::kUpperArmL)].error_deg;
  };
  CHECK(std::max(arm_off(1), arm_off(2)) > 4.0);
  CHECK(std::max(arm_off(10), arm_off(11)) > 4.0);
  CHECK(
      (Named(fb->segments[0], Segment::kUpperArmL) || Named(fb->segments[0], Segment::kForearmL)));
  for (std::size_t k : {3u, 4u, 5u, 6u, 7u, 8u}) CHECK(arm_off(k) < 2.5);
  // The worst segment overall is one the fault is in, or one whose timing the player's reaction
  // stretched, not one the sensors' noise made up; nothing moved jerkily: the player has no
  // smoothness fault, and every pose was held well.
  for (const SegmentFeedback& s : fb->segments) {
    CAPTURE(s.index);
    CHECK(s.smoothness.score >= 90);
    CHECK(s.pose.score >= 95);
    CHECK_FALSE(s.skipped);
    // The fault in the report's words, in the parts into raised arms and the chair only.
    bool arm_low = false;
    for (const JointDeviation& d : s.deviations) {
      if (d.segment == Segment::kUpperArmL && d.angle == 0 && d.degrees <= -10) arm_low = true;
    }
    CHECK(arm_low == (s.index == 1 || s.index == 10));
  }
  REQUIRE_FALSE(fb->segments[0].deviations.empty());
  CHECK(DeviationText(fb->segments[0].deviations[0]) == "left arm 12 degrees low");

  // The therapist's report and the client's screenshots were written.
  const std::string report = Slurp(demo_dir + "/report.html");
  CHECK_THAT(report, Catch::Contains("id=\"scores-chart\""));
  CHECK_THAT(report, Catch::Contains("demo-player"));
  CHECK_THAT(report, Catch::Contains("left arm 12 degrees low"));
  CHECK_THAT(demo.out, Catch::Contains("left arm 12 degrees low"));
  // The portal ran beside the server and said where (the demo stops it on the way out).
  CHECK_THAT(demo.out, Catch::Contains("The therapist's portal: http://127.0.0.1:"));
  for (const char* mode : {"live", "results"}) {
    std::string error;
    const auto img = emotion::testing::ReadPng(demo_dir + "/client-" + mode + ".png", &error);
    INFO(error);
    CHECK(img.width > 0);
  }

  // Another player may not read the session's feedback; the therapist may. The demo stopped its
  // server on the way out: start it again on the same database.
  const std::string ctl = EMOTIONCTL_PATH;
  const std::string db = demo_dir + "/emotion.db";
  const std::string port_file = dir.file("port");
  const std::string start_server = std::string(EMOTION_BUILD_DIR) +
                                   "/server/emotion-server --listen 127.0.0.1:0 --db " + db +
                                   " --port-file " + port_file + " > " + dir.file("server.log") +
                                   " 2>&1 & echo $! > " + dir.file("pid");
  const Run started = Shell("(" + start_server + ")");
  REQUIRE(started.exit_code == 0);
  for (int i = 0; i < 300 && Slurp(port_file).empty(); ++i) Shell("sleep 0.1");
  const std::string port = Slurp(port_file);
  REQUIRE_FALSE(port.empty());
  const std::string addr = "127.0.0.1:" + port.substr(0, port.find('\n'));
  const std::string secrets = demo_dir + "/secrets";
  auto as = [&](const std::string& who, const std::string& args) {
    return Shell(ctl + " --server " + addr + " --token-file " + secrets + "/" + who + ".token " +
                 args);
  };
  std::ofstream(dir.file("other.pw")) << "another-password-1\n";
  REQUIRE(
      as("admin", "login --user demo-admin --password-file " + secrets + "/admin.pw").exit_code ==
      0);
  REQUIRE(as("admin",
             "account create other-player --role player --password-file " + dir.file("other.pw"))
              .exit_code == 0);
  REQUIRE(
      as("other", "login --user other-player --password-file " + dir.file("other.pw")).exit_code ==
      0);
  REQUIRE(
      as("therapist", "login --user demo-therapist --password-file " + secrets + "/therapist.pw")
          .exit_code == 0);
  const Run sessions = as("therapist", "sessions demo-player");
  REQUIRE(sessions.exit_code == 0);
  const Run mine = as("therapist", "session show 1 --json");
  CHECK(mine.exit_code == 0);
  CHECK_THAT(mine.out, Catch::Contains("\"worst_segment\""));
  const Run theirs = as("other", "session show 1 --json");
  CHECK(theirs.exit_code != 0);
  CHECK_THAT(theirs.out, Catch::Contains("there is no session 1 that you may see"));
  Shell("kill $(cat " + dir.file("pid") + ")");
}

TEST_CASE(
    "emotion-agent: a log-in file that does not read means recording only, unless it was named") {
  emotion::testing::TempDir dir;
  std::filesystem::create_directories(dir.file("config/emotion"));
  std::ofstream(dir.file("config/emotion/token")) << "only one line\n";
  const std::string agent = std::string(EMOTION_BUILD_DIR) + "/capture-agent/emotion-agent";
  const std::string common = " --source sim --local-listen off --spool " + dir.file("spool.take");
  // The default file: the agent records and says why nothing is uploaded (SIGINT stops it).
  const Run recording = Shell("XDG_CONFIG_HOME=" + dir.file("config") +
                              " timeout --preserve-status -s INT 2 " + agent + common);
  INFO(recording.out);
  CHECK(recording.exit_code == 0);
  CHECK(recording.out.find("recording only") != std::string::npos);
  CHECK(recording.out.find(dir.file("config/emotion/token")) != std::string::npos);
  Result<Take> take = ReadTakeFile(dir.file("spool.take"));
  REQUIRE(take.ok());
  CHECK(take->frames.size() > 50);  // about 1.5 s at 100 Hz
  // Named on the command line: an error that names it, and nothing runs.
  const Run named = Shell("timeout -s INT 5 " + agent + common + " --token-file " +
                          dir.file("config/emotion/token"));
  CHECK(named.exit_code == 1);
  CHECK(named.out.find("--token-file") != std::string::npos);
}

TEST_CASE("the programs' command lines: --help lists the flags, a bad one is refused with code 2") {
  const std::string build = EMOTION_BUILD_DIR;
  struct Program {
    std::string path;
    std::vector<std::string> flags;  // some of what --help must list
    std::string bad_number;          // a flag with a number out of its range
    std::string refused;             // what it says of bad_number
  };
  const std::vector<Program> programs = {
      {build + "/server/emotion-server",
       {"--listen HOST:PORT", "--db PATH|URL", "--db-max-mb N", "--create-admin NAME"},
       "--db-max-mb 0",
       "emotion-server: --db-max-mb needs a whole number from 1 to 16777216, not '0'"},
      {build + "/client/web/emotion-web",
       {"--server HOST:PORT", "--trusted-proxy ADDRESS", "--live-rate-hz N"},
       "--live-rate-hz 500",
       "emotion-web: --live-rate-hz needs a number from 10 to 120, not '500'"},
      {build + "/capture-agent/emotion-agent",
       {"--source SPEC", "--segments LIST", "--batch-ms MS", "SPEC: xsens:"},
       "--source sim --batch-ms 5000",
       "emotion-agent: --batch-ms needs a number from 0 to 1000, not '5000'"},
      {build + "/client/render/emotion-client",
       {"--session ID", "--take FILE", "--size WxH", "--samples N"},
       "--frames 0",
       "emotion-client: --frames needs a whole number from 1 to 100000, not '0'"},
      {build + "/capture-agent/emotion-agent devices",
       {"--watch", "--listen-s S"},
       "--source sim --listen-s 0",
       "emotion-agent devices: --listen-s needs a number from 0.5 to 60, not '0'"},
  };
  for (const Program& p : programs) {
    INFO(p.path);
    const Run help = Shell(p.path + " --help");
    CHECK(help.exit_code == 0);
    for (const std::string& flag : p.flags) CHECK_THAT(help.out, Catch::Contains(flag));
    const Run bad = Shell(p.path + " " + p.bad_number + " 2>&1");
    CHECK(bad.exit_code == 2);
    CHECK_THAT(bad.out, Catch::StartsWith(p.refused));
    const Run stray = Shell(p.path + " --no-such-flag 2>&1");
    CHECK(stray.exit_code == 2);
    CHECK_THAT(stray.out, Catch::Contains("--no-such-flag"));
  }
  // emotionctl's commands parse their flags with the same parser: a typo in a remote command's
  // flag is refused before anything is sent, a bad number is worded the same way.
  const std::string ctl = EMOTIONCTL_PATH;
  const Run typo = Shell(ctl + " sessions pat --jsno");
  CHECK(typo.exit_code == 2);
  CHECK_THAT(typo.out, Catch::StartsWith("emotionctl: sessions: unrecognised option '--jsno'"));
  const Run band = Shell(ctl + " feedback --expert e.take --player p.take --band 2");
  CHECK(band.exit_code == 2);
  CHECK_THAT(band.out,
             Catch::StartsWith("emotionctl: feedback: --band needs a number from 0 to 1, not '2'"));
  const Run twice = Shell(ctl + " report --expert a --expert b --player p -o r.html");
  CHECK(twice.exit_code == 2);
  CHECK_THAT(twice.out, Catch::Contains("--expert"));
  // What no single flag says, said without the usage.
  const Run pelvis =
      Shell(build + "/capture-agent/emotion-agent --source sim --segments thigh_l 2>&1");
  CHECK(pelvis.exit_code == 2);
  CHECK(pelvis.out ==
        "emotion-agent: --segments must include the pelvis: every other segment is measured from "
        "it\n");
  const Run tls = Shell(build + "/client/web/emotion-web --tls-cert c.pem 2>&1");
  CHECK(tls.exit_code == 2);
  CHECK(tls.out == "emotion-web: --tls-cert and --tls-key go together\n");
}

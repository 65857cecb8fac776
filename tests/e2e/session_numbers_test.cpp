// End to end, one truth for a session: a live session on the emotion-server program (port 0, a
// fresh SQLite file) with the capture agent's simulated player, in which the expert waits at
// every gate, one pose does not come (hints, the tolerance widened, then skipped) and one comes
// only after the tolerance was widened. Its feedback is then read everywhere a user sees it:
// emotionctl rating the take `session export` downloaded, the client's results (from the server,
// and from the downloaded take on disk, as the demo's screenshots are made) and the therapist's
// report. Every one shows the numbers the server stored.
#include <catch2/catch.hpp>
#include <cstdio>
#include <fstream>
#include <string>

#include "capture-agent/sources/sim/sim_source.h"
#include "emotion/client/report.h"
#include "emotion/client/report_source.h"
#include "emotion/feedback_json.h"
#include "emotion/joint_angles.h"
#include "emotion/routine.h"
#include "emotion/take_file.h"
#include "emotion/v1/history.grpc.pb.h"
#include "fresh_server.h"
#include "model/offline.h"
#include "remote/watch_session.h"
#include "server_fixture.h"
#include "shell.h"

namespace emotion::agent {
namespace {

namespace v1 = emotion::v1;
using namespace testing;
using emotion::testing::RunShell;
using emotion::testing::ShellRun;

constexpr std::uint32_t kSkipped = 3;   // the forward bend: the left forearm 90 degrees off
constexpr std::uint32_t kWidened = 11;  // raised arms again: the left arm 18 degrees low

// A number with the digits the stored feedback's JSON gives it (scores two decimals, waits
// three): a value read back from that JSON prints as it was written, so a value computed anew
// and one read back compare at exactly those digits.
std::string Printed(double v, int decimals = 2) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string Trimmed(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

// The feedback the client's Results screen shows for `source`.
Feedback ResultsFeedback(render::ViewSource& source) {
  const render::ViewState v = source.View(render::Mode::kResults, 0, nullptr);
  INFO(v.results.feedback_error);
  REQUIRE(v.results.feedback);
  return *v.results.feedback;
}

// The overall scores and every part's scores of `shown` equal the server's, as printed.
void CheckSameScores(const Feedback& shown, const Feedback& stored) {
  CHECK(Printed(shown.overall.score) == Printed(stored.overall.score));
  CHECK(Printed(shown.overall.pose_score) == Printed(stored.overall.pose_score));
  CHECK(Printed(shown.overall.timing_score) == Printed(stored.overall.timing_score));
  CHECK(Printed(shown.overall.smoothness_score) == Printed(stored.overall.smoothness_score));
  CHECK(shown.worst_segment == stored.worst_segment);
  REQUIRE(shown.segments.size() == stored.segments.size());
  for (std::size_t k = 0; k < stored.segments.size(); ++k) {
    CAPTURE(k + 1);
    const SegmentFeedback& a = shown.segments[k];
    const SegmentFeedback& b = stored.segments[k];
    CHECK(Printed(a.score) == Printed(b.score));
    CHECK(Printed(a.pose.score) == Printed(b.pose.score));
    CHECK(Printed(a.timing.score) == Printed(b.timing.score));
    CHECK(Printed(a.smoothness.score) == Printed(b.smoothness.score));
    CHECK(Printed(a.timing.wait_s, 3) == Printed(b.timing.wait_s, 3));
    CHECK(a.skipped == b.skipped);
  }
}

TEST_CASE(
    "a live session's feedback is the same in emotionctl, the client's results and the report",
    "[e2e]") {
  FreshServer fresh;
  const Player player = MakePlayerWithSession(fresh.address());
  const Routine sun = *BuiltinRoutine("sun-salutation");

  SimOptions sim;
  sim.noise_deg = 0.3;
  sim.reaction_s = 0.4;  // the expert waits at every gate: the player's reaction, then the hold
  sim.speed = 10;        // the routine's two minutes or so of sensor time in about thirteen seconds
  JointFault out_of_reach;
  out_of_reach.segment = Segment::kForearmL;
  out_of_reach.degrees = 90;
  out_of_reach.in_segments = {kSkipped};
  const auto elevation = JointAngleFromName("shoulder_l.elevation");
  REQUIRE(elevation);
  JointFault low_arm;
  low_arm.segment = elevation->first;
  low_arm.joint_angle = elevation->second;
  low_arm.degrees = -18;
  low_arm.in_segments = {kWidened};
  sim.faults = {out_of_reach, low_arm};
  std::mutex mu;
  std::vector<std::string> notices;
  auto agent =
      MakeAgent(fresh.dir.file("spool.take"), fresh.address(), player.token, &notices, &mu, sim);
  REQUIRE(agent->Start().ok());
  REQUIRE(Eventually([&] { return SessionFinished(fresh.address(), player); },
                     std::chrono::seconds(240)));
  agent->Stop();

  // emotionctl as the player: the server's feedback, the exported take, the built-in expert take,
  // and the take rated as `emotionctl feedback` rates it.
  const std::string token_file = fresh.dir.file("token");
  std::ofstream(token_file) << fresh.address() << "\n" << player.token << "\n";
  const std::string ctl =
      std::string(EMOTIONCTL_PATH) + " --server " + fresh.address() + " --token-file " + token_file;
  const std::string id = std::to_string(player.session_id);
  const std::string take_path = fresh.dir.file("player.take");
  const std::string expert_path = fresh.dir.file("expert.take");
  const ShellRun stored_json = RunShell(ctl + " session show " + id + " --json");
  REQUIRE(stored_json.exit_code == 0);
  const ShellRun shown = RunShell(ctl + " session show " + id);
  REQUIRE(shown.exit_code == 0);
  REQUIRE(RunShell(ctl + " session export " + id + " --format take -o " + take_path).exit_code ==
          0);
  REQUIRE(
      RunShell(std::string(EMOTIONCTL_PATH) + " routine export sun-salutation -o " + expert_path)
          .exit_code == 0);
  const ShellRun rated_json = RunShell(std::string(EMOTIONCTL_PATH) + " feedback --expert " +
                                       expert_path + " --player " + take_path + " --json");
  REQUIRE(rated_json.exit_code == 0);
  const ShellRun rated = RunShell(std::string(EMOTIONCTL_PATH) + " feedback --expert " +
                                  expert_path + " --player " + take_path);
  REQUIRE(rated.exit_code == 0);

  auto stored = FeedbackFromJson(stored_json.out);
  REQUIRE(stored.ok());
  REQUIRE(stored->segments.size() == sun.milestones.size());
  // The session went as planned: a skip, a widened tolerance, a wait at every gate.
  CHECK(stored->segments[kSkipped - 1].skipped);
  CHECK(stored->segments[kSkipped - 1].gate_tolerance_deg ==
        sun.milestones[kSkipped - 1].gate.widen_max_deg);
  CHECK(stored->segments[kWidened - 1].gate_tolerance_deg >
        sun.milestones[kWidened - 1].gate.tolerance_deg);
  CHECK_FALSE(stored->segments[kWidened - 1].skipped);
  for (const SegmentFeedback& s : stored->segments) CHECK(s.timing.wait_s >= 1.0);

  // The downloaded take records what the gate did.
  auto take = ReadTakeFile(take_path);
  REQUIRE(take.ok());
  REQUIRE(take->info.gate.size() == sun.milestones.size());
  CHECK(take->info.skipped_milestones == std::vector<std::uint32_t>{kSkipped});
  for (const GateRecord& r : take->info.gate) {
    CAPTURE(r.milestone);
    CHECK(r.skipped == (r.milestone == kSkipped));
    CHECK(r.required_hold_s == sun.milestones[r.milestone - 1].gate.hold_s);
    CHECK(Printed(r.waited_s, 3) == Printed(stored->segments[r.milestone - 1].timing.wait_s, 3));
    CHECK(r.tolerance_deg == stored->segments[r.milestone - 1].gate_tolerance_deg);
  }

  // emotionctl's numbers are the server's: the same JSON, the same table as `session show`.
  auto ctl_feedback = FeedbackFromJson(rated_json.out);
  REQUIRE(ctl_feedback.ok());
  CheckSameScores(*ctl_feedback, *stored);
  CHECK(Trimmed(rated_json.out) == Trimmed(stored_json.out));
  CHECK_THAT(shown.out, Catch::EndsWith(rated.out));

  // The client's results for the session on the server: the stored feedback.
  {
    render::RemoteOptions o;
    o.token_file = token_file;
    o.history = true;
    o.session = player.session_id;
    auto history = render::OpenWatchSession(o);
    INFO(history.status().message());
    REQUIRE(history.ok());
    const Feedback results = ResultsFeedback(**history);
    CheckSameScores(results, *stored);
    CHECK(FeedbackToJson(results) == FeedbackToJson(*stored));
  }
  // The client's results for the downloaded take on disk, with the exported expert take and, as
  // the demo's screenshots are made (`emotion-client --take player.take`), with the routine's own:
  // rated with the take's gate records, the same numbers.
  for (const std::string& expert : {expert_path, std::string()}) {
    CAPTURE(expert);
    auto offline = render::OfflineSession::Open(take_path, expert, "");
    INFO(offline.status().message());
    REQUIRE(offline.ok());
    const Feedback results = ResultsFeedback(**offline);
    CheckSameScores(results, *stored);
    CHECK(Trimmed(FeedbackToJson(results)) == Trimmed(stored_json.out));
    CHECK_THAT(shown.out, Catch::EndsWith(FeedbackTable(results)));
  }
  // The therapist's report (the portal's session page and `session report`): the stored feedback.
  {
    client::ReportInput in;
    client::ReportError error;
    REQUIRE(
        client::FetchReport(Channel(fresh.address()), player.token, player.session_id, in, error));
    CheckSameScores(in.feedback, *stored);
    CHECK(in.player.info.gate == take->info.gate);
    char card[64];
    std::snprintf(card, sizeof card, "<div>Score</div><div class=\"score\">%.0f</div>",
                  stored->overall.score);
    CHECK_THAT(client::RenderReportBody(in), Catch::Contains(card));
  }
}

}  // namespace
}  // namespace emotion::agent

// What the modes show, from takes: timeline look-ups, the offline session in each mode, the
// sentences naming the worst segments, the scene frame.
#include <algorithm>
#include <catch2/catch.hpp>

#include "emotion/feedback_json.h"
#include "emotion/feedback_options.h"
#include "emotion/routine.h"
#include "model/offline.h"
#include "model/timeline.h"
#include "model/view.h"
#include "scene/palette.h"

using namespace emotion;
using namespace emotion::render;

namespace {

Take TwoFrameTake() {
  Take t;
  Frame a, b;
  a.time_s = 1.0;
  b.time_s = 3.0;
  b.pose[Index(Segment::kChest)] = RotYDeg(40);
  t.frames = {a, b};
  return t;
}

// The expert's take with the left forearm turned `deg` degrees about its parent's X axis in
// every frame: a player who keeps that forearm wrong.
Take WithForearmFault(const Take& expert, double deg) {
  Take p = expert;
  p.info.player = "test";
  for (Frame& f : p.frames) {
    // About the elbow's hinge, at right angles to the forearm: a swing, which counts whole (a
    // turn about the forearm's own axis would count half, docs/coach.md "Swing and twist").
    f.pose[Index(Segment::kForearmL)] = RotZDeg(deg) * f.pose[Index(Segment::kForearmL)];
  }
  return p;
}

// A player who stands in `pose` for `seconds` at 100 Hz and never moves.
Take StandingStill(const Pose& pose, double seconds) {
  Take p;
  p.info.player = "test";
  for (int i = 0; i * 0.01 <= seconds; ++i) {
    Frame f;
    f.time_s = i * 0.01;
    f.pose = pose;
    p.frames.push_back(f);
  }
  return p;
}

std::size_t CountText(const std::vector<Prompt>& prompts, const std::string& text) {
  return static_cast<std::size_t>(std::count_if(prompts.begin(), prompts.end(),
                                                [&](const Prompt& p) { return p.text == text; }));
}

std::unique_ptr<OfflineSession> SunSalutation(std::optional<Take> player) {
  Result<Routine> routine = BuiltinRoutine("sun-salutation");
  REQUIRE(routine.ok());
  Take expert = MakeExpertTake(*routine);
  if (player && player->frames.empty()) player = expert;
  Result<std::unique_ptr<OfflineSession>> s =
      OfflineSession::FromTakes(*routine, expert, std::move(player), "test");
  REQUIRE(s.ok());
  return std::move(s).value();
}

}  // namespace

TEST_CASE("PoseAt slerps between frames and clamps at the ends", "[timeline]") {
  const Take t = TwoFrameTake();
  CHECK(GeodesicAngleDeg(PoseAt(t, 0.0)[Index(Segment::kChest)], Identity()) ==
        Approx(0).margin(1e-9));
  CHECK(GeodesicAngleDeg(PoseAt(t, 2.0)[Index(Segment::kChest)], Identity()) ==
        Approx(20).margin(1e-6));
  CHECK(GeodesicAngleDeg(PoseAt(t, 9.0)[Index(Segment::kChest)], Identity()) ==
        Approx(40).margin(1e-6));
}

TEST_CASE("routine progress maps milestones to k / N and back", "[timeline]") {
  const std::vector<double> marks = {2.0, 5.0, 6.0, 10.0};
  CHECK(ProgressAt(marks, 0.0, 0.0) == Approx(0.0));
  CHECK(ProgressAt(marks, 0.0, 2.0) == Approx(0.25));
  CHECK(ProgressAt(marks, 0.0, 5.5) == Approx(0.625));
  CHECK(ProgressAt(marks, 0.0, 12.0) == Approx(1.0));
  for (double t : {0.3, 1.9, 4.0, 5.9, 7.5, 10.0})
    CHECK(TimeAtProgress(marks, 0.0, ProgressAt(marks, 0.0, t)) == Approx(t));
}

TEST_CASE("worst segments are named in words with their degrees, worst first", "[view]") {
  std::array<SegmentError, kSegmentCount> e{};
  e[Index(Segment::kForearmL)] = {23.4, true, false};
  e[Index(Segment::kThighR)] = {41.0, true, false};
  e[Index(Segment::kChest)] = {60.0, false, true};  // not weighed: never named
  e[Index(Segment::kShankL)] = {12.0, true, true};
  const std::vector<std::string> w = WorstSegmentSentences(e, 3);
  REQUIRE(w.size() == 2);
  CHECK(w[0] == "right thigh 41 degrees off");
  CHECK(w[1] == "left forearm 23 degrees off");
  CHECK(WorstSegmentSentences(e, 1).size() == 1);
}

TEST_CASE("expert playback names the milestone and speaks it as the expert sets off toward it",
          "[offline]") {
  auto s = SunSalutation(std::nullopt);
  const std::vector<Milestone>& ms = s->routine().milestones;
  const std::vector<double> marks = MilestoneTimes(s->expert());
  REQUIRE(marks.size() == ms.size());
  std::vector<Prompt> prompts;
  // On the way into milestone 2: its description has been heard, the arrival is still to come.
  const double moving = marks[1] - 0.5 * ms[1].move_s;
  ViewState v = s->View(Mode::kExpert, moving, &prompts);
  CHECK(v.milestone == 2);
  CHECK(v.milestone_title == ms[1].title);
  CHECK(v.expert);
  CHECK_FALSE(v.player);
  REQUIRE(prompts.size() == 2);
  CHECK(prompts[0].text == ReachedPrompt(ms[0]));
  CHECK(prompts[1].text == ReachedPrompt(ms[1]));
  prompts.clear();
  s->View(Mode::kExpert, moving + 0.1, &prompts);
  CHECK(prompts.empty());  // nothing new

  // Played through in frame-sized steps from the start: every pose once, at the start of the
  // expert's movement toward it (the take's start for the first: the expert stands in the start
  // pose, then moves), the banner naming it from then on.
  auto played = SunSalutation(std::nullopt);
  const double rate = played->expert().info.rate_hz;
  prompts.clear();
  for (double t = 0; t <= played->Duration(Mode::kExpert) + 0.01; t += 1.0 / rate) {
    played->View(Mode::kExpert, t, &prompts);
  }
  REQUIRE(prompts.size() == ms.size());
  CHECK(prompts[0].time_s == played->expert().frames.front().time_s);
  for (std::size_t k = 1; k < ms.size(); ++k) {
    CAPTURE(k + 1);
    CHECK(prompts[k].text == ReachedPrompt(ms[k]));
    // The expert's marker k sits on the first frame of the hold, one frame after the move's
    // last; the cue is on the move's first frame.
    CHECK(prompts[k].time_s == Approx(marks[k] - ms[k].move_s).margin(1.0 / rate + 1e-6));
    CHECK(prompts[k].time_s == Approx(played->ExpertCueTimeS(static_cast<std::uint32_t>(k + 1))));
    CHECK(played->View(Mode::kExpert, prompts[k].time_s - 0.05, nullptr).milestone == k);
    CHECK(played->View(Mode::kExpert, prompts[k].time_s + 0.05, nullptr).milestone == k + 1);
  }
}

TEST_CASE("live offline: a faulty forearm keeps the expert waiting and is shown off", "[offline]") {
  auto expert_only = SunSalutation(std::nullopt);
  auto s = SunSalutation(WithForearmFault(expert_only->expert(), 45));
  const std::vector<double> marks = MilestoneTimes(s->expert());
  std::vector<Prompt> prompts;
  const ViewState v = s->View(Mode::kLive, marks[0] + 1.0, &prompts);
  CHECK(v.waiting);
  CHECK(v.milestone == 1);
  CHECK(v.completed == 0);
  REQUIRE(v.errors);
  const SegmentError& forearm = (*v.errors)[Index(Segment::kForearmL)];
  CHECK(forearm.error_deg == Approx(45).margin(1.0));
  CHECK_FALSE(forearm.within);
  CHECK((*v.errors)[Index(Segment::kThighL)].within);
  REQUIRE_FALSE(v.worst.empty());
  CHECK(v.worst[0] == "left forearm 45 degrees off");
  REQUIRE(prompts.size() == 1);
  CHECK(prompts[0].text == ReachedPrompt(s->routine().milestones[0]));
}

TEST_CASE("live offline: between milestones the colours are the live gate's own comparison",
          "[offline]") {
  // The left forearm turned 15 degrees about an oblique axis: part swing, part turn about the
  // forearm's own axis, which the gate counts at its twist weight (docs/coach.md, "Swing and
  // twist") and a plain geodesic angle would count whole.
  auto expert_only = SunSalutation(std::nullopt);
  Take player = expert_only->expert();
  player.info.player = "test";
  for (Frame& f : player.frames) {
    Quat& forearm = f.pose[Index(Segment::kForearmL)];
    forearm = AxisAngleDeg(glm::normalize(Vec3(1, 1, 1)), 15) * forearm;
  }
  auto s = SunSalutation(player);
  const std::vector<double> marks = MilestoneTimes(s->expert());
  const Milestone& first = s->routine().milestones[0];
  const ViewState v = s->View(Mode::kLive, marks[0] + first.gate.hold_s + 0.5, nullptr);
  REQUIRE(v.completed == 1);
  REQUIRE_FALSE(v.waiting);
  REQUIRE(v.errors);
  REQUIRE(v.player);
  REQUIRE(v.expert);
  const std::array<double, kSegmentCount> gate = PoseErrorsDeg(*v.player, *v.expert);
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    INFO(SegmentName(kAllSegments[i]));
    CHECK((*v.errors)[i].error_deg == Approx(gate[i]).margin(1e-9));
  }
  CHECK((*v.errors)[Index(Segment::kForearmL)].error_deg < 14.5);
  CHECK((*v.errors)[Index(Segment::kForearmL)].within);
}

TEST_CASE("live offline: a player in the pose completes the milestone and the expert goes on",
          "[offline]") {
  auto s = SunSalutation(Take{});  // an empty take stands for "the expert's take as the player"
  const std::vector<double> marks = MilestoneTimes(s->expert());
  const Milestone& first = s->routine().milestones[0];
  std::vector<Prompt> prompts;
  const ViewState v = s->View(Mode::kLive, marks[0] + first.gate.hold_s + 0.2, &prompts);
  CHECK(v.completed == 1);
  CHECK_FALSE(v.waiting);
  CHECK(v.milestone == 2);
  REQUIRE(prompts.size() == 2);
  CHECK(prompts[0].text == ReachedPrompt(first));
  CHECK(prompts[1].text == CompletedPrompt(first));
  // Going back replays silently; going forward again speaks only what is new.
  prompts.clear();
  s->View(Mode::kLive, 0.5, &prompts);
  CHECK(prompts.empty());
}

TEST_CASE(
    "live offline: a player who cannot get into the pose is told what to change, then goes on",
    "[offline]") {
  auto expert_only = SunSalutation(std::nullopt);
  const Milestone& first = expert_only->routine().milestones[0];
  const GateConfig& gate = first.gate;
  REQUIRE(gate.assist_after_s == 8.0);
  REQUIRE(gate.skip_after_s == 40.0);
  REQUIRE(gate.widen_step_deg > 0);
  // Stays in the start pose, far from prayer pose, for a minute.
  auto s = SunSalutation(StandingStill(expert_only->expert().frames.front().pose, 60));
  const double reached = MilestoneTimes(s->expert())[0];
  std::vector<Prompt> prompts;

  ViewState v = s->View(Mode::kLive, reached + gate.assist_after_s - 0.1, &prompts);
  REQUIRE(prompts.size() == 1);
  CHECK(prompts[0].text == ReachedPrompt(first));
  CHECK(v.waiting);
  CHECK(v.hint.empty());
  CHECK(v.tolerance_deg == gate.tolerance_deg);

  // After assist_after_s of trying: the hint, shown and spoken once, and the tolerance widened.
  v = s->View(Mode::kLive, reached + gate.assist_after_s + 0.5, &prompts);
  REQUIRE(prompts.size() == 2);
  REQUIRE_FALSE(v.hint.empty());
  CHECK(prompts[1].text == AssistPrompt(v.hint));
  CHECK(prompts[1].text.find(v.hint) != std::string::npos);
  CHECK(prompts[1].time_s == Approx(reached + gate.assist_after_s).margin(0.011));
  CHECK(v.tried_s == Approx(gate.assist_after_s + 0.5).margin(0.011));
  CHECK(v.tolerance_deg == Approx(gate.tolerance_deg + gate.widen_step_deg));
  CHECK(v.milestone_tolerance_deg == gate.tolerance_deg);
  CHECK(v.waiting);
  CHECK(v.skipped.empty());

  // At skip_after_s the expert goes on without the pose: a kind word instead of the praise.
  prompts.clear();
  v = s->View(Mode::kLive, reached + gate.skip_after_s + 0.5, &prompts);
  REQUIRE_FALSE(prompts.empty());
  CHECK(prompts.back().text == SkippedPrompt());
  CHECK(prompts.back().time_s == Approx(reached + gate.skip_after_s).margin(0.011));
  CHECK(CountText(prompts, CompletedPrompt(first)) == 0);
  // Hints every assist_after_s in between (at 16, 24 and 32 s of trying).
  std::size_t hints = 0;
  for (const Prompt& p : prompts) hints += p.text.rfind("Try to ", 0) == 0;
  CHECK(hints == 3);
  CHECK(v.completed == 1);
  CHECK(v.skipped == std::vector<std::uint32_t>{1});
  CHECK_FALSE(v.waiting);
  CHECK(v.milestone == 2);
  CHECK(v.hint.empty());
  CHECK(v.tolerance_deg == s->routine().milestones[1].gate.tolerance_deg);
}

TEST_CASE("results score the player's take", "[offline]") {
  auto expert_only = SunSalutation(std::nullopt);
  auto good = SunSalutation(Take{});
  auto poor = SunSalutation(WithForearmFault(expert_only->expert(), 40));
  const ViewState g = good->View(Mode::kResults, 0, nullptr);
  const ViewState p = poor->View(Mode::kResults, 0, nullptr);
  REQUIRE(g.results.feedback);
  REQUIRE(p.results.feedback);
  CHECK(g.results.feedback->overall.pose_score > p.results.feedback->overall.pose_score);
  CHECK(p.results.feedback->segments.size() == poor->routine().milestones.size());
  const auto& curve = p.results.player_curves[Index(Segment::kForearmL)];
  REQUIRE(curve.size() == kCurveSamples);
  CHECK(p.results.expert_curves[Index(Segment::kForearmL)].size() == kCurveSamples);
  const ViewState none = expert_only->View(Mode::kResults, 0, nullptr);
  CHECK_FALSE(none.results.feedback);
  CHECK_FALSE(none.results.feedback_error.empty());
}

TEST_CASE("results of a take with gate records are rated with them, a server's shown as stored",
          "[offline]") {
  Result<Routine> routine = BuiltinRoutine("sun-salutation");
  REQUIRE(routine.ok());
  const Take expert = MakeExpertTake(*routine);
  // A live take: the expert waited 3 s at every gate, which asked for a 1 s hold.
  Take live = WithForearmFault(expert, 10);
  for (std::uint32_t k = 1; k <= routine->milestones.size(); ++k)
    AddGateRecord(live.info, {k, 3.0, 1.0, 15.0, false});
  auto on_disk = OfflineSession::FromTakes(*routine, expert, live, "test");
  REQUIRE(on_disk.ok());
  const ViewState v = (*on_disk)->View(Mode::kResults, 0, nullptr);
  REQUIRE(v.results.feedback);
  auto expected = ComputeFeedback(expert, live, FeedbackOptionsFor(live.info));
  REQUIRE(expected.ok());
  CHECK(FeedbackToJson(*v.results.feedback) == FeedbackToJson(*expected));
  CHECK(v.results.feedback->segments[0].timing.wait_s == 3.0);

  // A session on a server: what it stored, as it is, or why there is none; never computed here.
  Feedback stored = *expected;
  stored.overall.score = 12.5;
  auto from_server =
      OfflineSession::FromTakes(*routine, expert, live, "server", Result<Feedback>(stored));
  REQUIRE(from_server.ok());
  const ViewState s = (*from_server)->View(Mode::kResults, 0, nullptr);
  REQUIRE(s.results.feedback);
  CHECK(s.results.feedback->overall.score == 12.5);
  auto none = OfflineSession::FromTakes(
      *routine, expert, live, "server",
      Result<Feedback>(Status::NotFound("no feedback from the server: not finished")));
  REQUIRE(none.ok());
  const ViewState n = (*none)->View(Mode::kResults, 0, nullptr);
  CHECK_FALSE(n.results.feedback);
  CHECK(n.results.feedback_error == "no feedback from the server: not finished");
}

TEST_CASE("the scene frame colours the player by error and places the guide", "[view]") {
  const BodyDimensions body = BodyDimensions::ForHeight(1.75);
  ViewState v;
  v.player = IdentityPose();
  v.expert = IdentityPose();
  std::array<SegmentError, kSegmentCount> e{};
  e[Index(Segment::kForearmL)] = {50, true, false};
  v.errors = e;
  SceneSettings beside;
  const SceneFrame f = BuildSceneFrame(v, beside, body);
  REQUIRE(f.avatars.size() == 2);
  CHECK(glm::vec3(f.avatars[0].colours[Index(Segment::kForearmL)]) == kOffColour);
  CHECK(glm::vec3(f.avatars[0].colours[Index(Segment::kChest)]) == kWithinColour);
  CHECK(f.avatars[1].placement.root.y == Approx(beside.guide_offset_m));
  CHECK(f.avatars[1].colours[0].a == 1.0f);

  SceneSettings overlay;
  overlay.guide = GuideLayout::kOverlay;
  const SceneFrame o = BuildSceneFrame(v, overlay, body);
  CHECK(o.avatars[1].placement.root.y == Approx(0));
  CHECK(o.avatars[1].colours[0].a < 1.0f);

  SceneSettings off;
  off.guide = GuideLayout::kOff;
  CHECK(BuildSceneFrame(v, off, body).avatars.size() == 1);
}

TEST_CASE("live offline: a player without arm sensors is drawn grey there and passes on the legs",
          "[offline][worn]") {
  auto expert_only = SunSalutation(std::nullopt);
  // The forearm 45 degrees off, but not worn: the gate does not see it.
  Take knee = WithForearmFault(expert_only->expert(), 45);
  knee.info.worn = *ParseSegmentSet("pelvis,thigh_l,shank_l,thigh_r,shank_r");
  for (Frame& f : knee.frames) KeepWorn(knee.info.worn, f.pose);
  auto s = SunSalutation(knee);
  const std::vector<double> marks = MilestoneTimes(s->expert());
  const Milestone& first = s->routine().milestones[0];
  const ViewState v = s->View(Mode::kLive, marks[0] + first.gate.hold_s + 0.2, nullptr);
  CHECK(v.completed == 1);
  CHECK(v.player_worn == knee.info.worn);
  const SceneFrame f = BuildSceneFrame(v, SceneSettings{}, BodyDimensions::ForHeight(1.75));
  REQUIRE_FALSE(f.avatars.empty());
  CHECK(glm::vec3(f.avatars[0].colours[Index(Segment::kForearmL)]) == kUnwornColour);
  CHECK(glm::vec3(f.avatars[0].colours[Index(Segment::kChest)]) == kUnwornColour);
  CHECK(glm::vec3(f.avatars[0].colours[Index(Segment::kThighL)]) != kUnwornColour);
}

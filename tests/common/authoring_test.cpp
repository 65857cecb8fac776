// A routine from a recording (docs/routine-format.md, "A routine from a recording"): holds found
// in made takes and in a real person's sun salutation (CMU subject 144; cmu_rounds.h), matched to
// a routine's milestones, and the routine file written for them.
#include "emotion/authoring.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <optional>

#include "cmu_rounds.h"
#include "emotion/gate.h"
#include "emotion/playback.h"
#include "emotion/routine.h"
#include "emotion/routine_text.h"
#include "live_player.h"

using namespace emotion;
using namespace emotion::testing;

namespace {

const Routine& Builtin(const char* id) {
  static std::map<std::string, Routine> routines;
  auto it = routines.find(id);
  if (it == routines.end()) {
    auto r = BuiltinRoutine(id);
    REQUIRE(r.ok());
    it = routines.emplace(id, std::move(*r)).first;
  }
  return it->second;
}

// What `emotionctl routine author` uses for a flowing sequence (docs/routine-format.md): every
// moment the body is slower than 40 deg/s is a candidate, however short.
StillnessOptions Flow() {
  StillnessOptions o;
  o.still_deg_per_s = 40;
  o.min_hold_s = 0;
  return o;
}

double MaxSegmentAngleDeg(const Pose& a, const Pose& b) {
  const Pose ga = ToGlobal(a), gb = ToGlobal(b);
  double worst = 0;
  for (Segment s : kAllSegments)
    worst = std::max(worst, GeodesicAngleDeg(ga[Index(s)], gb[Index(s)]));
  return worst;
}

void CheckSameRoutine(const Routine& got, const Routine& want, double pose_deg) {
  CHECK(got.id == want.id);
  CHECK(got.title == want.title);
  CHECK(got.rate_hz == Approx(want.rate_hz));
  CHECK(got.start_hold_s == Approx(want.start_hold_s).margin(5e-4));
  CHECK(MaxSegmentAngleDeg(got.start_pose, want.start_pose) < pose_deg);
  REQUIRE(got.milestones.size() == want.milestones.size());
  for (std::size_t k = 0; k < want.milestones.size(); ++k) {
    const Milestone& g = got.milestones[k];
    const Milestone& w = want.milestones[k];
    CAPTURE(w.id);
    CHECK(g.number == w.number);
    CHECK(g.id == w.id);
    CHECK(g.title == w.title);
    CHECK(g.instruction == w.instruction);
    CHECK(g.encouragement == w.encouragement);
    CHECK(g.move_s == Approx(w.move_s).margin(5e-4));
    CHECK(g.hold_s == Approx(w.hold_s).margin(5e-4));
    CHECK(g.gate.tolerance_deg == Approx(w.gate.tolerance_deg).margin(5e-3));
    CHECK(g.gate.hold_s == Approx(w.gate.hold_s).margin(5e-4));
    CHECK(g.gate.assist_after_s == Approx(w.gate.assist_after_s).margin(5e-4));
    CHECK(g.gate.widen_step_deg == Approx(w.gate.widen_step_deg).margin(5e-3));
    CHECK(g.gate.widen_max_deg == Approx(w.gate.widen_max_deg).margin(5e-3));
    CHECK(g.gate.skip_after_s == Approx(w.gate.skip_after_s).margin(5e-4));
    for (Segment s : kAllSegments)
      CHECK(g.gate.weights[Index(s)] == Approx(w.gate.weights[Index(s)]).margin(5e-3));
    CHECK(MaxSegmentAngleDeg(g.pose, w.pose) < pose_deg);
  }
}

// Milestone k's gate fed the expert take as the gated expert plays it: its frames from the
// milestone before (the first frame for k = 1) to k's, then k's pose while the expert waits. The
// time it took after the expert stopped, or nothing when it did not complete unskipped within
// the hint's time (before any widening).
std::optional<double> GateTime(const Take& expert, const Milestone& m) {
  auto at = MilestoneFrames(expert);
  REQUIRE(at.ok());
  const std::size_t to = (*at)[m.number - 1];
  const std::size_t from = m.number == 1 ? 0 : (*at)[m.number - 2];
  MilestoneGate gate(m.number, m.pose, m.gate);
  for (std::size_t f = from; f <= to; ++f) {
    if (gate.Update(expert.frames[f].time_s, expert.frames[f].pose).complete) return 0.0;
  }
  const double stop_s = expert.frames[to].time_s;
  for (double t = 0.01; t < m.gate.assist_after_s; t += 0.01) {
    const GateState st = gate.Update(stop_s + t, expert.frames[to].pose);
    if (st.complete) return st.skipped ? std::nullopt : std::optional<double>(t);
  }
  return std::nullopt;
}

// The authored routine as `routine upload` takes it: its file parsed, its take decoded as the
// expert. Every milestone's gate completes on the expert take with the recording's own poses;
// run from the file's angles too, where the file says the pose within the gate's tolerance, and
// a live player who copies the expert completes every milestone, none skipped.
void CheckUploadable(const AuthoredRoutine& authored) {
  for (const Milestone& m : authored.routine.milestones) {
    CAPTURE(m.number, m.id);
    CHECK(GateTime(authored.expert, m).has_value());
  }
  auto parsed = ParseRoutine(authored.text, authored.routine.id + ".routine");
  REQUIRE(parsed.ok());
  REQUIRE(parsed->milestones.size() == authored.routine.milestones.size());
  for (const Milestone& m : parsed->milestones) {
    bool said = true;
    for (const auto& miss : authored.file_pose_misses)
      said = said && !(miss.milestone == m.number && miss.error_deg > m.gate.tolerance_deg);
    CAPTURE(m.number, m.id);
    if (said) CHECK(GateTime(authored.expert, m).has_value());
  }
  REQUIRE(GatedPlayback::Create(authored.expert, *parsed).ok());
  LivePlayerOptions o;
  o.reaction_s = 0.3;
  o.max_s = 600;
  const LiveRun run = RunLive(authored.expert, *parsed, o);
  REQUIRE(run.finished);
  CHECK(run.take.info.skipped_milestones.empty());
}

// The milestone times of an authored expert take, in the times of the take it was cut from.
std::vector<double> MilestoneTimes(const AuthoredRoutine& authored) {
  std::vector<double> out;
  auto at = MilestoneFrames(authored.expert);
  REQUIRE(at.ok());
  for (std::size_t f : *at) out.push_back(authored.expert.frames[f].time_s + authored.from_s);
  return out;
}

}  // namespace

TEST_CASE("authoring: a routine file written and read back is the same routine", "[authoring]") {
  // Poses made from joint angles come back within the file's 0.1 degree.
  const Routine& sun = Builtin("sun-salutation");
  auto back = ParseRoutine(RoutineToText(sun), "sun-salutation.routine");
  REQUIRE(back.ok());
  CheckSameRoutine(*back, sun, 0.2);

  // A recorded routine's poses the angles cannot say exactly: the file says the nearest pose they
  // can, and writing that again changes it by no more than the rounding.
  const Routine& recorded = Builtin("sun-salutation-a");
  auto once = ParseRoutine(RoutineToText(recorded), "a.routine");
  REQUIRE(once.ok());
  auto twice = ParseRoutine(RoutineToText(*once), "a.routine");
  REQUIRE(twice.ok());
  CheckSameRoutine(*twice, *once, 0.2);

  // Texts that the file cannot hold as they are, and weights and gates that differ per milestone.
  Routine edited = sun;
  edited.title = "Sun #1\nmorning";
  edited.milestones[2].gate.weights[Index(Segment::kForearmL)] = 0;
  edited.milestones[3].gate.tolerance_deg = 22.5;
  edited.milestones[3].gate.skip_after_s = 0;
  edited.milestones[4].instruction.clear();
  auto read = ParseRoutine(RoutineToText(edited), "edited.routine");
  REQUIRE(read.ok());
  edited.title = "Sun  1 morning";
  CheckSameRoutine(*read, edited, 0.2);
}

TEST_CASE("authoring: the holds of a made expert take are its holds", "[authoring]") {
  const Routine& sun = Builtin("sun-salutation");
  const Take expert = MakeExpertTake(sun);
  const std::vector<Hold> holds = FindHolds(expert, StillnessOptions{});
  // The start pose and the twelve milestones, each hold found where the take holds still (less
  // half the speed's window at each end, where the window reaches into the moves).
  REQUIRE(holds.size() == sun.milestones.size() + 1);
  const auto at = MilestoneFrames(expert);
  REQUIRE(at.ok());
  CHECK(holds.front().first == 0);
  for (std::size_t k = 0; k < sun.milestones.size(); ++k) {
    const Hold& h = holds[k + 1];
    const double marker_s = expert.frames[(*at)[k]].time_s;
    const double hold_s = sun.milestones[k].hold_s;
    CAPTURE(sun.milestones[k].id);
    CHECK(h.from_s <= marker_s + 0.1);
    CHECK(h.to_s >= marker_s + hold_s - 0.1 - 1e-9);
    CHECK(h.DurationS() >= hold_s - 0.2 - 1e-9);
    // The milestone frame, the middle of the stillest part, is in the hold.
    CHECK(expert.frames[h.frame].time_s >= marker_s);
    CHECK(expert.frames[h.frame].time_s <= marker_s + hold_s);
    CHECK(h.speed_deg_per_s < 1e-6);
  }

  // Without a routine it is like: the start pose and pose-1..pose-12, the recording's poses.
  AuthoringOptions options;
  options.id = "made";
  auto authored = AuthorRoutine(expert, options);
  REQUIRE(authored.ok());
  CHECK(authored->holds.front().role == HoldUse::Role::kStart);
  REQUIRE(authored->routine.milestones.size() == sun.milestones.size());
  for (std::size_t k = 0; k < sun.milestones.size(); ++k) {
    const Milestone& m = authored->routine.milestones[k];
    CHECK(m.id == "pose-" + std::to_string(k + 1));
    CHECK(MaxSegmentAngleDeg(m.pose, sun.milestones[k].pose) < 1e-9);
    CHECK(m.gate.hold_s ==
          Approx(GateConfig{}.hold_s));  // the take holds longer than the gate asks
  }
  // The routine's times put its milestones where the recording has them.
  auto parsed = ParseRoutine(authored->text, "made.routine");
  REQUIRE(parsed.ok());
  const Take remade = MakeExpertTake(*parsed);
  const auto remade_at = MilestoneFrames(remade);
  REQUIRE(remade_at.ok());
  const std::vector<double> times = MilestoneTimes(*authored);
  for (std::size_t k = 0; k < times.size(); ++k) {
    CHECK(remade.frames[(*remade_at)[k]].time_s + authored->from_s ==
          Approx(times[k]).margin(0.02));
  }
  CHECK(authored->file_pose_error_deg < 0.2);
  CheckUploadable(*authored);

  // Like the routine it was made from: every milestone found, with its words and gate.
  options.like = &sun;
  auto like = AuthorRoutine(expert, options);
  REQUIRE(like.ok());
  CHECK(like->not_found.empty());
  REQUIRE(like->routine.milestones.size() == sun.milestones.size());
  for (std::size_t k = 0; k < sun.milestones.size(); ++k) {
    CHECK(like->routine.milestones[k].id == sun.milestones[k].id);
    CHECK(like->routine.milestones[k].instruction == sun.milestones[k].instruction);
    CHECK(like->routine.milestones[k].gate.tolerance_deg == sun.milestones[k].gate.tolerance_deg);
  }
  for (const HoldUse& use : like->holds) {
    if (use.role == HoldUse::Role::kMilestone) CHECK(use.error_deg < 1e-6);
  }
  CHECK(like->holds.front().role == HoldUse::Role::kStart);
  const std::string report = AuthoringReport(*like, options.stillness, &sun);
  CHECK_THAT(report, Catch::Contains("13 holds found, matched to sun-salutation"));
  CHECK_THAT(report, Catch::Contains("every milestone of sun-salutation found"));
  CheckUploadable(*like);
}

TEST_CASE("authoring: a take that never holds still says so and what to try", "[authoring]") {
  Take take;
  take.info.rate_hz = 100;
  for (int i = 0; i < 500; ++i) {
    Frame f;
    f.time_s = i * 0.01;
    f.pose[Index(Segment::kPelvis)] = RotZDeg(90.0 * f.time_s);  // turning on the spot, 90 deg/s
    take.frames.push_back(f);
  }
  CHECK(FindHolds(take, StillnessOptions{}).empty());
  AuthoringOptions options;
  options.id = "spin";
  auto authored = AuthorRoutine(take, options);
  REQUIRE_FALSE(authored.ok());
  CHECK(authored.status().code() == ErrorCode::kNotFound);
  CHECK_THAT(authored.status().message(), Catch::StartsWith("no holds found"));
  CHECK_THAT(authored.status().message(), Catch::Contains("slowest, 90 deg/s"));
  CHECK_THAT(authored.status().message(), Catch::Contains("--still"));

  // Slower than the threshold it holds, and a routine it is nothing like finds nothing in it.
  StillnessOptions lenient;
  lenient.still_deg_per_s = 120;
  CHECK(FindHolds(take, lenient).size() == 1);
}

TEST_CASE("authoring: segments not worn are left out of the stillness, the match and the gates",
          "[authoring]") {
  const Routine& sun = Builtin("sun-salutation");
  Take take = MakeExpertTake(sun);
  SegmentSet worn = SegmentSet::All();
  worn.Remove(Segment::kForearmL);
  worn.Remove(Segment::kForearmR);
  take.info.worn = worn;
  for (std::size_t i = 0; i < take.frames.size(); ++i) {
    KeepWorn(worn, take.frames[i].pose);
    // What an unworn segment holds is ignored, even if a file sent it moving.
    take.frames[i].pose[Index(Segment::kForearmL)] = RotXDeg(200.0 * take.frames[i].time_s);
  }
  CHECK(FindHolds(take, StillnessOptions{}).size() == sun.milestones.size() + 1);
  AuthoringOptions options;
  options.id = "arms-free";
  options.like = &sun;
  auto authored = AuthorRoutine(take, options);
  REQUIRE(authored.ok());
  CHECK(authored->not_found.empty());
  for (const Milestone& m : authored->routine.milestones) {
    CHECK(m.gate.weights[Index(Segment::kForearmL)] == 0);
    CHECK(m.gate.weights[Index(Segment::kForearmR)] == 0);
    CHECK(m.gate.weights[Index(Segment::kUpperArmL)] ==
          sun.milestones[m.number - 1].gate.weights[Index(Segment::kUpperArmL)]);
  }
  for (const HoldUse& use : authored->holds) {
    if (use.role == HoldUse::Role::kMilestone) CHECK(use.error_deg < 1e-6);
  }
  CHECK_THAT(authored->text, Catch::Contains("weight forearm_l 0"));
  auto parsed = ParseRoutine(authored->text, "arms-free.routine");
  REQUIRE(parsed.ok());
  for (const Milestone& m : parsed->milestones)
    CHECK(m.gate.weights[Index(Segment::kForearmR)] == 0);
}

TEST_CASE("real: at the defaults, the recording's own pauses are its holds", "[authoring][real]") {
  // The flowing salutation pauses for 0.3 s or more only in upward dog (milestone 6) and
  // downward dog (7) of round 1 and in round 2's final prayer; everything else is a turning point.
  const Take& take = CmuRecording();
  const std::vector<Hold> holds = FindHolds(take, StillnessOptions{});
  std::vector<double> want = {kRound1Marks[5], kRound1Marks[6], kRound2Marks[10]};
  REQUIRE(holds.size() == want.size());
  for (std::size_t k = 0; k < want.size(); ++k) {
    CAPTURE(want[k], holds[k].from_s, holds[k].to_s);
    CHECK(holds[k].DurationS() >= 0.3);
    // The hand marks sit anywhere within the pause; the milestone frame within 0.15 s of them.
    CHECK(std::abs(take.frames[holds[k].frame].time_s - want[k]) < 0.15);
  }
}

TEST_CASE("real: in flowing settings every milestone of round 1 is a hold", "[authoring][real]") {
  const Take& round = CmuRound(1);
  AuthoringOptions options;
  options.stillness = Flow();
  options.id = "round-one";
  auto authored = AuthorRoutine(round, options);
  REQUIRE(authored.ok());
  // Each hand mark has a milestone within 0.15 s: the marks were picked by eye at the turning
  // points to 0.05 s, and the stillest part of a turning point lasts 0.1 to 0.3 s.
  const std::vector<double> times = MilestoneTimes(*authored);
  for (double mark : kRound1Marks) {
    const double t = mark - 4.0;  // the round is cut from 4.0 s of the recording
    double nearest = 1e9;
    for (double m : times) nearest = std::min(nearest, std::abs(m - t));
    CAPTURE(mark);
    CHECK(nearest < 0.15);
  }
  // And only three that are not: the body slows below 40 deg/s between poses three times.
  CHECK(times.size() == kRound1Marks.size() + 3);
  CheckUploadable(*authored);
}

TEST_CASE("real: round 2 like sun-salutation-a matches its milestones in order",
          "[authoring][real]") {
  const Routine& like = Builtin("sun-salutation-a");
  const Take& round = CmuRound(2);
  AuthoringOptions options;
  options.stillness = Flow();
  options.id = "round-two";
  options.title = "Round two";
  options.like = &like;
  auto authored = AuthorRoutine(round, options);
  REQUIRE(authored.ok());
  const std::string report = AuthoringReport(*authored, options.stillness, &like);
  CAPTURE(report);
  // Every milestone but downward dog, which round 2 passes through at 93 deg/s (cmu_rounds.h).
  CHECK(authored->not_found == std::vector<std::uint32_t>{7});
  REQUIRE(authored->routine.milestones.size() == kCmuMilestones - 1);
  const std::vector<double> times = MilestoneTimes(*authored);
  std::size_t next = 0;
  for (std::uint32_t k = 1; k <= kCmuMilestones; ++k) {
    if (k == 7) continue;
    const Milestone& m = authored->routine.milestones[next];
    CAPTURE(k, like.milestones[k - 1].id);
    CHECK(m.id == like.milestones[k - 1].id);
    CHECK(m.title == like.milestones[k - 1].title);
    CHECK(m.gate.tolerance_deg == like.milestones[k - 1].gate.tolerance_deg);
    CHECK(std::abs(times[next] + 24.7 - kRound2Marks[k - 1]) < 0.15);  // cut from 24.7 s
    ++next;
  }
  for (const HoldUse& use : authored->holds) {
    if (use.role != HoldUse::Role::kMilestone) continue;
    // The same skilled person: 4-15 degrees (weighted mean) at the same poses; 30 where round 2
    // lands in a squat for round 1's half lift (milestone 8).
    CAPTURE(use.like_milestone);
    CHECK(use.error_deg < (use.like_milestone == 8 ? 35.0 : 15.0));
    // The recording's own pose, exactly, at the milestone frame.
    CHECK(MaxSegmentAngleDeg(authored->routine.milestones[use.milestone - 1].pose,
                             round.frames[use.hold.frame].pose) < 1e-9);
  }
  CHECK_THAT(report, Catch::Contains("not found in the recording: 7 downward-dog"));
  CHECK_THAT(report, Catch::Contains("1 raised-arms"));
  // The file cannot say the left knee's turn off its hinge in the chair; the report says so.
  CHECK_THAT(report,
             Catch::Contains("note: milestone 9 chair: the file's angles put the left shank"));
  CHECK(authored->expert.info.routine == "round-two");
  CheckUploadable(*authored);
}

namespace {

// The round 1 milestones of sun-salutation-a placed by hand at the recording's marks.
RoutineDraft HandDraft() {
  const Routine& like = Builtin("sun-salutation-a");
  RoutineDraft draft;
  draft.id = "by-hand";
  draft.title = "By hand";
  draft.start_s = 4.0;
  for (std::size_t k = 0; k < kCmuMilestones; ++k) {
    draft.milestones.push_back({kRound1Marks[k], like.milestones[k]});
  }
  return draft;
}

}  // namespace

TEST_CASE("real: a routine laid out by hand on the recording has its poses and pauses",
          "[authoring][real]") {
  const Take& take = CmuRecording();
  const RoutineDraft draft = HandDraft();
  auto authored = RoutineFromDraft(take, draft);
  REQUIRE(authored.ok());
  CHECK(authored->routine.id == "by-hand");
  CHECK(authored->routine.title == "By hand");
  CHECK(authored->from_s == Approx(4.0).margin(0.006));
  REQUIRE(authored->routine.milestones.size() == kCmuMilestones);
  const std::vector<double> times = MilestoneTimes(*authored);
  REQUIRE(times.size() == kCmuMilestones);
  const std::vector<Hold> holds = FindHolds(take, StillnessOptions{});
  for (std::size_t k = 0; k < kCmuMilestones; ++k) {
    const Milestone& m = authored->routine.milestones[k];
    CAPTURE(k, m.id);
    CHECK(m.id == draft.milestones[k].words.id);
    CHECK(m.instruction == draft.milestones[k].words.instruction);
    CHECK(times[k] == Approx(kRound1Marks[k]).margin(0.006));
    CHECK(MaxSegmentAngleDeg(m.pose, take.frames[FrameAt(take, kRound1Marks[k])].pose) < 1e-9);
    // The expert holds a pose as long as the body is still there: only upward and downward dog
    // (6 and 7) are pauses at the defaults; elsewhere the person turned at once.
    bool in_hold = false;
    for (const Hold& h : holds)
      in_hold = in_hold || (h.from_s <= kRound1Marks[k] && kRound1Marks[k] <= h.to_s);
    if (in_hold) {
      CHECK(m.hold_s > 0.1);
    } else {
      CHECK(m.hold_s < 0.015);
    }
    CHECK((k == 5 || k == 6) == in_hold);
  }
  std::size_t marked = 0;
  for (const HoldUse& use : authored->holds) marked += use.role == HoldUse::Role::kMilestone;
  CHECK(marked == 2);
  CheckUploadable(*authored);
}

TEST_CASE("real: the draft of an authored routine makes the same routine again",
          "[authoring][real]") {
  const Routine& like = Builtin("sun-salutation-a");
  AuthoringOptions options;
  options.stillness = Flow();
  options.id = "round-two";
  options.like = &like;
  auto authored = AuthorRoutine(CmuRound(2), options);
  REQUIRE(authored.ok());
  RoutineDraft draft = DraftOf(*authored, CmuRound(2));
  CHECK(draft.milestones.size() == authored->routine.milestones.size());
  draft.stillness = options.stillness;
  auto again = RoutineFromDraft(CmuRound(2), draft);
  REQUIRE(again.ok());
  CHECK(again->text == authored->text);
  CHECK(again->expert.frames.size() == authored->expert.frames.size());
  CHECK(again->from_s == authored->from_s);
}

TEST_CASE("authoring: a draft that cannot make a routine says which milestone and why",
          "[authoring][real]") {
  const Take& take = CmuRecording();
  auto fails = [&](const RoutineDraft& d) {
    auto r = RoutineFromDraft(take, d);
    REQUIRE_FALSE(r.ok());
    return r.status().message();
  };
  RoutineDraft d = HandDraft();
  std::swap(d.milestones[2].at_s, d.milestones[3].at_s);
  CHECK_THAT(fails(d), Catch::StartsWith(
                           "milestone 4 (plank) at 8.95 s is not after milestone 3 at 11.00 s"));
  d = HandDraft();
  d.start_s = 6.0;
  CHECK_THAT(fails(d), Catch::Contains(
                           "milestone 1 (raised-arms) at 5.50 s is not after the start at 6.00 s"));
  d = HandDraft();
  d.milestones[10].at_s = 99;
  CHECK_THAT(
      fails(d),
      Catch::Contains(
          "milestone 11 (prayer) at 99.00 s is outside the take (the take runs from 0.00 to"));
  d = HandDraft();
  d.milestones[4].words.id = d.milestones[1].words.id;
  CHECK_THAT(fails(d), Catch::Contains("milestone 5 (forward-fold): milestone 2 has this id too"));
  d = HandDraft();
  d.milestones[2].words.id = "Half Lift";
  CHECK_THAT(fails(d), Catch::Contains("milestone 3 (Half Lift): the id wants"));
  d = HandDraft();
  d.milestones[0].words.gate.tolerance_deg = 0;
  CHECK_THAT(fails(d), Catch::Contains("milestone 1 (raised-arms): the tolerance (degrees) must be "
                                       "above 0 and at most 180, not 0.00"));
  d = HandDraft();
  d.milestones[1].words.gate.skip_after_s = std::nan("");
  CHECK_THAT(
      fails(d),
      Catch::Contains("milestone 2 (forward-fold): skip after (seconds) must be from 0 to 3600"));
  d = HandDraft();
  d.milestones[1].words.instruction = std::string(501, 'a');
  CHECK_THAT(fails(d),
             Catch::Contains("milestone 2 (forward-fold): the spoken text is over 500 bytes"));
  d = HandDraft();
  d.milestones.clear();
  CHECK_THAT(fails(d), Catch::Contains("at least one milestone"));
  d = HandDraft();
  while (d.milestones.size() <= kMaxDraftMilestones) d.milestones.push_back(d.milestones.back());
  CHECK_THAT(fails(d), Catch::Contains("more than the 64"));
  d = HandDraft();
  d.id = "";
  CHECK_THAT(fails(d), Catch::Contains("the routine's id wants"));
}

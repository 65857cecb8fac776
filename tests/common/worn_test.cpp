// Fewer than ten sensors (docs/conventions.md §11): the worn set in take files and CSV, unworn
// segments held at the identity, and the gate, the words and the feedback leaving them out.
#include <catch2/catch.hpp>
#include <string>

#include "emotion/calibration.h"
#include "emotion/feedback.h"
#include "emotion/gate.h"
#include "emotion/playback.h"
#include "emotion/synthetic.h"
#include "emotion/take_csv.h"
#include "emotion/take_file.h"
#include "sun_salutation.h"

namespace emotion {
namespace {

using testing::Sun;
using testing::SunExpert;

// A knee patient's five sensors.
const SegmentSet kKnee = *ParseSegmentSet("pelvis,thigh_l,shank_l,thigh_r,shank_r");

// `take` as if only `worn` had been worn: the others at the identity.
Take Wearing(Take take, SegmentSet worn) {
  take.info.worn = worn;
  for (Frame& f : take.frames) KeepWorn(worn, f.pose);
  return take;
}

TEST_CASE("segment sets name their segments and parse back", "[worn]") {
  CHECK(SegmentSetNames(kKnee) == "pelvis,thigh_l,shank_l,thigh_r,shank_r");
  CHECK(kKnee.Count() == 5);
  CHECK(ParseSegmentSet("all") == SegmentSet::All());
  CHECK(ParseSegmentSet("") == SegmentSet());
  std::string bad;
  CHECK_FALSE(ParseSegmentSet("pelvis,knee", &bad));
  CHECK(bad == "knee");
  CHECK_FALSE(ParseSegmentSet("pelvis,pelvis", &bad));
  CHECK(bad == "pelvis");
  CHECK(SegmentSet::FromBits(0x3FF) == SegmentSet::All());
  CHECK_FALSE(SegmentSet::FromBits(0x400));
}

TEST_CASE("a take file keeps the worn set (version 4) and reads unworn segments as the identity",
          "[worn]") {
  Take take = Wearing(SunExpert(), kKnee);
  const std::string all = EncodeTake(SunExpert());
  CHECK(all[8] == 1);  // every segment worn: the lowest version that holds it
  std::string bytes = EncodeTake(take);
  REQUIRE(bytes[8] == 4);
  auto back = DecodeTake(bytes);
  REQUIRE(back.ok());
  CHECK(back->info.worn == kKnee);
  CHECK(back->frames.size() == take.frames.size());

  // A writer that put something else on an unworn segment is read as the identity there.
  Take sloppy = take;
  sloppy.frames = SunExpert().frames;
  auto cleaned = DecodeTake(EncodeTake(sloppy));
  REQUIRE(cleaned.ok());
  for (std::size_t i = 0; i < cleaned->frames.size(); i += 50) {
    CHECK(cleaned->frames[i].pose == take.frames[i].pose);
  }

  // Worn bits past the tenth segment: refused once the checksum holds, naming the byte.
  std::string header = EncodeTake(Take{take.info, {}});
  const std::size_t at = header.size() - 4 - 2;
  header[at + 1] = static_cast<char>(header[at + 1] | 0x08);
  const std::uint32_t crc = Crc32(std::string_view(header).substr(0, header.size() - 4));
  for (int i = 0; i < 4; ++i)
    header[header.size() - 4 + i] = static_cast<char>((crc >> (8 * i)) & 0xFF);
  auto bad = DecodeTake(header);
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.status().message() ==
        "header at byte " + std::to_string(at) +
            ": worn segments 0x00000bc1 name segments past the 10 there are");

  // A worn set without the pelvis is refused when written.
  Take rootless = take;
  rootless.info.worn.Remove(Segment::kPelvis);
  CHECK(WriteTakeFile("/nonexistent-dir/x.take", rootless).message() ==
        "worn segments 'thigh_l,shank_l,thigh_r,shank_r' leave out the pelvis, which every other "
        "segment is "
        "measured from");
}

TEST_CASE("CSV leaves an unworn segment's cells empty and reads the worn set back", "[worn]") {
  const Take take = Wearing(SunExpert(), kKnee);
  const std::string csv = TakeToCsv(take);
  const std::string second_line =
      csv.substr(csv.find('\n') + 1, csv.find('\n', csv.find('\n') + 1) - csv.find('\n') - 1);
  CHECK(second_line.find(",,,,") != std::string::npos);
  auto back = TakeFromCsv(csv, TakeInfo{});
  REQUIRE(back.ok());
  CHECK(back->info.worn == kKnee);
  CHECK(back->frames[100].pose == take.frames[100].pose);

  // A line that disagrees with the first about a segment names it.
  std::string mixed = csv;
  const std::size_t third = mixed.find('\n', mixed.find('\n') + 1) + 1;
  const std::size_t chest = mixed.find(",,,,", third);
  mixed.replace(chest, 4, ",1,0,0,0");
  auto err = TakeFromCsv(mixed, TakeInfo{});
  REQUIRE_FALSE(err.ok());
  CHECK(err.status().message() ==
        "line 3, column 7 (chest_qw): holds a value, but the segment is not worn (its cells are "
        "empty on line 2)");

  std::string no_pelvis = CsvHeader() + "\n0,0,,,,";
  for (int i = 0; i < 9; ++i) no_pelvis += ",1,0,0,0";
  err = TakeFromCsv(no_pelvis + "\n", TakeInfo{});
  REQUIRE_FALSE(err.ok());
  CHECK(err.status().message() ==
        "line 2, column 3 (pelvis_qw): is empty: the pelvis is always worn, every other segment is "
        "measured from it");
}

TEST_CASE("the gate weighs only worn segments, and its words never name an unworn one", "[worn]") {
  const Milestone& m = Sun().milestones[1];  // raised arms
  const GateConfig knee = WornOnly(m.gate, kKnee);
  for (Segment s : kAllSegments) CHECK((knee.weights[Index(s)] > 0) == kKnee.Has(s));
  CHECK(WeighsAny(m.gate, kKnee));
  GateConfig arms_only = m.gate;
  for (Segment s : kAllSegments) {
    if (kKnee.Has(s)) arms_only.weights[Index(s)] = 0;
  }
  CHECK_FALSE(WeighsAny(arms_only, kKnee));

  // The arms nowhere near the pose, the legs in it: the knee patient's gate holds, and past the
  // assist time its words say nothing of arms.
  Pose player = m.pose;
  KeepWorn(kKnee, player);
  MilestoneGate full(2, m.pose, m.gate);
  MilestoneGate worn(2, m.pose, knee);
  GateState a, b;
  for (double t = 0; t <= 12.0; t += 0.1) {
    a = full.Update(t, player);
    b = worn.Update(t, player);
  }
  CHECK_FALSE(a.all_within);
  CHECK(a.hint.find("arm") != std::string::npos);
  CHECK(b.all_within);
  CHECK(b.complete);
  CHECK(b.hint.empty());
}

TEST_CASE("gated playback weighs what both wore and refuses a milestone it cannot see", "[worn]") {
  auto knee = GatedPlayback::Create(SunExpert(), Sun(), kKnee);
  REQUIRE(knee.ok());
  // Every milestone weighs the legs, so a knee patient following the legs passes each of them.
  const Take player = Wearing(SunExpert(), kKnee);
  double now = 0;
  std::size_t i = 0;
  while (!knee->finished() && now < 600) {
    const Pose& pose = player.frames[std::min(i, player.frames.size() - 1)].pose;
    const PlaybackStep step = knee->Advance(now, pose);
    i = step.expert_frame;
    now += 0.01;
  }
  CHECK(knee->finished());
  CHECK(knee->completed() == Sun().milestones.size());

  Routine arms = Sun();
  for (Segment s : kAllSegments) {
    if (kKnee.Has(s)) arms.milestones[2].gate.weights[Index(s)] = 0;
  }
  auto refused = GatedPlayback::Create(SunExpert(), arms, kKnee);
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.status().message() ==
        "milestone 3 (" + arms.milestones[2].id +
            ") weighs only segments not worn: the expert and the player both wear "
            "only pelvis,thigh_l,shank_l,thigh_r,shank_r");
}

TEST_CASE("the feedback leaves unworn segments out of the scores and the words", "[worn]") {
  // The player's arms are far off; a player who did not wear arm sensors is not marked down for
  // them, and is rated as a full player whose arms are given weight 0.
  SyntheticPlayerOptions o;
  JointFault f;
  f.segment = Segment::kUpperArmL;
  f.degrees = 40;
  o.faults.push_back(f);
  const Take arms_off = MakeSyntheticPlayer(SunExpert(), o);
  auto full = ComputeFeedback(SunExpert(), arms_off);
  REQUIRE(full.ok());
  auto knee = ComputeFeedback(SunExpert(), Wearing(arms_off, kKnee));
  REQUIRE(knee.ok());
  FeedbackOptions legs_only;
  for (Segment s : kAllSegments) legs_only.weights[Index(s)] = kKnee.Has(s) ? 1 : 0;
  auto weighed = ComputeFeedback(SunExpert(), arms_off, legs_only);
  REQUIRE(weighed.ok());
  CHECK(full->overall.score < 90);
  CHECK(knee->overall.score > 99);
  CHECK(knee->overall.score == Approx(weighed->overall.score).margin(1e-9));
  for (const SegmentFeedback& s : knee->segments) {
    for (Segment bone : s.worst_bones) CHECK(kKnee.Has(bone));
    for (const JointDeviation& d : s.deviations) CHECK(kKnee.Has(d.segment));
  }

  // An expert who wore only the legs and a player who wore only the arms share nothing to rate.
  const SegmentSet arms = *ParseSegmentSet("pelvis,upper_arm_l,forearm_l,upper_arm_r,forearm_r");
  Take arms_expert = Wearing(SunExpert(), arms);
  Take legs_player =
      Wearing(SunExpert(), *ParseSegmentSet("thigh_l,shank_l,thigh_r,shank_r,pelvis"));
  FeedbackOptions no_pelvis;
  no_pelvis.weights[Index(Segment::kPelvis)] = 0;
  auto none = ComputeFeedback(arms_expert, legs_player, no_pelvis);
  REQUIRE_FALSE(none.ok());
  CHECK(none.status().message() ==
        "every body segment has weight 0 or is not worn (expert: "
        "pelvis,upper_arm_l,forearm_l,upper_arm_r,"
        "forearm_r; player: pelvis,thigh_l,shank_l,thigh_r,shank_r)");
}

TEST_CASE("a standing reset keeps unworn segments at the identity, a worn child of one included",
          "[worn]") {
  // Worn: pelvis and arms, not the chest between them. Each sensor's frame is off by a turn; the
  // reset takes it out where the person stands.
  const SegmentSet worn = *ParseSegmentSet("pelvis,upper_arm_l,forearm_l,upper_arm_r,forearm_r");
  Take take;
  take.info.worn = worn;
  for (int i = 0; i < 100; ++i) {
    Pose global = IdentityPose();
    global[Index(Segment::kPelvis)] = RotZDeg(30) * RotXDeg(10);
    global[Index(Segment::kUpperArmL)] = RotZDeg(30) * RotXDeg(-90) * RotYDeg(20);
    global[Index(Segment::kForearmL)] = RotZDeg(30) * RotXDeg(-90) * RotZDeg(-15);
    global[Index(Segment::kUpperArmR)] = RotZDeg(30) * RotXDeg(90) * RotYDeg(5);
    global[Index(Segment::kForearmR)] = RotZDeg(30) * RotXDeg(90);
    CarryUnworn(worn, global);
    Frame f;
    f.time_s = i * 0.01;
    f.pose = ToRelative(global);
    REQUIRE(f.pose[Index(Segment::kChest)] == Identity());
    take.frames.push_back(f);
  }
  auto reset = WithStandingReset(take, 0, 0.5, StandingPose::kArmsDown);
  REQUIRE(reset.ok());
  const Frame& f = reset->frames[70];
  CHECK(f.pose[Index(Segment::kChest)] == Identity());
  const Pose g = ToGlobal(f.pose);
  // Standing: the pelvis faces its heading, upright; the arms hang (left +Y bone to -Z).
  CHECK(GeodesicAngleDeg(g[Index(Segment::kPelvis)], RotZDeg(30)) < 1e-6);
  CHECK(GeodesicAngleDeg(g[Index(Segment::kUpperArmL)], RotZDeg(30) * RotXDeg(-90)) < 1e-6);
  CHECK(GeodesicAngleDeg(f.pose[Index(Segment::kForearmL)], Identity()) < 1e-6);
  CHECK(GeodesicAngleDeg(g[Index(Segment::kForearmR)], RotZDeg(30) * RotXDeg(90)) < 1e-6);
}

}  // namespace
}  // namespace emotion

namespace emotion {
namespace {

TEST_CASE("a worn arm below an unworn chest is compared on the segments both wore", "[worn]") {
  // The player wears the pelvis and the arms, not the chest: their arms are measured from the
  // pelvis. Following the expert exactly, nothing may read off, in the words least of all,
  // though their arms' relative orientations differ from the expert's by the chest's bend.
  const SegmentSet worn = *ParseSegmentSet("pelvis,upper_arm_l,forearm_l,upper_arm_r,forearm_r");
  Take player = testing::SunExpert();
  player.info.worn = worn;
  for (Frame& f : player.frames) f.pose = OnWornSegments(f.pose, worn);
  const std::size_t fold = testing::Markers(player)[2];  // the forward fold: the chest far bent
  CHECK(GeodesicAngleDeg(player.frames[fold].pose[Index(Segment::kUpperArmL)],
                         testing::SunExpert().frames[fold].pose[Index(Segment::kUpperArmL)]) > 30);

  auto fb = ComputeFeedback(testing::SunExpert(), player);
  REQUIRE(fb.ok());
  CHECK(fb->overall.score > 99);
  for (const SegmentFeedback& s : fb->segments) {
    CHECK(s.deviations.empty());
    for (Segment b : {Segment::kUpperArmL, Segment::kUpperArmR})
      CHECK(s.bones[Index(b)].euler_deg < 0.01);  // tens of degrees, compared unrebased
  }

  // The gate holds every milestone at once, with no hint.
  auto playback = GatedPlayback::Create(testing::SunExpert(), testing::Sun(), worn);
  REQUIRE(playback.ok());
  std::size_t i = 0;
  double now = 0;
  while (!playback->finished() && now < 300) {
    const PlaybackStep step =
        playback->Advance(now, player.frames[std::min(i, player.frames.size() - 1)].pose);
    if (step.gate) CHECK(step.gate->hint.empty());
    i = step.expert_frame;
    now += 0.01;
  }
  CHECK(playback->completed() == testing::Sun().milestones.size());
}

}  // namespace
}  // namespace emotion

#include "emotion/feedback.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <string>

#include "emotion/feedback_json.h"
#include "emotion/joint_angles.h"
#include "emotion/synthetic.h"
#include "sun_salutation.h"

using namespace emotion;
using namespace emotion::testing;
using Catch::Detail::Approx;

namespace {

Feedback Rate(const Take& player, const FeedbackOptions& options = {}) {
  auto fb = ComputeFeedback(SunExpert(), player, options);
  INFO(fb.status().message());
  REQUIRE(fb.ok());
  return *fb;
}

Take Player(const SyntheticPlayerOptions& options) {
  return MakeSyntheticPlayer(SunExpert(), options);
}

SyntheticPlayerOptions Fault(Segment s, double deg, std::vector<std::uint32_t> in) {
  SyntheticPlayerOptions o;
  JointFault f;
  f.segment = s;
  f.degrees = deg;
  f.in_segments = std::move(in);
  o.faults.push_back(f);
  return o;
}

std::string Error(const Take& expert, const Take& player) {
  auto fb = ComputeFeedback(expert, player);
  REQUIRE_FALSE(fb.ok());
  return fb.status().message();
}

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

}  // namespace

TEST_CASE("Identical takes score 100") {
  const Feedback fb = Rate(SunExpert());
  REQUIRE(fb.segments.size() == 12);
  CHECK(fb.overall.score == Approx(100).margin(1e-6));
  CHECK(fb.overall.pose_score == Approx(100).margin(1e-6));
  CHECK(fb.overall.timing_score == Approx(100).margin(1e-6));
  CHECK(fb.overall.smoothness_score == Approx(100).margin(1e-6));
  for (const SegmentFeedback& s : fb.segments) {
    CAPTURE(s.index);
    CHECK(s.score == Approx(100).margin(1e-6));
    // The alignment runs in float: in the slow ends of a movement, where neighbouring frames
    // differ by less than float resolution, it may pair a frame with its neighbour.
    CHECK(s.pose.geodesic_deg < 1e-3);
    CHECK(s.pose.euler_deg < 1e-3);
    CHECK(s.timing.tempo_ratio == Approx(1));
    CHECK(s.smoothness.player_sparc == Approx(s.smoothness.expert_sparc));
    CHECK(s.expert_start_s == s.player_start_s);
    CHECK(s.expert_end_s == s.player_end_s);
  }
}

TEST_CASE("A fixed error is found in the right segment and body segment") {
  struct Case {
    Segment bone;
    std::uint32_t segment;
  };
  for (const Case c :
       {Case{Segment::kForearmL, 4}, Case{Segment::kShankR, 9}, Case{Segment::kChest, 2}}) {
    CAPTURE(SegmentName(c.bone), c.segment);
    const Feedback fb = Rate(Player(Fault(c.bone, 25, {c.segment})));
    CHECK(fb.worst_segment == c.segment);
    const SegmentFeedback& s = fb.segments[c.segment - 1];
    REQUIRE_FALSE(s.worst_bones.empty());
    if (c.bone == Segment::kChest) {
      // The chest carries the arms: they are off by as much, and any of the three may lead;
      // the alignment finds expert frames where the trunk leans a little more, too.
      CHECK(s.bones[Index(Segment::kChest)].geodesic_deg > 15);
    } else {
      CHECK(s.worst_bones[0] == c.bone);
      // Faded in and out over 0.3 s, so a little less than 25 degrees on average.
      CHECK(s.bones[Index(c.bone)].geodesic_deg == Approx(25).margin(4));
    }
    CHECK(s.bones[Index(c.bone)].euler_deg > 5);
    for (const SegmentFeedback& other : fb.segments) {
      if (other.index == c.segment) continue;
      CAPTURE(other.index);
      CHECK(other.bones[Index(c.bone)].geodesic_deg < 1.0);
      CHECK(other.pose.score > s.pose.score);
    }
  }
}

TEST_CASE("An error on a parent shows in its children, both named") {
  const Feedback fb = Rate(Player(Fault(Segment::kUpperArmR, 30, {7})));
  CHECK(fb.worst_segment == 7);
  const auto& worst = fb.segments[6].worst_bones;
  REQUIRE(worst.size() >= 2);
  CHECK(((worst[0] == Segment::kUpperArmR && worst[1] == Segment::kForearmR) ||
         (worst[1] == Segment::kUpperArmR && worst[0] == Segment::kForearmR)));
}

TEST_CASE("Tempo moves the timing score, not the pose score") {
  const Feedback same = Rate(SunExpert());
  SyntheticPlayerOptions o;
  o.tempo = {1, 1, 1.5, 1, 1, 0.7};
  const Feedback fb = Rate(Player(o));
  for (const SegmentFeedback& s : fb.segments) {
    CAPTURE(s.index);
    const double expected = s.index == 3 ? 1.5 : s.index == 6 ? 0.7 : 1.0;
    CHECK(s.timing.tempo_ratio == Approx(expected).margin(0.01));
    if (s.index == 3 || s.index == 6) {
      CHECK(s.timing.score < 70);
    } else {
      CHECK(s.timing.score > 99);
    }
    // Resampled at another tempo, the movement is the same: the alignment finds it.
    CHECK(s.pose.geodesic_deg < 0.5);
    CHECK(s.pose.score == Approx(same.segments[s.index - 1].pose.score).margin(0.5));
  }
  CHECK(fb.overall.timing_score < same.overall.timing_score - 5);
  CHECK(fb.overall.pose_score == Approx(same.overall.pose_score).margin(0.5));
}

TEST_CASE("Tremor below the filter's cut-off lowers smoothness") {
  SyntheticPlayerOptions o;
  o.tremor_deg = 2.0;
  o.tremor_hz = 2.5;
  const Feedback fb = Rate(Player(o));
  for (const SegmentFeedback& s : fb.segments) {
    CAPTURE(s.index);
    CHECK(s.smoothness.player_sparc < s.smoothness.expert_sparc);
    CHECK(s.smoothness.player_ldlj < s.smoothness.expert_ldlj);
    CHECK(s.smoothness.score < 95);
  }
  CHECK(fb.overall.smoothness_score < 90);
  CHECK(fb.overall.timing_score > 99);
}

TEST_CASE("A worse player always scores lower") {
  // Each list goes from a good player to worse ones in one respect.
  auto check_decreasing = [](const std::vector<SyntheticPlayerOptions>& players) {
    double previous = 101;
    for (std::size_t i = 0; i < players.size(); ++i) {
      const double score = Rate(Player(players[i])).overall.score;
      CAPTURE(i, score);
      CHECK(score < previous);
      previous = score;
    }
  };
  auto vary = [](const std::vector<double>& values, auto set) {
    std::vector<SyntheticPlayerOptions> players;
    for (double v : values) {
      SyntheticPlayerOptions o;
      set(o, v);
      players.push_back(o);
    }
    return players;
  };
  SECTION("a larger error") {
    check_decreasing(
        vary({0, 5, 10, 20, 40}, [](auto& o, double v) { o = Fault(Segment::kForearmR, v, {}); }));
  }
  SECTION("more tremor") {
    check_decreasing(vary({0, 0.3, 1, 3}, [](auto& o, double v) {
      o.tremor_deg = v;
      o.tremor_hz = 2.5;
    }));
  }
  SECTION("further from the expert's tempo") {
    check_decreasing(vary({1, 1.2, 1.6, 2.5}, [](auto& o, double v) { o.tempo_all = v; }));
  }
  SECTION("more sensor noise") {
    check_decreasing(vary({0, 0.5, 2}, [](auto& o, double v) { o.noise_deg = v; }));
  }
}

TEST_CASE("Heading and slow yaw drift do not change the pose rating") {
  SyntheticPlayerOptions o;
  o.yaw_drift_deg_per_min = 60;
  const Feedback fb = Rate(Player(o));
  CHECK(fb.overall.pose_score > 99.9);
  for (const SegmentFeedback& s : fb.segments) CHECK(s.pose.geodesic_deg < 0.1);
}

TEST_CASE("Takes without milestones are compared as one segment") {
  Take expert = SunExpert();
  for (Frame& f : expert.frames) f.milestone = 0;
  auto fb = ComputeFeedback(expert, expert);
  REQUIRE(fb.ok());
  REQUIRE(fb->segments.size() == 1);
  CHECK(fb->segments[0].index == 1);
  CHECK(fb->segments[0].expert_end_s == Approx(SunExpert().DurationS()));
  CHECK(fb->overall.score == Approx(100).margin(1e-6));
}

TEST_CASE("Very short takes are rated without undefined numbers in the JSON") {
  Take one;
  one.info = SunExpert().info;
  one.frames.push_back(SunExpert().frames.front());
  Take two = one;
  two.frames.push_back(SunExpert().frames[1]);
  two.frames.back().time_s = 0.01;
  for (const Take* player : {&one, &two}) {
    auto fb = ComputeFeedback(one, *player);
    REQUIRE(fb.ok());
    REQUIRE(fb->segments.size() == 1);
    CHECK(std::isfinite(fb->overall.score));
    const std::string json = FeedbackToJson(*fb);
    CHECK_FALSE(Contains(json, "nan"));
    CHECK_FALSE(Contains(json, "inf"));
  }
}

TEST_CASE("Bad input gets a clear error") {
  CHECK(Contains(Error(SunExpert(), Take{}), "the player take has no frames"));
  CHECK(Contains(Error(Take{}, SunExpert()), "the expert take has no frames"));

  Take fewer = SunExpert();
  for (Frame& f : fewer.frames) {
    if (f.milestone == 12) f.milestone = 0;
  }
  CHECK(Contains(Error(SunExpert(), fewer),
                 "the expert take has 12 milestones and the player take 11"));

  Take swapped = SunExpert();
  auto markers = MilestoneFrames(swapped);
  REQUIRE(markers.ok());
  std::swap(swapped.frames[(*markers)[3]].milestone, swapped.frames[(*markers)[4]].milestone);
  CHECK(Contains(Error(SunExpert(), swapped), "player take: milestone 5 at frame"));

  Take other = SunExpert();
  other.info.routine = "moon-salutation";
  CHECK(Contains(Error(SunExpert(), other), "routine 'moon-salutation'"));

  Take broken = SunExpert();
  broken.frames[5].pose[Index(Segment::kThighL)] =
      Quat(std::numeric_limits<double>::quiet_NaN(), 0, 0, 0);
  CHECK(Contains(Error(SunExpert(), broken), "player take: frame 5: segment thigh_l"));

  FeedbackOptions short_takes;
  short_takes.max_frames = 100;
  auto too_long = ComputeFeedback(SunExpert(), SunExpert(), short_takes);
  REQUIRE_FALSE(too_long.ok());
  CHECK(Contains(too_long.status().message(), "the expert take has " +
                                                  std::to_string(SunExpert().frames.size()) +
                                                  " frames; feedback takes at most 100"));

  FeedbackOptions no_weights;
  no_weights.weights.fill(0);
  auto fb = ComputeFeedback(SunExpert(), SunExpert(), no_weights);
  REQUIRE_FALSE(fb.ok());
  CHECK(Contains(fb.status().message(), "weight 0"));
}

TEST_CASE("Weights leave body segments out of the rating") {
  FeedbackOptions arms_only;
  arms_only.weights = {0, 0, 1, 1, 1, 1, 0, 0, 0, 0};
  const Feedback fb = Rate(Player(Fault(Segment::kShankL, 30, {})), arms_only);
  CHECK(fb.overall.pose_score > 99.9);
  for (const SegmentFeedback& s : fb.segments) {
    for (Segment b : s.worst_bones) CHECK(arms_only.weights[Index(b)] > 0);
  }
}

TEST_CASE("The gate's waiting time is reported per segment") {
  FeedbackOptions o;
  o.wait_s = {0.5, 2.0, std::numeric_limits<double>::infinity()};
  const Feedback fb = Rate(SunExpert(), o);
  CHECK(fb.segments[0].timing.wait_s == 0.5);
  CHECK(fb.segments[1].timing.wait_s == 2.0);
  CHECK(fb.segments[2].timing.wait_s == 0);
  CHECK(fb.segments[3].timing.wait_s == 0);
}

TEST_CASE("The gate's required hold does not count against the player's timing") {
  // A live player who follows the expert exactly: each segment ends when the gate completes,
  // one hold (1 s) after the expert reached the milestone, so it is 1 s longer than the expert's.
  const auto markers = Markers(SunExpert());
  std::vector<double> lengths;
  for (std::size_t k = 0; k < markers.size(); ++k) {
    const double begin = k == 0 ? 0.0 : SunExpert().frames[markers[k - 1]].time_s;
    lengths.push_back(SunExpert().frames[markers[k]].time_s - begin);
  }
  SyntheticPlayerOptions o;
  for (double len : lengths) o.tempo.push_back((len + 1.0) / len);
  const Take live = Player(o);

  FeedbackOptions unknown;
  const Feedback raw = Rate(live, unknown);
  FeedbackOptions known;
  known.wait_s.assign(lengths.size(), 1.0);
  known.gate_hold_s.assign(lengths.size(), 1.0);
  const Feedback fair = Rate(live, known);
  FeedbackOptions late = known;
  late.wait_s.assign(lengths.size(), 3.0);  // kept the expert waiting 2 s more than the hold
  const Feedback slow = Rate(MakeSyntheticPlayer(SunExpert(),
                                                 [&] {
                                                   SyntheticPlayerOptions l;
                                                   for (double len : lengths)
                                                     l.tempo.push_back((len + 3.0) / len);
                                                   return l;
                                                 }()),
                             late);
  for (std::size_t k = 0; k < lengths.size(); ++k) {
    CAPTURE(k);
    CHECK(raw.segments[k].timing.tempo_ratio > 1.1);
    CHECK(raw.segments[k].timing.score < 95);
    CHECK(fair.segments[k].timing.tempo_ratio == Approx(raw.segments[k].timing.tempo_ratio));
    CHECK(fair.segments[k].timing.wait_s == 1.0);
    CHECK(fair.segments[k].timing.score > 99.5);
    CHECK(slow.segments[k].timing.score < 90);
  }
}

TEST_CASE("Feedback JSON has the documented shape and reads back") {
  const Feedback fb = Rate(Player(Fault(Segment::kForearmL, 20, {4})));
  const std::string json = FeedbackToJson(fb);
  for (const char* key :
       {"\"overall\":{\"score\":", "\"pose_score\":", "\"timing_score\":", "\"smoothness_score\":",
        "\"worst_segment\":4", "\"segments\":[{\"index\":1",
        "\"expert\":{\"start_s\":", "\"player\":{\"start_s\":", "\"pose\":{\"euler_deg\":",
        "\"timing\":{\"tempo_ratio\":", "\"smoothness\":{\"player_sparc\":",
        "\"bones\":{\"pelvis\":{\"geodesic_deg\":", "\"worst_bones\":[\"forearm_l\""}) {
    CAPTURE(key);
    CHECK(Contains(json, key));
  }
  CHECK_FALSE(Contains(json, "nan"));
  CHECK_FALSE(Contains(json, "inf"));

  auto back = FeedbackFromJson(json);
  INFO(back.status().message());
  REQUIRE(back.ok());
  REQUIRE(back->segments.size() == fb.segments.size());
  CHECK(back->worst_segment == 4);
  CHECK(back->overall.score == Approx(fb.overall.score).margin(0.005));
  const SegmentFeedback& a = fb.segments[3];
  const SegmentFeedback& b = back->segments[3];
  CHECK(b.pose.geodesic_deg == Approx(a.pose.geodesic_deg).margin(1e-4));
  CHECK(b.bones[Index(Segment::kForearmL)].geodesic_deg ==
        Approx(a.bones[Index(Segment::kForearmL)].geodesic_deg).margin(1e-4));
  CHECK(b.worst_bones == a.worst_bones);
}

TEST_CASE("Undefined values are written as null") {
  Feedback fb;
  fb.segments.emplace_back();
  fb.segments[0].index = 1;
  fb.segments[0].smoothness.player_sparc = std::numeric_limits<double>::quiet_NaN();
  fb.segments[0].timing.tempo_ratio = std::numeric_limits<double>::infinity();
  const std::string json = FeedbackToJson(fb);
  CHECK(Contains(json, "\"player_sparc\":null"));
  CHECK(Contains(json, "\"tempo_ratio\":null"));
}

TEST_CASE("JSON strings are escaped") {
  CHECK(JsonString("plain") == "\"plain\"");
  CHECK(JsonString("a\"b\\c") == "\"a\\\"b\\\\c\"");
  CHECK(JsonString("line\nnext\ttab") == "\"line\\nnext\\ttab\"");
  CHECK(JsonString(std::string("\x01", 1)) == "\"\\u0001\"");
  CHECK(JsonString("caf\xc3\xa9") == "\"caf\xc3\xa9\"");
}

TEST_CASE("The feedback table has a line per segment and names the worst body segments") {
  const Feedback fb = Rate(Player(Fault(Segment::kForearmL, 20, {4})));
  const std::string table = FeedbackTable(fb);
  CHECK(Contains(table, "Overall score"));
  CHECK(Contains(table, "worst segment 4"));
  CHECK(Contains(table, "left forearm"));
  std::size_t lines = 0;
  for (char c : table) lines += c == '\n';
  CHECK(lines == fb.segments.size() + 3);
}

namespace {

// The noise and tremor of real sensors on a player who makes no mistake (issue 12's targets).
SyntheticPlayerOptions RealSensors() {
  SyntheticPlayerOptions o;
  o.noise_deg = 0.5;
  o.tremor_deg = 0.3;
  o.tremor_hz = 8;
  return o;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

TEST_CASE("Smoothness survives sensor noise and physiological tremor") {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    CAPTURE(seed);
    SyntheticPlayerOptions o = RealSensors();
    o.seed = seed;
    const Feedback fb = Rate(Player(o));
    CHECK(fb.overall.smoothness_score >= 90);
    for (const SegmentFeedback& s : fb.segments) {
      CAPTURE(s.index);
      CHECK(s.smoothness.score >= 85);
    }
  }
  // Unfiltered, the same player would be told they move jerkily.
  FeedbackOptions raw;
  raw.speed_cutoff_hz = 0;
  CHECK(Rate(Player(RealSensors()), raw).overall.smoothness_score < 70);
}

TEST_CASE("A movement made in two submovements is the least smooth, clearly") {
  for (std::uint32_t k : {1u, 3u, 6u, 8u, 9u}) {
    CAPTURE(k);
    SyntheticPlayerOptions o = RealSensors();
    o.pause_in = {k};
    const Feedback fb = Rate(Player(o));
    std::vector<double> others;
    for (const SegmentFeedback& s : fb.segments) {
      if (s.index != k) others.push_back(s.smoothness.score);
    }
    const double stopped = fb.segments[k - 1].smoothness.score;
    CHECK(stopped < *std::min_element(others.begin(), others.end()));
    CHECK(stopped <= Median(others) - 8);
  }
}

TEST_CASE("A 3 Hz, 4 degree tremor in one segment makes that segment the least smooth") {
  for (std::uint32_t k : {2u, 5u, 8u, 10u}) {
    CAPTURE(k);
    SyntheticPlayerOptions o = RealSensors();
    o.tremor_deg = 4;
    o.tremor_hz = 3;
    o.tremor_in = {k};
    const Feedback fb = Rate(Player(o));
    for (const SegmentFeedback& s : fb.segments) {
      if (s.index != k) CHECK(s.smoothness.score > fb.segments[k - 1].smoothness.score);
    }
  }
}

TEST_CASE("A held fault reads the same in every pose, for a lean about any horizontal axis") {
  // Held through the whole take, so no pose sees it fade in or out: one take a fault, and every
  // milestone's segment of it must read the same.
  for (const Vec3& axis : {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0), Vec3(1, -2, 0)}) {
    for (Segment bone :
         {Segment::kPelvis, Segment::kChest, Segment::kUpperArmR, Segment::kThighL}) {
      for (double d : {5.0, 12.0, 30.0}) {
        SyntheticPlayerOptions o;
        JointFault f;
        f.segment = bone;
        f.axis = axis;
        f.degrees = d;
        o.faults = {f};
        const Feedback fb = Rate(Player(o));
        REQUIRE(fb.segments.size() == Sun().milestones.size());
        // The Euler distance of the error (not of the two orientations) is the same everywhere.
        const EulerDeg e = EulerFromQuat(AxisAngleDeg(glm::normalize(axis), d));
        const double euler = (std::abs(e.yaw) + std::abs(e.pitch) + std::abs(e.roll)) / 3;
        for (const SegmentFeedback& s : fb.segments) {
          CAPTURE(axis.x, axis.y, SegmentName(bone), d, s.index);
          CHECK(s.bones[Index(bone)].geodesic_deg == Approx(d).epsilon(0.15));
          CHECK(s.bones[Index(bone)].euler_deg == Approx(euler).epsilon(0.15));
          if (bone == Segment::kPelvis) {
            // The whole body leans with it.
            for (Segment other : kAllSegments)
              CHECK(s.bones[Index(other)].geodesic_deg == Approx(d).epsilon(0.15));
          }
        }
      }
    }
  }
}

TEST_CASE("The pelvis of downward dog leaning 10 degrees reads 10, not 14.6") {
  // emotionctl synth --fault pelvis:10:8, the issue's example.
  const Feedback fb = Rate(Player(Fault(Segment::kPelvis, 10, {8})));
  const SegmentFeedback& dog = fb.segments[7];
  for (Segment s : kAllSegments) {
    CAPTURE(SegmentName(s));
    CHECK(dog.bones[Index(s)].geodesic_deg < 10.5);
    CHECK(dog.bones[Index(s)].geodesic_deg > 8.5);
  }
}

TEST_CASE("Skipped milestones are in the feedback, its JSON and its table") {
  Take player = Player(Fault(Segment::kForearmR, 40, {6}));
  player.info.skipped_milestones = {6};
  FeedbackOptions o;
  o.gate_tolerance_deg.assign(12, 15.0);
  o.gate_tolerance_deg[5] = 25.0;
  const Feedback fb = Rate(player, o);
  for (const SegmentFeedback& s : fb.segments) {
    CAPTURE(s.index);
    CHECK(s.skipped == (s.index == 6));
    CHECK(s.gate_tolerance_deg == (s.index == 6 ? 25.0 : 15.0));
  }
  const std::string json = FeedbackToJson(fb);
  CHECK(Contains(json, "\"skipped\":true,\"gate_tolerance_deg\":25.0"));
  CHECK(Contains(json, "\"skipped\":false"));
  auto back = FeedbackFromJson(json);
  REQUIRE(back.ok());
  CHECK(back->segments[5].skipped);
  CHECK_FALSE(back->segments[4].skipped);
  CHECK(back->segments[5].gate_tolerance_deg == 25.0);
  CHECK(Contains(FeedbackTable(fb), "| skipped"));
  // Without a tolerance known the field is null.
  CHECK(Contains(FeedbackToJson(Rate(SunExpert())), "\"gate_tolerance_deg\":null"));
}

TEST_CASE("What was off is said in the joints' words, in the segments where it was") {
  // The demo's player: the left arm 12 degrees low in poses 2 and 11 (raised arms).
  Take player = SunExpert();
  const auto markers = Markers(SunExpert());
  for (std::size_t f = 0; f < player.frames.size(); ++f) {
    const double t = player.frames[f].time_s;
    for (std::size_t k : {1u, 10u}) {
      const double at = SunExpert().frames[markers[k]].time_s;
      if (t > at - 1.0 && t <= at + 2.0) {
        Quat& arm = player.frames[f].pose[Index(Segment::kUpperArmL)];
        arm = MoveJoint(Segment::kUpperArmL, arm, 0, -12);
      }
    }
  }
  const Feedback fb = Rate(player);
  for (const SegmentFeedback& s : fb.segments) {
    CAPTURE(s.index);
    if (s.index == 2 || s.index == 11) {
      REQUIRE(s.deviations.size() == 1);
      CHECK(DeviationText(s.deviations[0]) == "left arm 12 degrees low");
      CHECK(s.deviations[0].degrees == Approx(-12).margin(0.05));
    } else {
      CHECK(s.deviations.empty());
    }
  }
  const std::string json = FeedbackToJson(fb);
  CHECK(Contains(
      json,
      "\"deviations\":[{\"bone\":\"upper_arm_l\",\"joint\":\"shoulder_l\",\"angle\":\"elevation\","
      "\"degrees\":-12.0,\"text\":\"left arm 12 degrees low\"}]"));
  CHECK(Contains(FeedbackTable(fb), "left arm 12 degrees low"));
  auto back = FeedbackFromJson(json);
  REQUIRE(back.ok());
  REQUIRE(back->segments[1].deviations.size() == 1);
  CHECK(back->segments[1].deviations[0].segment == Segment::kUpperArmL);
  CHECK(back->segments[1].deviations[0].angle == 0);
  CHECK(back->segments[1].deviations[0].degrees == Approx(-12).margin(0.05));
  CHECK(
      FeedbackFromJson(
          R"({"segments":[{"index":1,"deviations":[{"bone":"upper_arm_l","angle":"bend","degrees":3}]}]})")
          .status()
          .message() == "feedback deviation of upper_arm_l has no valid \"angle\" and \"degrees\"");
}

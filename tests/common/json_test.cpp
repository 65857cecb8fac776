#include "emotion/json.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include "emotion/feedback_json.h"

using namespace emotion;

TEST_CASE("JSON values: objects, arrays, numbers, strings with escapes, literals") {
  auto v = JsonValue::Parse(R"( {"a": [1, -2.5e3, true, null], "s": "x\"\\\n\u00e9", "o": {}} )");
  REQUIRE(v.ok());
  CHECK((*v)["a"].Array().size() == 4);
  CHECK((*v)["a"].Array()[1].Number() == -2500.0);
  CHECK((*v)["a"].Array()[2].Bool());
  CHECK((*v)["a"].Array()[3].is_null());
  CHECK((*v)["s"].String() == "x\"\\\n\xc3\xa9");
  CHECK((*v)["missing"].is_null());
}

TEST_CASE("JSON errors say where, and nesting and size are bounded") {
  auto bad = JsonValue::Parse(R"({"a": [1, 2,]})");
  REQUIRE_FALSE(bad.ok());
  CHECK_THAT(bad.status().message(), Catch::StartsWith("JSON at byte 12:"));
  CHECK_FALSE(JsonValue::Parse("{\"a\": 1} x").ok());
  CHECK_FALSE(JsonValue::Parse("\"unterminated").ok());
  CHECK_FALSE(JsonValue::Parse("+1").ok());
  CHECK_FALSE(JsonValue::Parse(std::string(100, '[') + std::string(100, ']')).ok());
  CHECK(JsonValue::Parse(std::string(60, '[') + std::string(60, ']')).ok());
}

TEST_CASE("Feedback survives a trip through JSON") {
  Feedback fb;
  fb.overall.score = 71.5;
  fb.overall.pose_score = 60;
  fb.overall.timing_score = 90;
  fb.overall.smoothness_score = 80;
  fb.worst_segment = 2;
  for (std::uint32_t k = 1; k <= 2; ++k) {
    SegmentFeedback s;
    s.index = k;
    s.score = 50 + k;
    s.expert_start_s = k;
    s.expert_end_s = k + 4.5;
    s.pose.geodesic_deg = 12.25 * k;
    s.timing.tempo_ratio = 1.5;
    s.smoothness.player_sparc = -1.75;
    s.smoothness.expert_ldlj = std::nan("");
    s.bones[Index(Segment::kForearmL)].geodesic_deg = 30.5;
    s.worst_bones = {Segment::kForearmL, Segment::kChest};
    fb.segments.push_back(s);
  }
  auto back = FeedbackFromJson(FeedbackToJson(fb));
  REQUIRE(back.ok());
  CHECK(back->overall.score == Approx(71.5));
  CHECK(back->worst_segment == 2);
  REQUIRE(back->segments.size() == 2);
  CHECK(back->segments[1].pose.geodesic_deg == Approx(24.5));
  CHECK(back->segments[1].timing.tempo_ratio == Approx(1.5));
  CHECK(back->segments[0].smoothness.player_sparc == Approx(-1.75));
  CHECK(std::isnan(back->segments[0].smoothness.expert_ldlj));
  CHECK(back->segments[0].bones[Index(Segment::kForearmL)].geodesic_deg == Approx(30.5));
  CHECK(back->segments[0].worst_bones == std::vector<Segment>{Segment::kForearmL, Segment::kChest});
  CHECK_FALSE(FeedbackFromJson(R"({"segments": [{"index": 1, "worst_bones": ["head"]}]})").ok());
  CHECK_FALSE(FeedbackFromJson(R"([1, 2])").ok());
}

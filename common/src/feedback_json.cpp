#include "emotion/feedback_json.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "emotion/json.h"

namespace emotion {
namespace {

double Num(const JsonValue& v) {
  return v.type() == JsonValue::Type::kNumber ? v.Number()
                                              : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

Result<Feedback> FeedbackFromJson(std::string_view json) {
  auto doc = JsonValue::Parse(json);
  if (!doc.ok()) return doc.status();
  const JsonValue& root = *doc;
  if (root.type() != JsonValue::Type::kObject ||
      root["segments"].type() != JsonValue::Type::kArray) {
    return Status::InvalidArgument("feedback JSON needs an object with a \"segments\" array");
  }
  Feedback fb;
  const JsonValue& o = root["overall"];
  fb.overall.score = Num(o["score"]);
  fb.overall.pose_score = Num(o["pose_score"]);
  fb.overall.timing_score = Num(o["timing_score"]);
  fb.overall.smoothness_score = Num(o["smoothness_score"]);
  const double worst = Num(root["worst_segment"]);
  fb.worst_segment = std::isfinite(worst) && worst >= 0 ? static_cast<std::uint32_t>(worst) : 0;
  for (const JsonValue& js : root["segments"].Array()) {
    SegmentFeedback s;
    const double index = Num(js["index"]);
    if (!std::isfinite(index) || index < 1 || index > kMaxMilestones) {
      return Status::InvalidArgument("feedback segment without a valid \"index\"");
    }
    s.index = static_cast<std::uint32_t>(index);
    s.score = Num(js["score"]);
    s.expert_start_s = Num(js["expert"]["start_s"]);
    s.expert_end_s = Num(js["expert"]["end_s"]);
    s.player_start_s = Num(js["player"]["start_s"]);
    s.player_end_s = Num(js["player"]["end_s"]);
    s.pose.euler_deg = Num(js["pose"]["euler_deg"]);
    s.pose.geodesic_deg = Num(js["pose"]["geodesic_deg"]);
    // Feedback from before issue 25 has no error_deg: its geodesic angle is what it scored.
    s.pose.error_deg =
        js["pose"].Object().count("error_deg") ? Num(js["pose"]["error_deg"]) : s.pose.geodesic_deg;
    s.pose.score = Num(js["pose"]["score"]);
    s.timing.tempo_ratio = Num(js["timing"]["tempo_ratio"]);
    s.timing.wait_s = Num(js["timing"]["wait_s"]);
    s.timing.score = Num(js["timing"]["score"]);
    const JsonValue& sm = js["smoothness"];
    s.smoothness.player_sparc = Num(sm["player_sparc"]);
    s.smoothness.expert_sparc = Num(sm["expert_sparc"]);
    s.smoothness.player_ldlj = Num(sm["player_ldlj"]);
    s.smoothness.expert_ldlj = Num(sm["expert_ldlj"]);
    s.smoothness.score = Num(sm["score"]);
    for (const auto& [name, jb] : js["bones"].Object()) {
      const auto seg = SegmentFromName(name);
      if (!seg)
        return Status::InvalidArgument("feedback names an unknown body segment '" + name + "'");
      BoneFeedback& b = s.bones[Index(*seg)];
      b.geodesic_deg = Num(jb["geodesic_deg"]);
      b.error_deg = jb.Object().count("error_deg") ? Num(jb["error_deg"]) : b.geodesic_deg;
      b.euler_deg = Num(jb["euler_deg"]);
      b.player_sparc = Num(jb["player_sparc"]);
      b.expert_sparc = Num(jb["expert_sparc"]);
      b.player_ldlj = Num(jb["player_ldlj"]);
      b.expert_ldlj = Num(jb["expert_ldlj"]);
    }
    for (const JsonValue& name : js["worst_bones"].Array()) {
      const auto seg = SegmentFromName(name.String());
      if (!seg) {
        return Status::InvalidArgument("feedback names an unknown body segment '" + name.String() +
                                       "'");
      }
      s.worst_bones.push_back(*seg);
    }
    s.skipped = js["skipped"].type() == JsonValue::Type::kBool && js["skipped"].Bool();
    s.gate_tolerance_deg = Num(js["gate_tolerance_deg"]);
    for (const JsonValue& jd : js["deviations"].Array()) {
      const auto seg = SegmentFromName(jd["bone"].String());
      if (!seg) {
        return Status::InvalidArgument("feedback names an unknown body segment '" +
                                       jd["bone"].String() + "'");
      }
      const auto names = AngleNames(*seg);
      const auto angle =
          std::find(names.begin(), names.begin() + static_cast<std::ptrdiff_t>(AngleCount(*seg)),
                    jd["angle"].String());
      const double degrees = Num(jd["degrees"]);
      if (angle == names.begin() + static_cast<std::ptrdiff_t>(AngleCount(*seg)) ||
          !std::isfinite(degrees)) {
        return Status::InvalidArgument("feedback deviation of " + jd["bone"].String() +
                                       " has no valid \"angle\" and \"degrees\"");
      }
      s.deviations.push_back({*seg, static_cast<std::size_t>(angle - names.begin()), degrees});
    }
    fb.segments.push_back(std::move(s));
  }
  return fb;
}

}  // namespace emotion

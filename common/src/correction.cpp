// Joint words for the coach (docs/coach.md, "Words for the player and the therapist").
#include "emotion/correction.h"

#include <cmath>

namespace emotion {
namespace {

// The body part as a player calls it when a joint moves it: the shoulder moves the arm, the hip
// the leg.
std::string Part(Segment s) {
  switch (s) {
    case Segment::kPelvis: return "pelvis";
    case Segment::kChest: return "upper body";
    case Segment::kUpperArmL: return "left arm";
    case Segment::kUpperArmR: return "right arm";
    case Segment::kForearmL: return "left elbow";
    case Segment::kForearmR: return "right elbow";
    case Segment::kThighL: return "left leg";
    case Segment::kThighR: return "right leg";
    case Segment::kShankL: return "left knee";
    case Segment::kShankR: return "right knee";
  }
  return "body";
}

enum class Kind { kPelvis, kTrunk, kShoulder, kHinge, kHip };

Kind KindOf(Segment s) {
  switch (s) {
    case Segment::kPelvis: return Kind::kPelvis;
    case Segment::kChest: return Kind::kTrunk;
    case Segment::kUpperArmL:
    case Segment::kUpperArmR: return Kind::kShoulder;
    case Segment::kThighL:
    case Segment::kThighR: return Kind::kHip;
    default: return Kind::kHinge;
  }
}

// How to say a deviation, for each sign of (player - target): the state ("N degrees low") and
// the movement that undoes it ("raise"). `%p` is the body part, `%n` the number of degrees.
struct Phrase {
  const char* below_state;  // player's angle smaller than the target's
  const char* below_do;
  const char* above_state;
  const char* above_do;
};

Phrase PhraseFor(Segment s, std::size_t angle) {
  switch (KindOf(s)) {
    case Kind::kPelvis:
      if (angle == 0) return {"%p %n degrees too upright", "tip your %p forward about %n degrees",
                              "%p tipped %n degrees too far forward", "tip your %p back about %n degrees"};
      return {"%p leaning %n degrees to the right", "lean your %p to the left about %n degrees",
              "%p leaning %n degrees to the left", "lean your %p to the right about %n degrees"};
    case Kind::kTrunk:
      if (angle == 0) return {"%p %n degrees too far back", "bend your %p forward about %n degrees",
                              "%p %n degrees too far forward", "bring your %p back about %n degrees"};
      if (angle == 1) return {"%p leaning %n degrees to the right", "lean your %p to the left about %n degrees",
                              "%p leaning %n degrees to the left", "lean your %p to the right about %n degrees"};
      return {"%p turned %n degrees to the right", "turn your %p to the left about %n degrees",
              "%p turned %n degrees to the left", "turn your %p to the right about %n degrees"};
    case Kind::kShoulder:
      if (angle == 0) return {"%p %n degrees low", "raise your %p about %n degrees",
                              "%p %n degrees high", "lower your %p about %n degrees"};
      if (angle == 1) return {"%p %n degrees too far back", "bring your %p forward about %n degrees",
                              "%p %n degrees too far forward", "bring your %p back about %n degrees"};
      return {"%p turned %n degrees outward", "turn your %p inward about %n degrees",
              "%p turned %n degrees inward", "turn your %p outward about %n degrees"};
    case Kind::kHip:
      if (angle == 0) return {"%p %n degrees too far back", "bring your %p forward about %n degrees",
                              "%p %n degrees too far forward", "bring your %p back about %n degrees"};
      if (angle == 1) return {"%p %n degrees too far in", "move your %p out about %n degrees",
                              "%p %n degrees too far out", "move your %p in about %n degrees"};
      return {"%p turned %n degrees outward", "turn your %p inward about %n degrees",
              "%p turned %n degrees inward", "turn your %p outward about %n degrees"};
    case Kind::kHinge:
      return {"%p %n degrees too straight", "bend your %p about %n degrees more",
              "%p bent %n degrees too far", "straighten your %p about %n degrees"};
  }
  return {"%p %n degrees off", "move your %p about %n degrees", "%p %n degrees off",
          "move your %p about %n degrees"};
}

std::string Fill(const char* pattern, const std::string& part, long degrees) {
  std::string out;
  for (const char* c = pattern; *c != '\0'; ++c) {
    if (c[0] == '%' && c[1] == 'p') {
      out += part;
      ++c;
    } else if (c[0] == '%' && c[1] == 'n') {
      out += std::to_string(degrees);
      ++c;
    } else {
      out += *c;
    }
  }
  return out;
}

// The pelvis's global orientation, aligned as the gate compares it; the others' relative ones.
Pose Compared(const Pose& player_relative, const Pose& target_relative) {
  Pose p = player_relative;
  p[Index(Segment::kPelvis)] =
      RotZDeg(AligningHeadingDeg(player_relative[Index(Segment::kPelvis)],
                                 target_relative[Index(Segment::kPelvis)])) *
      player_relative[Index(Segment::kPelvis)];
  return p;
}

std::vector<JointDeviation> SegmentDeviations(Segment s, const Quat& player, const Quat& target) {
  const JointAngles p = JointAnglesOf(s, player);
  const JointAngles t = JointAnglesOf(s, target);
  std::vector<JointDeviation> out;
  const std::size_t count = s == Segment::kPelvis ? 2 : AngleCount(s);  // the turn is the heading
  for (std::size_t a = 0; a < count; ++a) {
    double d = AngleDifferenceDeg(p[a], t[a]);
    if (KindOf(s) == Kind::kShoulder && a == 1) d *= std::sin(t[0] * kRadPerDeg);
    if (KindOf(s) == Kind::kShoulder && a == 2) {
      // The arm's turn about itself once it points where the target's does: the rotation angle
      // of JointAngles also changes when the arm only swings (MoveJoint), which is no turn.
      const Vec3 bone = BoneDirection(s);
      const Quat swung = RotationBetween(Rotate(player, bone), Rotate(target, bone)) * player;
      const Quat rest = Inverse(target) * swung;  // about the bone's own axis, +Y or -Y
      const double twist = 2.0 * std::atan2(glm::dot(Vec3(rest.x, rest.y, rest.z), bone), rest.w) * kDegPerRad;
      // Positive rotation is internal on both sides (the right side mirrored).
      d = AngleDifferenceDeg(s == Segment::kUpperArmL ? twist : -twist, 0.0);
    }
    out.push_back({s, a, d});
  }
  return out;
}

}  // namespace

std::vector<JointDeviation> JointDeviations(const Pose& player_relative, const Pose& target_relative) {
  const Pose player = Compared(player_relative, target_relative);
  std::vector<JointDeviation> out;
  for (Segment s : kAllSegments) {
    const auto d = SegmentDeviations(s, player[Index(s)], target_relative[Index(s)]);
    out.insert(out.end(), d.begin(), d.end());
  }
  return out;
}

std::optional<JointDeviation> MainCorrection(const Pose& player_relative, const Pose& target_relative,
                                             const std::array<SegmentError, kSegmentCount>& errors) {
  // The segments out of tolerance and every segment they hang from.
  std::array<bool, kSegmentCount> candidate{};
  bool any = false;
  for (Segment s : kAllSegments) {
    const SegmentError& e = errors[Index(s)];
    if (!e.weighed || e.within) continue;
    any = true;
    for (std::optional<Segment> up = s; up; up = Parent(*up)) candidate[Index(*up)] = true;
  }
  if (!any) return std::nullopt;

  const Pose player = Compared(player_relative, target_relative);
  std::optional<Segment> worst;
  double worst_deg = -1;
  for (Segment s : kAllSegments) {  // parents first: a tie goes to the parent
    if (!candidate[Index(s)]) continue;
    const double own = GeodesicAngleDeg(player[Index(s)], target_relative[Index(s)]);
    if (own > worst_deg) {
      worst_deg = own;
      worst = s;
    }
  }
  std::optional<JointDeviation> best;
  for (const JointDeviation& d : SegmentDeviations(*worst, player[Index(*worst)], target_relative[Index(*worst)])) {
    if (!best || std::abs(d.degrees) > std::abs(best->degrees)) best = d;
  }
  return best;
}

std::string CorrectionInstruction(const JointDeviation& d) {
  const Phrase phrase = PhraseFor(d.segment, d.angle);
  const long rounded = std::max(1L, std::lround(std::abs(d.degrees) / 5.0)) * 5;
  return Fill(d.degrees < 0 ? phrase.below_do : phrase.above_do, Part(d.segment), rounded);
}

std::string DeviationText(const JointDeviation& d) {
  const Phrase phrase = PhraseFor(d.segment, d.angle);
  return Fill(d.degrees < 0 ? phrase.below_state : phrase.above_state, Part(d.segment),
              std::lround(std::abs(d.degrees)));
}

}  // namespace emotion

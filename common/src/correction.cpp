// Joint words for the coach (docs/coach.md, "Words for the player and the therapist").
#include "emotion/correction.h"

#include <cmath>
#include <optional>

namespace emotion {
namespace {

// The body part as a player calls it when a joint moves it: the shoulder moves the arm, the hip
// the leg.
std::string Part(Segment s) {
  switch (s) {
    case Segment::kPelvis:
      return "pelvis";
    case Segment::kChest:
      return "upper body";
    case Segment::kUpperArmL:
      return "left arm";
    case Segment::kUpperArmR:
      return "right arm";
    case Segment::kForearmL:
      return "left elbow";
    case Segment::kForearmR:
      return "right elbow";
    case Segment::kThighL:
      return "left leg";
    case Segment::kThighR:
      return "right leg";
    case Segment::kShankL:
      return "left knee";
    case Segment::kShankR:
      return "right knee";
  }
  return "body";
}

enum class Kind { kPelvis, kTrunk, kShoulder, kHinge, kHip };

Kind KindOf(Segment s) {
  switch (s) {
    case Segment::kPelvis:
      return Kind::kPelvis;
    case Segment::kChest:
      return Kind::kTrunk;
    case Segment::kUpperArmL:
    case Segment::kUpperArmR:
      return Kind::kShoulder;
    case Segment::kThighL:
    case Segment::kThighR:
      return Kind::kHip;
    default:
      return Kind::kHinge;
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
      if (angle == 0)
        return {"%p %n degrees too upright", "tip your %p forward about %n degrees",
                "%p tipped %n degrees too far forward", "tip your %p back about %n degrees"};
      return {"%p leaning %n degrees to the right", "lean your %p to the left about %n degrees",
              "%p leaning %n degrees to the left", "lean your %p to the right about %n degrees"};
    case Kind::kTrunk:
      if (angle == 0)
        return {"%p %n degrees too far back", "bend your %p forward about %n degrees",
                "%p %n degrees too far forward", "bring your %p back about %n degrees"};
      if (angle == 1)
        return {"%p leaning %n degrees to the right", "lean your %p to the left about %n degrees",
                "%p leaning %n degrees to the left", "lean your %p to the right about %n degrees"};
      return {"%p turned %n degrees to the right", "turn your %p to the left about %n degrees",
              "%p turned %n degrees to the left", "turn your %p to the right about %n degrees"};
    case Kind::kShoulder:
      if (angle == 0)
        return {"%p %n degrees low", "raise your %p about %n degrees", "%p %n degrees high",
                "lower your %p about %n degrees"};
      if (angle == 1)
        return {"%p %n degrees too far back", "bring your %p forward about %n degrees",
                "%p %n degrees too far forward", "bring your %p back about %n degrees"};
      return {"%p turned %n degrees outward", "turn your %p inward about %n degrees",
              "%p turned %n degrees inward", "turn your %p outward about %n degrees"};
    case Kind::kHip:
      if (angle == 0)
        return {"%p %n degrees too far back", "bring your %p forward about %n degrees",
                "%p %n degrees too far forward", "bring your %p back about %n degrees"};
      if (angle == 1)
        return {"%p %n degrees too far in", "move your %p out about %n degrees",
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

bool IsRightSide(Segment s) { return Mirror(s) != s && Mirror(s) < s; }

// Seen from the left side: a right segment's orientations are mirrored first (conventions §6), so
// that one set of formulas serves both and the same angles mean the same movement.
Quat LeftSide(Segment s, const Quat& q) { return IsRightSide(s) ? MirrorRotation(q) : q; }

// How a deviation that is a turn is read and undone (left side). The difference D between player
// P and target T is seen in `frame` F, D = F^-1 P T^-1 F (for a bone's direction only its swing,
// the shortest arc from where T points the bone to where P does); the deviation is `sign` times
// the component of D's rotation vector along `axis`, and turning P about F·axis undoes it. The
// frames have no singularity in any pose a routine holds (docs/coach.md, "Words").
struct TurnAxis {
  Quat frame = Identity();
  Vec3 axis{0, 0, 0};
  double sign = 1;
  bool bone_direction = false;  // a shoulder's or hip's direction: D is the swing alone
};

// Nothing for a limb's rotation about itself and for the hinges, which are not read this way.
std::optional<TurnAxis> TurnAxisOf(Segment left, std::size_t angle, const Quat& target) {
  switch (KindOf(left)) {
    case Kind::kPelvis:  // the world's axes turned to the target's heading: tilt, lean
      return TurnAxis{RotZDeg(TwistHeadingDeg(target)), angle == 0 ? Vec3(0, 1, 0) : Vec3(1, 0, 0),
                      angle == 0 ? 1.0 : -1.0};
    case Kind::kTrunk:  // the target chest's own axes: flexion, side bend, rotation
      return TurnAxis{target,
                      angle == 0   ? Vec3(0, 1, 0)
                      : angle == 1 ? Vec3(1, 0, 0)
                                   : Vec3(0, 0, 1),
                      angle == 1 ? -1.0 : 1.0};
    case Kind::kShoulder:
    case Kind::kHip: {
      if (angle == 2) return std::nullopt;
      // The direction in which the angle grows at the target's direction t; turning t about
      // t x grows moves it that way.
      const Vec3 t = Rotate(target, BoneDirection(left));
      const JointAngles a = JointAnglesOf(left, target);
      Vec3 grows;
      if (KindOf(left) == Kind::kShoulder) {
        const double e = a[0] * kRadPerDeg, p = a[1] * kRadPerDeg;
        grows = angle == 0 ? Vec3(std::cos(e) * std::sin(p), std::cos(e) * std::cos(p), std::sin(e))
                           : Vec3(std::cos(p), -std::sin(p), 0.0);
      } else {
        const double f = a[0] * kRadPerDeg, b = a[1] * kRadPerDeg;
        grows = angle == 0
                    ? Vec3(std::cos(f), 0.0, std::sin(f))
                    : Vec3(-std::sin(f) * std::sin(b), std::cos(b), std::cos(f) * std::sin(b));
      }
      return TurnAxis{Identity(), glm::normalize(glm::cross(t, grows)), 1.0, true};
    }
    case Kind::kHinge:
      return std::nullopt;
  }
  return std::nullopt;
}

Segment LeftOf(Segment s) { return IsRightSide(s) ? Mirror(s) : s; }

double ReadTurn(const TurnAxis& how, Segment left, const Quat& player, const Quat& target) {
  Quat d;
  if (how.bone_direction) {
    const Vec3 bone = BoneDirection(left);
    d = RotationBetween(Rotate(target, bone), Rotate(player, bone));
  } else {
    d = Inverse(how.frame) * player * Inverse(target) * how.frame;
  }
  return how.sign * glm::dot(RotationVectorDeg(d), how.axis);
}

}  // namespace

std::vector<JointDeviation> SegmentDeviations(Segment s, const Quat& player_in,
                                              const Quat& target_in) {
  const Segment left = LeftOf(s);
  const Quat player = LeftSide(s, glm::normalize(player_in));
  const Quat target = LeftSide(s, glm::normalize(target_in));
  std::vector<JointDeviation> out;
  const std::size_t count = s == Segment::kPelvis ? 2 : AngleCount(s);  // the turn is the heading
  for (std::size_t a = 0; a < count; ++a) {
    double degrees;
    if (const auto how = TurnAxisOf(left, a, target)) {
      degrees = ReadTurn(*how, left, player, target);
    } else if (KindOf(left) == Kind::kHinge) {
      degrees = AngleDifferenceDeg(JointAnglesOf(left, player)[0], JointAnglesOf(left, target)[0]);
    } else {
      // The turn about the bone once it points where the target's does: the twist of
      // conventions §10, positive internal (docs/routine-format.md).
      degrees = SwingTwistDeg(left, player, target).twist_deg;
    }
    out.push_back({s, a, degrees});
  }
  return out;
}

std::vector<JointDeviation> JointDeviations(const Pose& player_relative,
                                            const Pose& target_relative) {
  const Pose player = Compared(player_relative, target_relative);
  std::vector<JointDeviation> out;
  for (Segment s : kAllSegments) {
    const auto d = SegmentDeviations(s, player[Index(s)], target_relative[Index(s)]);
    out.insert(out.end(), d.begin(), d.end());
  }
  return out;
}

std::optional<JointDeviation> MainCorrection(
    const Pose& player_relative, const Pose& target_relative,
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
  for (const JointDeviation& d :
       SegmentDeviations(*worst, player[Index(*worst)], target_relative[Index(*worst)])) {
    if (!best || std::abs(d.degrees) > std::abs(best->degrees)) best = d;
  }
  return best;
}

Quat FollowCorrection(const Quat& player_in, const Quat& target_in, const JointDeviation& d) {
  const Segment left = LeftOf(d.segment);
  const Quat player = LeftSide(d.segment, glm::normalize(player_in));
  const Quat target = LeftSide(d.segment, glm::normalize(target_in));
  Quat moved;
  if (const auto how = TurnAxisOf(left, d.angle, target)) {
    moved =
        how->frame * AxisAngleDeg(how->axis, -how->sign * d.degrees) * Inverse(how->frame) * player;
  } else if (KindOf(left) == Kind::kHinge) {
    moved = MoveJoint(left, player, 0, -d.degrees);
  } else {
    moved = player * AxisAngleDeg(BoneDirection(left), -d.degrees);
  }
  return LeftSide(d.segment, glm::normalize(moved));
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

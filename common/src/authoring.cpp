#include "emotion/authoring.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "emotion/gate.h"
#include "emotion/routine_text.h"

namespace emotion {
namespace {

// The alignment's prices, in degrees of weighted mean pose error (docs/routine-format.md, "A
// routine from a recording"): a hold left unmatched costs kPauseCostDeg, a milestone not found
// kNotFoundCostDeg, so a hold matches a milestone only when its error is below their sum.
constexpr double kPauseCostDeg = 20.0;
constexpr double kNotFoundCostDeg = 25.0;

// A routine file's bounds on times (docs/routine-format.md, "Errors"), and the shortest move it
// says (it wants move_s above 0).
constexpr double kMaxFileSeconds = 60.0;
constexpr double kMinMoveS = 0.01;

std::string Fixed(double v, int decimals) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

struct PoseError {
  double mean_deg = 0;
  double worst_deg = 0;
  Segment worst = Segment::kPelvis;
};

// The weighted mean of the worn, weighed segments' errors (PoseErrorsDeg), and the worst.
PoseError ErrorTo(const Pose& player, const Milestone& target, SegmentSet worn) {
  const auto errors = PoseErrorsDeg(player, target.pose);
  PoseError e;
  double sum = 0, weights = 0;
  for (Segment s : kAllSegments) {
    const double w = target.gate.weights[Index(s)];
    if (!worn.Has(s) || w <= 0) continue;
    sum += w * errors[Index(s)];
    weights += w;
    if (errors[Index(s)] > e.worst_deg) {
      e.worst_deg = errors[Index(s)];
      e.worst = s;
    }
  }
  // A milestone that weighs nothing worn cannot be told from any pose: it never matches.
  e.mean_deg = weights > 0 ? sum / weights : std::numeric_limits<double>::infinity();
  return e;
}

// Which hold matched which milestone of `like` (index into like.milestones, or -1): the
// order-preserving alignment of least cost, a match costing its pose error, an unmatched hold
// kPauseCostDeg, a milestone not found kNotFoundCostDeg.
std::vector<long> AlignHolds(const std::vector<std::vector<PoseError>>& error,
                             std::size_t milestones) {
  const std::size_t holds = error.size();
  const std::size_t width = milestones + 1;
  std::vector<double> cost((holds + 1) * width, 0.0);
  enum Step : unsigned char { kMatch, kPause, kNotFound };
  std::vector<unsigned char> step((holds + 1) * width, kMatch);
  for (std::size_t i = 0; i <= holds; ++i) {
    for (std::size_t j = 0; j <= milestones; ++j) {
      if (i == 0 && j == 0) continue;
      double best = std::numeric_limits<double>::infinity();
      unsigned char how = kMatch;
      if (i > 0 && j > 0) best = cost[(i - 1) * width + j - 1] + error[i - 1][j - 1].mean_deg;
      if (i > 0 && cost[(i - 1) * width + j] + kPauseCostDeg < best) {
        best = cost[(i - 1) * width + j] + kPauseCostDeg;
        how = kPause;
      }
      if (j > 0 && cost[i * width + j - 1] + kNotFoundCostDeg < best) {
        best = cost[i * width + j - 1] + kNotFoundCostDeg;
        how = kNotFound;
      }
      cost[i * width + j] = best;
      step[i * width + j] = how;
    }
  }
  std::vector<long> matched(holds, -1);
  for (std::size_t i = holds, j = milestones; i > 0 || j > 0;) {
    switch (step[i * width + j]) {
      case kMatch:
        matched[--i] = static_cast<long>(--j);
        break;
      case kPause:
        --i;
        break;
      default:
        --j;
        break;
    }
  }
  return matched;
}

// The times of a routine from its recording, so that MakeExpertTake of the file puts each
// milestone where the recording has it: a hold there is the frames from the milestone frame to
// the hold's last, a move the frames after the hold before it up to the milestone frame (the
// expert take's frame counting, ExpertTakeFrames), and the start hold the frames from the cut's
// first to the start hold's last.
void TimesFromRecording(const Take& take, const std::vector<const Hold*>& milestones,
                        double start_s, const Hold* start, Routine& routine) {
  const double dt = 1.0 / routine.rate_hz;
  routine.start_hold_s =
      start != nullptr ? std::clamp(start->to_s - start_s + dt, 0.0, kMaxFileSeconds) : 0.0;
  double previous_last_s = start != nullptr ? start->to_s : start_s;
  for (std::size_t k = 0; k < milestones.size(); ++k) {
    const double at_s = take.frames[milestones[k]->frame].time_s;
    Milestone& m = routine.milestones[k];
    m.move_s = std::clamp(at_s - previous_last_s, kMinMoveS, kMaxFileSeconds);
    m.hold_s = std::clamp(milestones[k]->to_s - at_s + dt, 0.0, kMaxFileSeconds);
    previous_last_s = milestones[k]->to_s;
  }
}

// The frame whose time is nearest `t_s` (frames in time order).
std::size_t NearestFrame(const Take& take, double t_s) {
  const auto after = std::lower_bound(take.frames.begin(), take.frames.end(), t_s,
                                      [](const Frame& f, double t) { return f.time_s < t; });
  if (after == take.frames.begin()) return 0;
  if (after == take.frames.end()) return take.frames.size() - 1;
  const auto before = after - 1;
  return static_cast<std::size_t>((t_s - before->time_s <= after->time_s - t_s ? before : after) -
                                  take.frames.begin());
}

// What a placed milestone says, checked as ParseRoutine checks a file (docs/routine-format.md),
// with the milestone named instead of a line.
Status CheckWords(const Milestone& m, std::size_t number) {
  const std::string who = "milestone " + std::to_string(number) +
                          (m.id.empty() ? std::string() : " (" + m.id.substr(0, 64) + ")");
  if (!ValidRoutineId(m.id)) {
    return Status::InvalidArgument(
        who + ": the id wants 1 to 64 of lowercase letters, digits, '-' and '_'");
  }
  const std::pair<const char*, const std::string*> texts[] = {{"the title", &m.title},
                                                              {"the spoken text", &m.instruction},
                                                              {"the praise", &m.encouragement}};
  for (const auto& [what, text] : texts) {
    if (text->size() > 500)
      return Status::InvalidArgument(who + ": " + what + " is over 500 bytes");
  }
  const GateConfig& g = m.gate;
  struct Bound {
    const char* what;
    double value, low, high;
    bool low_open;
  };
  const Bound bounds[] = {
      {"the tolerance (degrees)", g.tolerance_deg, 0, 180, true},
      {"the gate's hold (seconds)", g.hold_s, 0, 60, false},
      {"assist after (seconds)", g.assist_after_s, 0, 3600, false},
      {"the widening step (degrees)", g.widen_step_deg, 0, 180, false},
      {"the widest tolerance (degrees)", g.widen_max_deg, 0, 180, false},
      {"skip after (seconds)", g.skip_after_s, 0, 3600, false},
  };
  for (const Bound& b : bounds) {
    const bool in = std::isfinite(b.value) && (b.low_open ? b.value > b.low : b.value >= b.low) &&
                    b.value <= b.high;
    if (!in) {
      return Status::InvalidArgument(who + ": " + b.what + " must be " +
                                     (b.low_open ? "above " : "from ") + Fixed(b.low, 0) +
                                     (b.low_open ? " and at most " : " to ") + Fixed(b.high, 0) +
                                     ", not " + Fixed(b.value, 2));
    }
  }
  for (Segment s : kAllSegments) {
    const double w = g.weights[Index(s)];
    if (!std::isfinite(w) || w < 0 || w > 100) {
      return Status::InvalidArgument(who + ": the weight of " + std::string(SegmentName(s)) +
                                     " must be from 0 to 100");
    }
  }
  return Status::Ok();
}

// The hold the expert makes at `frame`: from it to the last still frame of the hold around it
// (FindHolds' `holds`), ending before `before` (the next milestone's frame); just the frame
// when the body is moving there.
Hold HoldAt(const Take& take, const std::vector<HoldUse>& holds, std::size_t frame,
            std::size_t before) {
  Hold h;
  h.first = h.last = h.frame = frame;
  for (const HoldUse& use : holds) {
    if (use.hold.first <= frame && frame <= use.hold.last) {
      h.last = std::max(frame, std::min(use.hold.last, before - 1));
      h.speed_deg_per_s = use.hold.speed_deg_per_s;
    }
  }
  h.from_s = take.frames[h.first].time_s;
  h.to_s = take.frames[h.last].time_s;
  return h;
}

// The rest of making a routine once its milestones' holds are chosen (AuthorRoutine,
// RoutineFromDraft): unworn segments unweighed, the expert take cut from the start pose to the end
// of the last hold with a marker on each milestone frame, the poses and times the recording's,
// the file written and read back, and how far its poses are from the recording's. Without a
// start hold the cut begins at from_s and the expert does not hold the start pose.
Status Finish(const Take& take, const Hold* start, double from_s,
              const std::vector<const Hold*>& milestone_holds, AuthoredRoutine& out) {
  const SegmentSet worn = take.info.worn;
  Routine& routine = out.routine;
  for (Milestone& m : routine.milestones) {
    for (Segment s : kAllSegments) {
      if (!worn.Has(s)) m.gate.weights[Index(s)] = 0;
    }
  }

  // The cut: from the start pose (the start hold's milestone frame, else from_s) to the end of
  // the last milestone's hold; no more of a long start hold than the file can say.
  out.from_s = from_s;
  if (start != nullptr) {
    out.from_s = std::max(take.frames[start->frame].time_s, start->to_s - kMaxFileSeconds);
  }
  out.to_s = milestone_holds.back()->to_s;
  std::vector<double> marks;
  for (const Hold* h : milestone_holds) marks.push_back(take.frames[h->frame].time_s);
  auto expert = TakeExcerpt(take, out.from_s, out.to_s, marks);
  if (!expert.ok()) return expert.status();
  out.expert = std::move(*expert);
  out.expert.info.routine = routine.id;
  out.expert.info.gate.clear();
  routine.start_pose = out.expert.frames.front().pose;
  for (std::size_t k = 0; k < milestone_holds.size(); ++k) {
    routine.milestones[k].pose = take.frames[milestone_holds[k]->frame].pose;
  }
  TimesFromRecording(take, milestone_holds, out.from_s, start, routine);

  out.text = RoutineToText(routine);
  auto parsed = ParseRoutine(out.text, routine.id + ".routine");
  if (!parsed.ok()) return parsed.status().WithContext("the authored routine");
  for (std::size_t k = 0; k < routine.milestones.size(); ++k) {
    const Milestone& m = routine.milestones[k];
    const Pose exact = ToGlobal(m.pose);
    const Pose written = ToGlobal(parsed->milestones[k].pose);
    const auto gate_errors = PoseErrorsDeg(m.pose, parsed->milestones[k].pose);
    AuthoredRoutine::FilePoseMiss miss{m.number, Segment::kPelvis, 0.0};
    for (Segment s : kAllSegments) {
      if (!worn.Has(s)) continue;
      out.file_pose_error_deg =
          std::max(out.file_pose_error_deg, GeodesicAngleDeg(exact[Index(s)], written[Index(s)]));
      if (m.gate.weights[Index(s)] > 0 && gate_errors[Index(s)] > miss.error_deg) {
        miss.segment = s;
        miss.error_deg = gate_errors[Index(s)];
      }
    }
    if (miss.error_deg > m.gate.tolerance_deg / 2) out.file_pose_misses.push_back(miss);
  }
  return Status::Ok();
}

}  // namespace

std::vector<double> BodySpeedsDegPerS(const Take& take, double window_s) {
  const std::size_t n = take.frames.size();
  std::vector<double> speeds(n, 0.0);
  if (n < 2) return speeds;
  std::vector<Pose> global(n);
  for (std::size_t i = 0; i < n; ++i) global[i] = ToGlobal(take.frames[i].pose);
  const double half = std::max(window_s, 0.0) / 2.0;
  std::size_t lo = 0, hi = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = take.frames[i].time_s;
    while (lo < i && take.frames[lo].time_s < t - half) ++lo;
    if (hi < i) hi = i;
    while (hi + 1 < n && take.frames[hi + 1].time_s <= t + half) ++hi;
    // A window narrower than a frame (or frames at one time) reaches to the neighbours.
    std::size_t a = lo, b = hi;
    if (take.frames[b].time_s <= take.frames[a].time_s) {
      while (a > 0 && take.frames[a].time_s >= t) --a;
      while (b + 1 < n && take.frames[b].time_s <= t) ++b;
    }
    const double dt = take.frames[b].time_s - take.frames[a].time_s;
    if (dt <= 0) continue;
    double fastest = 0;
    for (Segment s : kAllSegments) {
      if (!take.info.worn.Has(s)) continue;
      fastest = std::max(fastest, GeodesicAngleDeg(global[a][Index(s)], global[b][Index(s)]) / dt);
    }
    speeds[i] = fastest;
  }
  return speeds;
}

std::vector<Hold> FindHolds(const Take& take, const StillnessOptions& options) {
  return FindHolds(take, BodySpeedsDegPerS(take, options.window_s), options);
}

std::vector<Hold> FindHolds(const Take& take, const std::vector<double>& speeds,
                            const StillnessOptions& options) {
  std::vector<Hold> holds;
  const std::size_t n = take.frames.size();
  if (speeds.size() != n) return holds;  // not this take's speeds
  for (std::size_t i = 0; i < n;) {
    if (!(speeds[i] < options.still_deg_per_s)) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 < n && speeds[j + 1] < options.still_deg_per_s) ++j;
    Hold h;
    h.first = i;
    h.last = j;
    h.from_s = take.frames[i].time_s;
    h.to_s = take.frames[j].time_s;
    if (h.DurationS() >= options.min_hold_s) {
      // The middle of the stillest part: the run around the stillest frame where the speed stays
      // below halfway from the lowest to the threshold.
      std::size_t stillest = i;
      for (std::size_t k = i; k <= j; ++k) {
        if (speeds[k] < speeds[stillest]) stillest = k;
      }
      const double calm = (speeds[stillest] + options.still_deg_per_s) / 2.0;
      std::size_t a = stillest, b = stillest;
      while (a > i && speeds[a - 1] < calm) --a;
      while (b < j && speeds[b + 1] < calm) ++b;
      const double middle_s = (take.frames[a].time_s + take.frames[b].time_s) / 2.0;
      h.frame = a;
      while (h.frame < b && std::abs(take.frames[h.frame + 1].time_s - middle_s) <=
                                std::abs(take.frames[h.frame].time_s - middle_s)) {
        ++h.frame;
      }
      h.speed_deg_per_s = speeds[h.frame];
      holds.push_back(h);
    }
    i = j + 1;
  }
  return holds;
}

Result<AuthoredRoutine> AuthorRoutine(const Take& take, const AuthoringOptions& options) {
  if (take.frames.size() < 2) return Status::InvalidArgument("the take has fewer than two frames");
  const StillnessOptions& still = options.stillness;
  if (!(still.still_deg_per_s > 0) || !(still.min_hold_s >= 0) || !(still.window_s >= 0)) {
    return Status::InvalidArgument(
        "the stillness threshold must be above 0 deg/s, the hold and window at least 0 s");
  }
  AuthoredRoutine out;
  for (const Hold& h : FindHolds(take, still)) out.holds.push_back(HoldUse{h});
  if (out.holds.empty()) {
    const std::vector<double> speeds = BodySpeedsDegPerS(take, still.window_s);
    const auto slowest = std::min_element(speeds.begin(), speeds.end());
    return Status::NotFound(
        "no holds found: the body is never still (every worn segment slower than " +
        Fixed(still.still_deg_per_s, 0) + " deg/s) for " + Fixed(still.min_hold_s, 2) +
        " s; it is slowest, " + Fixed(*slowest, 0) + " deg/s, at " +
        Fixed(take.frames[static_cast<std::size_t>(slowest - speeds.begin())].time_s, 2) +
        " s (try a higher --still or a shorter --min-hold)");
  }
  const SegmentSet worn = take.info.worn;
  Routine& routine = out.routine;
  routine.id = options.id;
  routine.title = options.title.empty() ? options.id : options.title;
  routine.rate_hz = take.info.rate_hz;

  std::vector<const Hold*> milestone_holds;
  HoldUse* start = nullptr;
  if (options.like == nullptr) {
    // A hold at the first frame is where the person stood ready before they began.
    const bool stood_ready = out.holds.size() > 1 && out.holds.front().hold.first == 0;
    for (std::size_t i = 0; i < out.holds.size(); ++i) {
      HoldUse& use = out.holds[i];
      if (i == 0 && stood_ready) {
        use.role = HoldUse::Role::kStart;
        start = &use;
        continue;
      }
      Milestone m;
      m.number = static_cast<std::uint32_t>(routine.milestones.size() + 1);
      m.id = "pose-" + std::to_string(m.number);
      m.title = "Pose " + std::to_string(m.number);
      // Never a longer hold than the recording's own, which the player is shown.
      m.gate.hold_s =
          std::min(m.gate.hold_s, std::floor(use.hold.DurationS() * 10.0 + 1e-6) / 10.0);
      use.role = HoldUse::Role::kMilestone;
      use.milestone = m.number;
      routine.milestones.push_back(std::move(m));
      milestone_holds.push_back(&use.hold);
    }
  } else {
    const Routine& like = *options.like;
    if (like.milestones.empty())
      return Status::InvalidArgument("routine " + like.id + " has no milestones");
    // The alignment keeps a cell per hold and milestone: bounded, whatever the take and routine.
    constexpr std::size_t kMaxAlignmentCells = 20'000'000;
    if (out.holds.size() * like.milestones.size() > kMaxAlignmentCells) {
      return Status::InvalidArgument(std::to_string(out.holds.size()) + " holds against the " +
                                     std::to_string(like.milestones.size()) + " milestones of " +
                                     like.id +
                                     " are too many to align: raise --min-hold or lower --still");
    }
    std::vector<std::vector<PoseError>> error(out.holds.size());
    for (std::size_t i = 0; i < out.holds.size(); ++i) {
      const Pose& pose = take.frames[out.holds[i].hold.frame].pose;
      for (const Milestone& m : like.milestones) error[i].push_back(ErrorTo(pose, m, worn));
    }
    const std::vector<long> matched = AlignHolds(error, like.milestones.size());
    std::vector<bool> found(like.milestones.size(), false);
    for (std::size_t i = 0; i < out.holds.size(); ++i) {
      HoldUse& use = out.holds[i];
      std::size_t j = 0;
      if (matched[i] >= 0) {
        j = static_cast<std::size_t>(matched[i]);
        found[j] = true;
        Milestone m = like.milestones[j];
        m.number = static_cast<std::uint32_t>(routine.milestones.size() + 1);
        use.role = HoldUse::Role::kMilestone;
        use.milestone = m.number;
        routine.milestones.push_back(std::move(m));
        milestone_holds.push_back(&use.hold);
      } else {
        for (std::size_t k = 1; k < error[i].size(); ++k) {
          if (error[i][k].mean_deg < error[i][j].mean_deg) j = k;
        }
        if (milestone_holds.empty()) start = &use;  // the last pause before milestone 1
      }
      use.like_milestone = static_cast<std::uint32_t>(j + 1);
      use.error_deg = error[i][j].mean_deg;
      use.worst_error_deg = error[i][j].worst_deg;
      use.worst_segment = error[i][j].worst;
    }
    if (routine.milestones.empty()) {
      return Status::NotFound("none of the " + std::to_string(out.holds.size()) +
                              " holds found is like a milestone of " + like.id +
                              " (see the report: each hold's nearest milestone and its error)");
    }
    for (std::size_t j = 0; j < found.size(); ++j) {
      if (!found[j]) out.not_found.push_back(static_cast<std::uint32_t>(j + 1));
    }
    if (start != nullptr) start->role = HoldUse::Role::kStart;
  }
  if (Status s = Finish(take, start != nullptr ? &start->hold : nullptr, take.frames.front().time_s,
                        milestone_holds, out);
      !s.ok()) {
    return s;
  }
  return out;
}

Result<AuthoredRoutine> RoutineFromDraft(const Take& take, const RoutineDraft& draft) {
  if (take.frames.size() < 2) return Status::InvalidArgument("the take has fewer than two frames");
  const std::size_t n = draft.milestones.size();
  if (n == 0) return Status::InvalidArgument("a routine needs at least one milestone");
  if (n > kMaxDraftMilestones) {
    return Status::InvalidArgument(std::to_string(n) + " milestones are more than the " +
                                   std::to_string(kMaxDraftMilestones) +
                                   " a routine laid out on a take may have");
  }
  if (!ValidRoutineId(draft.id)) {
    return Status::InvalidArgument(
        "the routine's id wants 1 to 64 of lowercase letters, digits, '-' and '_'");
  }
  if (draft.title.size() > 500) return Status::InvalidArgument("the title is over 500 bytes");
  const StillnessOptions& still = draft.stillness;
  if (!(still.still_deg_per_s > 0) || !(still.min_hold_s >= 0) || !(still.window_s >= 0)) {
    return Status::InvalidArgument(
        "the stillness threshold must be above 0 deg/s, the hold and window at least 0 s");
  }
  const double first_s = take.frames.front().time_s, last_s = take.frames.back().time_s;
  const std::string span =
      " (the take runs from " + Fixed(first_s, 2) + " to " + Fixed(last_s, 2) + " s)";
  auto inside = [&](double t) { return std::isfinite(t) && t >= first_s && t <= last_s; };
  if (!inside(draft.start_s)) {
    return Status::InvalidArgument("the start at " + Fixed(draft.start_s, 2) +
                                   " s is outside the take" + span);
  }
  std::vector<std::size_t> frames;
  for (std::size_t k = 0; k < n; ++k) {
    const PlacedMilestone& placed = draft.milestones[k];
    if (Status s = CheckWords(placed.words, k + 1); !s.ok()) return s;
    const std::string who = "milestone " + std::to_string(k + 1) + " (" + placed.words.id + ")";
    for (std::size_t j = 0; j < k; ++j) {
      if (draft.milestones[j].words.id == placed.words.id) {
        return Status::InvalidArgument(who + ": milestone " + std::to_string(j + 1) +
                                       " has this id too; give each its own");
      }
    }
    if (!inside(placed.at_s)) {
      return Status::InvalidArgument(who + " at " + Fixed(placed.at_s, 2) +
                                     " s is outside the take" + span);
    }
    frames.push_back(NearestFrame(take, placed.at_s));
    const std::size_t previous = k == 0 ? NearestFrame(take, draft.start_s) : frames[k - 1];
    if (frames[k] <= previous) {
      return Status::InvalidArgument(
          who + " at " + Fixed(placed.at_s, 2) + " s is not after " +
          (k == 0 ? "the start at " + Fixed(draft.start_s, 2)
                  : "milestone " + std::to_string(k) + " at " +
                        Fixed(draft.milestones[k - 1].at_s, 2)) +
          " s: put the milestones in time order, a frame apart at least");
    }
  }

  AuthoredRoutine out;
  for (const Hold& h : FindHolds(take, still)) out.holds.push_back(HoldUse{h});
  Routine& routine = out.routine;
  routine.id = draft.id;
  routine.title = draft.title.empty() ? draft.id : draft.title;
  routine.rate_hz = take.info.rate_hz;
  // The start pose is held only where the body is still (as AuthorRoutine's start, a hold).
  const std::size_t start_frame = NearestFrame(take, draft.start_s);
  const Hold start = HoldAt(take, out.holds, start_frame, frames.front());
  const bool start_still = std::any_of(out.holds.begin(), out.holds.end(), [&](const HoldUse& u) {
    return u.hold.first <= start_frame && start_frame <= u.hold.last;
  });
  std::vector<Hold> holds;
  for (std::size_t k = 0; k < n; ++k) {
    Milestone m = draft.milestones[k].words;
    m.number = static_cast<std::uint32_t>(k + 1);
    routine.milestones.push_back(std::move(m));
    const std::size_t before = k + 1 < n ? frames[k + 1] : take.frames.size();
    holds.push_back(HoldAt(take, out.holds, frames[k], before));
  }
  for (HoldUse& use : out.holds) {
    for (std::size_t k = 0; k < n; ++k) {
      if (use.hold.first <= frames[k] && frames[k] <= use.hold.last) {
        use.role = HoldUse::Role::kMilestone;
        use.milestone = static_cast<std::uint32_t>(k + 1);
      }
    }
    if (use.role == HoldUse::Role::kPause && use.hold.first <= start.frame &&
        start.frame <= use.hold.last) {
      use.role = HoldUse::Role::kStart;
    }
  }
  std::vector<const Hold*> milestone_holds;
  for (const Hold& h : holds) milestone_holds.push_back(&h);
  if (Status s = Finish(take, start_still ? &start : nullptr, take.frames[start_frame].time_s,
                        milestone_holds, out);
      !s.ok()) {
    return s;
  }
  return out;
}

RoutineDraft DraftOf(const AuthoredRoutine& authored, const Take& take) {
  RoutineDraft draft;
  draft.id = authored.routine.id;
  draft.title = authored.routine.title;
  draft.start_s = authored.from_s;
  for (const HoldUse& use : authored.holds) {
    if (use.role != HoldUse::Role::kMilestone) continue;
    draft.milestones.push_back(
        {take.frames[use.hold.frame].time_s, authored.routine.milestones[use.milestone - 1]});
  }
  return draft;
}

std::string AuthoringReport(const AuthoredRoutine& authored, const StillnessOptions& stillness,
                            const Routine* like) {
  std::string out;
  out += "still: every worn segment slower than " + Fixed(stillness.still_deg_per_s, 0) +
         " deg/s (over " + Fixed(stillness.window_s, 2) + " s) for at least " +
         Fixed(stillness.min_hold_s, 2) + " s\n";
  out += std::to_string(authored.holds.size()) + (authored.holds.size() == 1 ? " hold" : " holds") +
         " found";
  if (like != nullptr) out += ", matched to " + like->id;
  out += ":\n";
  out += like != nullptr
             ? "   #   from (s)    to (s)  length  became                          error (deg)\n"
             : "   #   from (s)    to (s)  length  became\n";
  for (std::size_t i = 0; i < authored.holds.size(); ++i) {
    const HoldUse& use = authored.holds[i];
    std::string became;
    if (use.role == HoldUse::Role::kMilestone) {
      const Milestone& m = authored.routine.milestones[use.milestone - 1];
      became = std::to_string(m.number) + " " + m.id;
    } else if (use.role == HoldUse::Role::kStart) {
      became = "start";
    } else {
      became = "-";
    }
    char line[256];
    std::snprintf(line, sizeof line, "%4zu  %8.2f  %8.2f  %5.2f s  %-30s", i + 1, use.hold.from_s,
                  use.hold.to_s, use.hold.DurationS(), became.c_str());
    std::string row = line;
    if (like != nullptr && use.like_milestone > 0) {
      const Milestone& target = like->milestones[use.like_milestone - 1];
      row += "  " + Fixed(use.error_deg, 1) + " (worst " +
             std::string(SegmentName(use.worst_segment)) + " " + Fixed(use.worst_error_deg, 0) +
             ")";
      if (use.role != HoldUse::Role::kMilestone) row += ", nearest " + target.id;
    }
    while (!row.empty() && row.back() == ' ') row.pop_back();
    out += row + "\n";
  }
  if (like != nullptr) {
    if (authored.not_found.empty()) {
      out += "every milestone of " + like->id + " found\n";
    } else {
      out += "not found in the recording:";
      for (std::uint32_t k : authored.not_found) {
        out += " " + std::to_string(k) + " " + like->milestones[k - 1].id;
        if (k != authored.not_found.back()) out += ",";
      }
      out += "\n";
    }
  }
  out += "routine " + authored.routine.id + ": " +
         std::to_string(authored.routine.milestones.size()) + " milestones, its expert take " +
         Fixed(authored.from_s, 2) + " to " + Fixed(authored.to_s, 2) + " s of the recording (" +
         Fixed(authored.expert.DurationS(), 2) + " s); the file's joint angles are within " +
         Fixed(authored.file_pose_error_deg, 1) + " degrees of its poses\n";
  for (const AuthoredRoutine::FilePoseMiss& miss : authored.file_pose_misses) {
    const Milestone& m = authored.routine.milestones[miss.milestone - 1];
    out += "note: milestone " + std::to_string(m.number) + " " + m.id +
           ": the file's angles put the " + std::string(SegmentSpokenName(miss.segment)) + " " +
           Fixed(miss.error_deg, 0) +
           " degrees from the recording (a turn its joint's angles cannot say), against a "
           "tolerance of " +
           Fixed(m.gate.tolerance_deg, 0) +
           "; upload the take with it (--expert-take), or the gate compares the file's pose\n";
  }
  return out;
}

}  // namespace emotion

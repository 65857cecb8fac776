#include "emotion/take.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>

namespace emotion {

namespace {

// "12.5", "-1", "nan": a value as a message shows it.
std::string Shown(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

Status ValidateGateRecords(const TakeInfo& info) {
  if (info.gate.size() > kMaxMilestones) {
    return Status::InvalidArgument(std::to_string(info.gate.size()) +
                                   " gate records; the limit is " + std::to_string(kMaxMilestones));
  }
  const auto& skipped = info.skipped_milestones;
  std::uint32_t previous = 0;
  for (std::size_t i = 0; i < info.gate.size(); ++i) {
    const GateRecord& r = info.gate[i];
    const std::string where = "gate record " + std::to_string(i + 1) + " (milestone " +
                              std::to_string(r.milestone) + "): ";
    if (r.milestone <= previous || r.milestone > kMaxMilestones) {
      return Status::InvalidArgument(
          where +
          (r.milestone > kMaxMilestones
               ? "the milestone is above " + std::to_string(kMaxMilestones)
               : "the milestone does not follow " + std::to_string(previous)) +
          ": gate records go in increasing milestones, 1.." + std::to_string(kMaxMilestones));
    }
    previous = r.milestone;
    const std::pair<const char*, double> seconds[] = {{"waited_s", r.waited_s},
                                                      {"required_hold_s", r.required_hold_s}};
    for (const auto& [name, v] : seconds) {
      if (!std::isfinite(v) || v < 0 || v > kMaxGateSeconds) {
        return Status::InvalidArgument(where + name + " " + Shown(v) + " is not in 0..3600 s");
      }
    }
    if (!std::isfinite(r.tolerance_deg) || r.tolerance_deg <= 0 ||
        r.tolerance_deg > kMaxGateToleranceDeg) {
      return Status::InvalidArgument(where + "tolerance_deg " + Shown(r.tolerance_deg) +
                                     " is not in (0, 180] degrees");
    }
    const bool listed = std::find(skipped.begin(), skipped.end(), r.milestone) != skipped.end();
    if (listed != r.skipped) {
      return Status::InvalidArgument(
          where + (r.skipped ? "says skipped, but the skipped milestones do not list it"
                             : "is not skipped, but the skipped milestones list it"));
    }
  }
  if (!info.gate.empty()) {
    for (const std::uint32_t m : skipped) {
      const bool recorded = std::any_of(info.gate.begin(), info.gate.end(),
                                        [m](const GateRecord& r) { return r.milestone == m; });
      if (!recorded) {
        return Status::InvalidArgument("skipped milestone " + std::to_string(m) +
                                       " has no gate record, though the take has gate records");
      }
    }
  }
  return Status::Ok();
}

}  // namespace

Status ValidateFrame(Frame& frame, double previous_time_s) {
  if (!std::isfinite(frame.time_s) || frame.time_s < 0) {
    return Status::InvalidArgument("time " + std::to_string(frame.time_s) +
                                   " s is not a finite non-negative number");
  }
  if (frame.time_s > kMaxFrameTimeS) {
    return Status::InvalidArgument("time " + std::to_string(frame.time_s) +
                                   " s is past the limit of 1000000 s");
  }
  if (frame.time_s < previous_time_s) {
    return Status::InvalidArgument("time " + std::to_string(frame.time_s) +
                                   " s is before the previous frame's " +
                                   std::to_string(previous_time_s) + " s");
  }
  if (frame.milestone > kMaxMilestones) {
    return Status::InvalidArgument("milestone " + std::to_string(frame.milestone) +
                                   " is above the limit of " + std::to_string(kMaxMilestones));
  }
  for (Segment s : kAllSegments) {
    auto q = CheckedUnit(frame.pose[Index(s)]);
    if (!q.ok()) return q.status().WithContext("segment " + std::string(SegmentName(s)));
    frame.pose[Index(s)] = *q;
  }
  return Status::Ok();
}

Status ValidateInfo(const TakeInfo& info) {
  const std::pair<const char*, const std::string*> fields[] = {{"routine", &info.routine},
                                                               {"player", &info.player},
                                                               {"recorded_at", &info.recorded_at},
                                                               {"source", &info.source}};
  for (const auto& [name, value] : fields) {
    if (value->size() > kMaxInfoStringBytes) {
      return Status::InvalidArgument(std::string(name) + " is " + std::to_string(value->size()) +
                                     " bytes long; the limit is " +
                                     std::to_string(kMaxInfoStringBytes));
    }
  }
  if (!std::isfinite(info.rate_hz) || info.rate_hz <= 0 || info.rate_hz > kMaxRateHz) {
    return Status::InvalidArgument("rate " + std::to_string(info.rate_hz) +
                                   " Hz is not in (0, 1000]");
  }
  if (!info.worn.Has(Segment::kPelvis)) {
    return Status::InvalidArgument(
        "worn segments '" + SegmentSetNames(info.worn) +
        "' leave out the pelvis, which every other segment is measured from");
  }
  std::uint32_t previous = 0;
  for (const std::uint32_t m : info.skipped_milestones) {
    if (m <= previous || m > kMaxMilestones) {
      return Status::InvalidArgument(
          "skipped milestone " + std::to_string(m) +
          (m > kMaxMilestones ? " is above " + std::to_string(kMaxMilestones)
                              : " does not follow " + std::to_string(previous)) +
          ": skipped milestones increase, 1.." + std::to_string(kMaxMilestones));
    }
    previous = m;
  }
  return ValidateGateRecords(info);
}

void KeepWorn(SegmentSet worn, Pose& relative) {
  for (Segment s : kAllSegments) {
    if (!worn.Has(s)) relative[Index(s)] = Identity();
  }
}

void CarryUnworn(SegmentSet worn, Pose& global) {
  for (Segment s : kAllSegments) {
    if (worn.Has(s)) continue;
    const auto parent = Parent(s);
    global[Index(s)] = parent ? global[Index(*parent)] : Identity();
  }
}

Pose OnWornSegments(const Pose& relative, SegmentSet worn) {
  if (worn.IsAll()) return relative;
  Pose global = ToGlobal(relative);
  CarryUnworn(worn, global);
  Pose out = ToRelative(global);
  KeepWorn(worn, out);
  return out;
}

void AddGateRecord(TakeInfo& info, const GateRecord& record) {
  info.gate.push_back(record);
  if (record.skipped) info.skipped_milestones.push_back(record.milestone);
}

Result<std::vector<std::size_t>> MilestoneFrames(const Take& take) {
  std::vector<std::size_t> at;
  for (std::size_t i = 0; i < take.frames.size(); ++i) {
    const std::uint32_t m = take.frames[i].milestone;
    if (m == 0) continue;
    if (m != at.size() + 1) {
      std::string msg = "milestone " + std::to_string(m) + " at frame " + std::to_string(i);
      msg += at.empty() ? " comes first; milestones must start at 1"
                        : " follows milestone " + std::to_string(at.size());
      return Status::InvalidArgument(msg);
    }
    at.push_back(i);
  }
  return at;
}

std::string UtcNowIso8601() { return UtcIso8601(std::time(nullptr)); }

std::string UtcIso8601(std::int64_t unix_s) {
  const std::time_t at = static_cast<std::time_t>(unix_s);
  std::tm tm{};
  gmtime_r(&at, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

Result<Take> TakeExcerpt(const Take& take, double from_s, double to_s,
                         const std::vector<double>& milestone_s) {
  Take out;
  out.info = take.info;
  out.info.skipped_milestones.clear();
  for (const Frame& f : take.frames) {
    if (f.time_s >= from_s && f.time_s <= to_s) out.frames.push_back(f);
  }
  if (out.frames.empty())
    return Status::InvalidArgument("no frame between " + std::to_string(from_s) + " and " +
                                   std::to_string(to_s) + " s");
  const double first_s = out.frames.front().time_s;
  for (Frame& f : out.frames) {
    f.time_s -= first_s;
    f.milestone = 0;
  }
  std::size_t at = 0;
  for (std::size_t k = 0; k < milestone_s.size(); ++k) {
    const double t = milestone_s[k] - first_s;
    if (!(t >= 0 && t <= out.frames.back().time_s) ||
        (k > 0 && !(milestone_s[k] > milestone_s[k - 1]))) {
      return Status::InvalidArgument("milestone " + std::to_string(k + 1) + " at " +
                                     std::to_string(milestone_s[k]) +
                                     " s is not after the one before within the excerpt");
    }
    while (at + 1 < out.frames.size() &&
           std::abs(out.frames[at + 1].time_s - t) <= std::abs(out.frames[at].time_s - t))
      ++at;
    if (out.frames[at].milestone != 0)
      return Status::InvalidArgument("milestones " + std::to_string(k) + " and " +
                                     std::to_string(k + 1) + " fall on one frame");
    out.frames[at].milestone = static_cast<std::uint32_t>(k + 1);
  }
  return out;
}

}  // namespace emotion

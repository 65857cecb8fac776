#include "emotion/take.h"

#include <cmath>
#include <ctime>

namespace emotion {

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
  const std::pair<const char*, const std::string*> fields[] = {
      {"routine", &info.routine}, {"player", &info.player},
      {"recorded_at", &info.recorded_at}, {"source", &info.source}};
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
  std::uint32_t previous = 0;
  for (const std::uint32_t m : info.skipped_milestones) {
    if (m <= previous || m > kMaxMilestones) {
      return Status::InvalidArgument("skipped milestone " + std::to_string(m) +
                                     (m > kMaxMilestones ? " is above " + std::to_string(kMaxMilestones)
                                                         : " does not follow " + std::to_string(previous)) +
                                     ": skipped milestones increase, 1.." + std::to_string(kMaxMilestones));
    }
    previous = m;
  }
  return Status::Ok();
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

std::string UtcNowIso8601() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace emotion

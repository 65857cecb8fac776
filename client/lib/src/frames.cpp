#include "emotion/client/frames.h"

#include <string>

namespace emotion::client {

void ToProto(std::uint64_t sequence, const Frame& frame, v1::PoseFrame* out) {
  out->set_sequence(sequence);
  out->set_sensor_time_s(frame.time_s);
  for (const Quat& q : frame.pose) {
    v1::Quaternion* p = out->add_segments();
    p->set_w(static_cast<float>(q.w));
    p->set_x(static_cast<float>(q.x));
    p->set_y(static_cast<float>(q.y));
    p->set_z(static_cast<float>(q.z));
  }
}

Result<Pose> PoseFromProto(const v1::PoseFrame& frame) {
  if (frame.segments_size() != static_cast<int>(kSegmentCount)) {
    return Status::InvalidArgument("pose frame " + std::to_string(frame.sequence()) + " has " +
                                   std::to_string(frame.segments_size()) + " segments, not 10");
  }
  Pose pose;
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    const v1::Quaternion& q = frame.segments(static_cast<int>(i));
    Result<Quat> unit = CheckedUnit(Quat(q.w(), q.x(), q.y(), q.z()));
    if (!unit.ok()) {
      return unit.status().WithContext("pose frame " + std::to_string(frame.sequence()) + ": segment " +
                                       std::string(SegmentName(kAllSegments[i])));
    }
    pose[i] = *unit;
  }
  return pose;
}

}  // namespace emotion::client

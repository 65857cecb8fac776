// Which sensor is on which body segment, and how it is strapped on: the mapping config file
// (docs/capture-agent.md, "Mapping file"). One line per segment:
//
//   # segment     sensor                        [offset yaw pitch roll]
//   pelvis        xsens:00500100
//   forearm_l     slimevr:02:11:22:33:44:00/1   offset 0 0 90
//
// Sensor keys are those of source.h. The offset is the mounting offset (segment -> sensor) as
// Euler degrees (docs/conventions.md §4), the starting alignment before any full reset.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "capture-agent/sources/source.h"
#include "emotion/skeleton.h"

namespace emotion::agent {

inline constexpr std::size_t kMaxMapFileBytes = 64 * 1024;

struct SensorMapEntry {
  Segment segment = Segment::kPelvis;
  std::string sensor;
  EulerDeg offset;
};

class SensorMap {
 public:
  SensorMap() = default;  // no file: sensors are assigned by name, bus position or arrival order
  // Parses the file's text; errors name the file and line: "body.map:4: unknown segment 'elbow'".
  static Result<SensorMap> Parse(std::string_view text, std::string_view file_name);
  static Result<SensorMap> Load(const std::string& path);
  std::string Format() const;  // the file text, in canonical segment order
  Status Save(const std::string& path) const;

  void Set(SensorMapEntry entry);  // replaces the segment's entry and any entry of that sensor
  bool empty() const { return entries_.empty(); }
  const std::vector<SensorMapEntry>& entries() const { return entries_; }
  Pose Mounting() const;  // offsets as quaternions, identity where none

  // The segment of a sample. With entries: by sensor key or position key, else none. Without:
  // "sim:<segment>" / "replay:<segment>" / "mtb:<segment>" by name, "xsens:busN" as the N-th
  // canonical segment, anything else the next unassigned segment in arrival order (remembered).
  // `assigned` is set when this call made a new arrival-order assignment, so the caller can say so.
  // Without map entries, positions and arrivals go to the segments of `worn` in canonical order.
  std::optional<Segment> Resolve(const SensorSample& sample, bool* assigned = nullptr,
                                 SegmentSet worn = SegmentSet::All());

 private:
  std::vector<SensorMapEntry> entries_;
  std::map<std::string, Segment> by_arrival_;
};

}  // namespace emotion::agent

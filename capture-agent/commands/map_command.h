// `emotion-agent map`: builds the sensor map interactively. For each segment the player is asked
// to move that limb; the sensor that turned the most in that time, and by at least
// kMinMappingMotionDeg, is the segment's.
#pragma once

#include <iosfwd>
#include <map>
#include <optional>
#include <set>
#include <string>

#include "capture-agent/pose/sensor_map.h"
#include "capture-agent/sources/source.h"

namespace emotion::agent {

inline constexpr double kMinMappingMotionDeg = 20;

// Total rotation each sensor went through, accumulated from consecutive samples.
class MotionMeter {
 public:
  void Add(const SensorSample& s);
  void Reset() {
    total_deg_.clear();
    last_.clear();
  }
  // The sensor that moved most, not in `taken`, if it moved at least `min_deg`; a second sensor
  // that moved nearly as much (within 20 %) makes it ambiguous and none is chosen.
  std::optional<std::string> MostMoved(const std::set<std::string>& taken, double min_deg) const;
  const std::map<std::string, double>& totals() const { return total_deg_; }

 private:
  std::map<std::string, double> total_deg_;
  std::map<std::string, Quat> last_;
};

// Runs the dialogue on `in`/`out` with a started-inside source and writes `map_path`.
// `move_s`: how long the player moves each limb.
Status RunMapDialogue(Source& source, const std::string& map_path, double move_s, std::istream& in,
                      std::ostream& out);

}  // namespace emotion::agent

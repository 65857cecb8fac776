#include "capture-agent/commands/map_command.h"

#include <istream>
#include <ostream>
#include <thread>

#include "emotion/mutex.h"

namespace emotion::agent {

void MotionMeter::Add(const SensorSample& s) {
  auto it = last_.find(s.sensor);
  if (it == last_.end()) {
    if (last_.size() >= 64) return;  // bounded: a map has ten sensors
    last_[s.sensor] = s.orientation;
    total_deg_[s.sensor] = 0;
    return;
  }
  total_deg_[s.sensor] += GeodesicAngleDeg(it->second, s.orientation);
  it->second = s.orientation;
}

std::optional<std::string> MotionMeter::MostMoved(const std::set<std::string>& taken,
                                                  double min_deg) const {
  std::string best;
  double best_deg = 0, second_deg = 0;
  for (const auto& [sensor, deg] : total_deg_) {
    if (taken.count(sensor)) continue;
    if (deg > best_deg) {
      second_deg = best_deg;
      best_deg = deg;
      best = sensor;
    } else if (deg > second_deg) {
      second_deg = deg;
    }
  }
  if (best.empty() || best_deg < min_deg || second_deg > 0.8 * best_deg) return std::nullopt;
  return best;
}

namespace {

// Collects motion while the dialogue waits.
class MeterSink : public SampleSink {
 public:
  void OnSamples(std::span<const SensorSample> samples, bool) override {
    MutexLock lock(mu);
    for (const SensorSample& s : samples) meter.Add(s);
  }
  void OnDropped(const std::string&, const std::string&) override {}
  void OnHealth(const SensorHealth&) override {}
  void OnNotice(const std::string&) override {}
  Mutex mu;
  MotionMeter meter;
};

}  // namespace

Status RunMapDialogue(Source& source, const std::string& map_path, double move_s, std::istream& in,
                      std::ostream& out) {
  MeterSink sink;
  if (Status s = source.Start(sink); !s.ok()) return s;
  SensorMap map;
  std::set<std::string> taken;
  out << "Mapping sensors to body segments. Keep still except for the limb asked for.\n";
  for (Segment segment : kAllSegments) {
    for (int attempt = 0; attempt < 3; ++attempt) {
      out << "Move your " << SegmentSpokenName(segment) << " for " << move_s
          << " s: press Enter to start (or type s and Enter to skip) ";
      out.flush();
      std::string answer;
      if (!std::getline(in, answer)) {
        source.Stop();
        return Status::FailedPrecondition(
            "input ended before the map was complete; nothing written");
      }
      if (answer == "s") break;
      {
        MutexLock lock(sink.mu);
        sink.meter.Reset();
      }
      // The player moves now; this is the time they are given, not a wait for a result.
      std::this_thread::sleep_for(std::chrono::duration<double>(move_s));
      std::optional<std::string> found;
      {
        MutexLock lock(sink.mu);
        found = sink.meter.MostMoved(taken, kMinMappingMotionDeg);
      }
      if (found) {
        out << "  " << SegmentName(segment) << " -> " << *found << "\n";
        map.Set({segment, *found, {}});
        taken.insert(*found);
        break;
      }
      out << "  no single sensor moved clearly; again, moving only the "
          << SegmentSpokenName(segment) << "\n";
    }
  }
  source.Stop();
  if (Status s = map.Save(map_path); !s.ok()) return s;
  out << "Wrote " << map_path << " (" << map.entries().size() << " segments).\n";
  return Status::Ok();
}

}  // namespace emotion::agent

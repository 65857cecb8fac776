#include "capture-agent/pose/sensor_map.h"

#include <cstdio>
#include <fstream>
#include <sstream>

#include "capture-agent/sources/spec_options.h"
#include "emotion/file_read.h"

namespace emotion::agent {

Result<SensorMap> SensorMap::Parse(std::string_view text, std::string_view file_name) {
  if (text.size() > kMaxMapFileBytes) {
    return Status::InvalidArgument(std::string(file_name) +
                                   ": larger than 64 KiB; not a sensor map");
  }
  SensorMap map;
  std::istringstream in{std::string(text)};
  std::string line;
  int number = 0;
  std::set<std::string> sensors;
  std::set<Segment> segments;
  while (std::getline(in, line)) {
    ++number;
    const auto where = std::string(file_name) + ":" + std::to_string(number) + ": ";
    if (const std::size_t hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream words(line);
    std::vector<std::string> tok;
    for (std::string w; words >> w;) tok.push_back(w);
    if (tok.empty()) continue;
    if (tok.size() != 2 && tok.size() != 6) {
      return Status::InvalidArgument(where + "expected 'segment sensor [offset yaw pitch roll]'");
    }
    SensorMapEntry e;
    const std::optional<Segment> seg = SegmentFromName(tok[0]);
    if (!seg) return Status::InvalidArgument(where + "unknown segment '" + tok[0] + "'");
    e.segment = *seg;
    e.sensor = tok[1];
    if (e.sensor.size() > 128 || e.sensor.find(':') == std::string::npos) {
      return Status::InvalidArgument(where + "sensor '" + e.sensor +
                                     "' is not a key like xsens:00500100");
    }
    if (tok.size() == 6) {
      if (tok[2] != "offset")
        return Status::InvalidArgument(where + "expected 'offset' after the sensor, got '" +
                                       tok[2] + "'");
      double v[3];
      for (int i = 0; i < 3; ++i) {
        Result<double> d = ParseDoubleOption("offset", tok[3 + i]);
        if (!d.ok() || std::abs(*d) > 360)
          return Status::InvalidArgument(where + "offset '" + tok[3 + i] +
                                         "' is not degrees -360..360");
        v[i] = *d;
      }
      e.offset = {v[0], v[1], v[2]};
    }
    if (!segments.insert(e.segment).second)
      return Status::InvalidArgument(where + tok[0] + " is mapped twice");
    if (!sensors.insert(e.sensor).second)
      return Status::InvalidArgument(where + "sensor " + e.sensor + " is mapped twice");
    map.entries_.push_back(e);
  }
  return map;
}

Result<SensorMap> SensorMap::Load(const std::string& path) {
  Result<std::string> text = ReadFileAtMost(path, kMaxMapFileBytes);
  if (!text.ok()) return text.status().WithContext("sensor map");
  return Parse(*text, path);
}

std::string SensorMap::Format() const {
  std::string out =
      "# emotion-agent sensor map: segment, sensor, optional mounting offset (yaw pitch roll, "
      "degrees)\n";
  for (Segment s : kAllSegments) {
    for (const SensorMapEntry& e : entries_) {
      if (e.segment != s) continue;
      char line[256];
      std::snprintf(line, sizeof line, "%-12s %s", std::string(SegmentName(s)).c_str(),
                    e.sensor.c_str());
      out += line;
      if (e.offset.yaw != 0 || e.offset.pitch != 0 || e.offset.roll != 0) {
        std::snprintf(line, sizeof line, "  offset %g %g %g", e.offset.yaw, e.offset.pitch,
                      e.offset.roll);
        out += line;
      }
      out += "\n";
    }
  }
  return out;
}

Status SensorMap::Save(const std::string& path) const {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f << Format();
    if (!f.flush()) return Status::Io("cannot write " + tmp);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    return Status::Io("cannot rename " + tmp + " to " + path);
  return Status::Ok();
}

void SensorMap::Set(SensorMapEntry entry) {
  std::erase_if(entries_, [&](const SensorMapEntry& e) {
    return e.segment == entry.segment || e.sensor == entry.sensor;
  });
  entries_.push_back(std::move(entry));
}

Pose SensorMap::Mounting() const {
  Pose m = IdentityPose();
  for (const SensorMapEntry& e : entries_) m[Index(e.segment)] = QuatFromEuler(e.offset);
  return m;
}

std::optional<Segment> SensorMap::Resolve(const SensorSample& sample, bool* assigned,
                                          SegmentSet worn) {
  if (assigned) *assigned = false;
  if (!entries_.empty()) {
    for (const SensorMapEntry& e : entries_) {
      if (e.sensor == sample.sensor || (!sample.position.empty() && e.sensor == sample.position))
        return e.segment;
    }
    return std::nullopt;
  }
  const std::size_t colon = sample.sensor.find(':');
  const std::string kind = sample.sensor.substr(0, colon);
  if (kind == "sim" || kind == "replay" || kind == "mtb")
    return SegmentFromName(sample.sensor.substr(colon + 1));
  // Without a map, the worn segments in canonical order: the n-th on the bus, or the n-th to
  // arrive, is the n-th worn one.
  std::vector<Segment> order;
  for (Segment s : kAllSegments) {
    if (worn.Has(s)) order.push_back(s);
  }
  if (sample.position.rfind("xsens:bus", 0) == 0) {
    Result<long> n = ParseIntOption("bus position", sample.position.substr(9));
    if (n.ok() && *n >= 1 && *n <= static_cast<long>(order.size()))
      return order[static_cast<std::size_t>(*n - 1)];
    return std::nullopt;
  }
  if (auto it = by_arrival_.find(sample.sensor); it != by_arrival_.end()) return it->second;
  if (by_arrival_.size() >= order.size()) return std::nullopt;
  const Segment s = order[by_arrival_.size()];
  by_arrival_[sample.sensor] = s;
  if (assigned) *assigned = true;
  return s;
}

}  // namespace emotion::agent

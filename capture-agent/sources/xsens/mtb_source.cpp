#include "capture-agent/sources/xsens/mtb_source.h"

#include <algorithm>
#include <chrono>
#include <optional>

#include "capture-agent/sources/spec_options.h"
#include "emotion/file_read.h"
#include "emotion/mtmanager_import.h"

namespace emotion::agent {
namespace {

// The log's samples merged by packet counter. keys[k] is device k's place among those played,
// or none when it is left out.
std::vector<MtbSource::Step> Merge(const xbus::MtbLog& log,
                                   const std::vector<std::optional<std::uint32_t>>& keys) {
  std::vector<MtbSource::Step> steps;
  std::vector<std::size_t> next(log.devices.size(), 0);
  std::uint64_t first = UINT64_MAX;
  for (const MtExport& d : log.devices) first = std::min(first, d.counter.front());
  for (;;) {
    std::uint64_t c = UINT64_MAX;
    for (std::size_t k = 0; k < log.devices.size(); ++k) {
      if (next[k] < log.devices[k].counter.size()) c = std::min(c, log.devices[k].counter[next[k]]);
    }
    if (c == UINT64_MAX) break;
    MtbSource::Step step;
    step.time_s = static_cast<double>(c - first) / log.rate_hz;
    for (std::size_t k = 0; k < log.devices.size(); ++k) {
      const MtExport& d = log.devices[k];
      if (next[k] == d.counter.size() || d.counter[next[k]] != c) continue;
      const Quat& q = d.orientation[next[k]++];
      if (keys[k]) step.orientations.emplace_back(*keys[k], q);
    }
    if (!step.orientations.empty()) steps.push_back(std::move(step));
  }
  return steps;
}

}  // namespace

Result<MtbOptions> ParseMtbOptions(const std::string& spec, double speed) {
  Result<SpecOptions> parsed = ParseSpecOptions(spec, ',', ',');
  if (!parsed.ok()) return parsed.status().WithContext("mtb");
  MtbOptions o;
  o.path = parsed->head;
  o.speed = speed;
  if (o.path.empty()) return Status::InvalidArgument("mtb needs a file: mtb:FILE[,map=FILE]");
  for (const auto& [key, value] : parsed->options) {
    if (key == "map") {
      o.map_path = value;
    } else if (key == "speed") {
      Result<double> v = ParseDoubleOption(key, value);
      if (!v.ok()) return v.status().WithContext("mtb");
      o.speed = *v;
    } else {
      return Status::InvalidArgument("mtb: unknown option '" + key + "' (map, speed)");
    }
  }
  if (!(o.speed >= 0.1 && o.speed <= 100))
    return Status::InvalidArgument("mtb: speed must be 0.1..100");
  return o;
}

Result<std::unique_ptr<MtbSource>> MtbSource::Open(const MtbOptions& options) {
  Result<xbus::MtbLog> log = [&]() -> Result<xbus::MtbLog> {
    Result<std::string> bytes = ReadFileAtMost(options.path, xbus::kMaxMtbBytes);
    if (!bytes.ok()) return bytes.status();
    return xbus::ParseMtb(
        std::span(reinterpret_cast<const std::uint8_t*>(bytes->data()), bytes->size()),
        options.path);
  }();  // the file's bytes go as soon as the log is read
  if (!log.ok()) return log.status().WithContext("mtb");
  std::vector<SensorSample> keys;
  std::vector<std::optional<std::uint32_t>> place(log->devices.size());
  std::vector<std::string> left_out;
  std::optional<MtSensorMap> map;
  if (!options.map_path.empty()) {
    Result<std::string> text = ReadFileAtMost(options.map_path, kMaxMtMapBytes);
    if (!text.ok()) return text.status().WithContext("mtb map");
    Result<MtSensorMap> parsed = ParseMtSensorMap(*text, options.map_path);
    if (!parsed.ok()) return parsed.status().WithContext("mtb");
    map = std::move(*parsed);
  }
  for (std::size_t k = 0; k < log->devices.size(); ++k) {
    const std::string& id = log->devices[k].device_id;
    SensorSample key;
    if (map) {
      const std::optional<Segment> s = map->SegmentOf(id);
      if (!s) {
        left_out.push_back(id);
        continue;
      }
      key.sensor = "mtb:" + std::string(SegmentName(*s));
    } else {
      key.sensor = "xsens:" + id;
      if (log->bus_ids[k] != xbus::kMasterBid)
        key.position = "xsens:bus" + std::to_string(log->bus_ids[k]);
    }
    place[k] = static_cast<std::uint32_t>(keys.size());
    keys.push_back(std::move(key));
  }
  std::string notice;
  if (!left_out.empty()) {
    notice = "devices the map does not place, left out:";
    for (const std::string& id : left_out) notice += " " + id;
  }
  if (!log->snapshots.empty()) {
    notice += (notice.empty() ? "" : "; ") + xbus::DescribeSnapshots(log->snapshots) +
              ", not played (their orientation increments are not read yet)";
  }
  std::vector<Step> steps = Merge(*log, place);
  if (steps.empty()) {
    return Status::InvalidArgument("mtb: " + options.path +
                                   ": none of its devices is on a segment of the map");
  }
  return std::unique_ptr<MtbSource>(
      new MtbSource(options, std::move(keys), std::move(steps), std::move(notice)));
}

MtbSource::MtbSource(MtbOptions options, std::vector<SensorSample> keys, std::vector<Step> steps,
                     std::string notice)
    : options_(std::move(options)),
      keys_(std::move(keys)),
      steps_(std::move(steps)),
      notice_(std::move(notice)) {}

MtbSource::~MtbSource() { Stop(); }

Status MtbSource::Start(SampleSink& sink) {
  player_.Start(options_.speed, [this, &sink](PacedThread& player) {
    if (!notice_.empty()) sink.OnNotice(Describe() + ": " + notice_);
    const double t0 = steps_.front().time_s;
    std::vector<SensorSample> samples;
    for (const Step& step : steps_) {
      if (!player.WaitUntil(step.time_s - t0)) return;
      const auto arrival = std::chrono::steady_clock::now();
      samples.clear();
      for (const auto& [place, q] : step.orientations) {
        SensorSample& s = samples.emplace_back(keys_[place]);
        s.orientation = q;
        s.arrival = arrival;
        s.source_time_s = step.time_s;
      }
      sink.OnSamples(samples, samples.size() == keys_.size());
    }
    sink.OnNotice(Describe() + ": finished (" + std::to_string(steps_.size()) + " samples)");
  });
  return Status::Ok();
}

void MtbSource::Stop() { player_.Stop(); }

}  // namespace emotion::agent

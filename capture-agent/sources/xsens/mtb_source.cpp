#include "capture-agent/sources/xsens/mtb_source.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "capture-agent/sources/spec_options.h"
#include "emotion/mtmanager_import.h"

namespace emotion::agent {
namespace {

Result<std::string> ReadFile(const std::string& path, std::size_t limit) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return Status::NotFound(path + ": " + ec.message());
  if (size > limit) {
    return Status::InvalidArgument(path + ": " + std::to_string(size) +
                                   " bytes; the most read is " + std::to_string(limit));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::NotFound(path + ": " + std::strerror(errno));
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return Status::Io(path + ": read failed");
  return bytes;
}

// The log's samples merged by packet counter, each device's keyed as `keys` says (empty: left
// out).
std::vector<MtbSource::Step> Merge(const xbus::MtbLog& log, const std::vector<SensorSample>& keys) {
  std::vector<MtbSource::Step> steps;
  std::vector<std::size_t> next(log.devices.size(), 0);
  const std::uint64_t first = log.devices.empty() ? 0 : [&] {
    std::uint64_t f = UINT64_MAX;
    for (const MtExport& d : log.devices) f = std::min(f, d.counter.front());
    return f;
  }();
  for (;;) {
    std::uint64_t c = UINT64_MAX;
    for (std::size_t k = 0; k < log.devices.size(); ++k) {
      if (next[k] < log.devices[k].counter.size()) c = std::min(c, log.devices[k].counter[next[k]]);
    }
    if (c == UINT64_MAX) break;
    MtbSource::Step step;
    step.counter = c;
    for (std::size_t k = 0; k < log.devices.size(); ++k) {
      const MtExport& d = log.devices[k];
      if (next[k] == d.counter.size() || d.counter[next[k]] != c) continue;
      const Quat& q = d.orientation[next[k]++];
      if (keys[k].sensor.empty()) continue;
      SensorSample sample = keys[k];
      sample.orientation = q;
      sample.source_time_s = static_cast<double>(c - first) / log.rate_hz;
      step.samples.push_back(std::move(sample));
    }
    if (!step.samples.empty()) steps.push_back(std::move(step));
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
  Result<std::string> bytes = ReadFile(options.path, xbus::kMaxMtbBytes);
  if (!bytes.ok()) return bytes.status().WithContext("mtb");
  Result<xbus::MtbLog> log = xbus::ParseMtb(
      std::span(reinterpret_cast<const std::uint8_t*>(bytes->data()), bytes->size()), options.path);
  if (!log.ok()) return log.status().WithContext("mtb");
  std::vector<SensorSample> keys(log->devices.size());
  std::vector<std::string> left_out;
  if (!options.map_path.empty()) {
    Result<std::string> text = ReadFile(options.map_path, kMaxMtLineBytes * 16);
    if (!text.ok()) return text.status().WithContext("mtb map");
    Result<MtSensorMap> map = ParseMtSensorMap(*text, options.map_path);
    if (!map.ok()) return map.status().WithContext("mtb");
    for (std::size_t k = 0; k < log->devices.size(); ++k) {
      const std::string& id = log->devices[k].device_id;
      if (const std::optional<Segment> s = map->SegmentOf(id)) {
        keys[k].sensor = "mtb:" + std::string(SegmentName(*s));
      } else {
        left_out.push_back(id);
      }
    }
  } else {
    for (std::size_t k = 0; k < log->devices.size(); ++k) {
      keys[k].sensor = "xsens:" + log->devices[k].device_id;
      if (log->bus_ids[k] != xbus::kMasterBid)
        keys[k].position = "xsens:bus" + std::to_string(log->bus_ids[k]);
    }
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
  std::vector<Step> steps = Merge(*log, keys);
  if (steps.empty()) {
    return Status::InvalidArgument("mtb: " + options.path +
                                   ": none of its devices is on a segment of the map");
  }
  const std::size_t devices = log->devices.size() - left_out.size();
  return std::unique_ptr<MtbSource>(
      new MtbSource(options, std::move(steps), devices, std::move(notice)));
}

MtbSource::MtbSource(MtbOptions options, std::vector<Step> steps, std::size_t devices,
                     std::string notice)
    : options_(std::move(options)),
      steps_(std::move(steps)),
      devices_(devices),
      notice_(std::move(notice)) {}

MtbSource::~MtbSource() { Stop(); }

Status MtbSource::Start(SampleSink& sink) {
  player_.Start(options_.speed, [this, &sink](PacedThread& player) {
    if (!notice_.empty()) sink.OnNotice(Describe() + ": " + notice_);
    const double t0 = steps_.front().samples.front().source_time_s;
    std::vector<SensorSample> samples;
    for (const Step& step : steps_) {
      if (!player.WaitUntil(step.samples.front().source_time_s - t0)) return;
      samples = step.samples;
      const auto arrival = std::chrono::steady_clock::now();
      for (SensorSample& s : samples) s.arrival = arrival;
      sink.OnSamples(samples, samples.size() == devices_);
    }
    sink.OnNotice(Describe() + ": finished (" + std::to_string(steps_.size()) + " samples)");
  });
  return Status::Ok();
}

void MtbSource::Stop() { player_.Stop(); }

}  // namespace emotion::agent

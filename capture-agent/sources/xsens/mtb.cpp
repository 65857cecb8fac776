#include "capture-agent/sources/xsens/mtb.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <map>
#include <optional>
#include <unordered_set>
#include <utility>

#include "capture-agent/sources/xsens/xbus.h"
#include "emotion/counter_unwrap.h"

namespace emotion::agent::xbus {
namespace {

constexpr std::size_t kChunk = 64 * 1024;  // bytes fed to the frame reader at a time
// A log holds every message a device sent, some far longer than what is streamed (an Awinda
// station's 0x98 of 15 410 bytes): the longest the extended length can say.
constexpr std::size_t kMaxLoggedPayload = 0xFFFF;
constexpr std::uint8_t kOutputConfigurationAck = kSetOutputConfiguration + 1;

std::string Hex8(std::uint32_t v) {
  char text[16];
  std::snprintf(text, sizeof text, "%08X", v);
  return text;
}

// Calls on(n, message) for each checksum-valid message of the log, n counting from 1, until it
// returns an error; the reader's counts go to `log`.
template <typename OnMessage>
Status ForEachMessage(std::span<const std::uint8_t> bytes, MtbLog& log, OnMessage&& on) {
  FrameReader reader(kMaxLoggedPayload, FrameReader::Input::kFile);
  std::size_t n = 0;
  for (std::size_t at = 0; at <= bytes.size(); at += kChunk) {
    if (at < bytes.size()) {
      reader.Feed(bytes.subspan(at, std::min(kChunk, bytes.size() - at)));
    }
    if (at + kChunk >= bytes.size()) reader.EndOfInput();
    while (std::optional<Message> m = reader.Next()) {
      if (Status s = on(++n, *m); !s.ok()) return s;
    }
    if (at + kChunk >= bytes.size()) break;
  }
  log.messages = n;
  log.skipped_bytes = reader.skipped_bytes();
  log.bad_checksums = reader.bad_checksums();
  return Status::Ok();
}

// A counter of `bits` bits made increasing: nullopt for a value that is not after the last one
// (a repeat, or an older sample: a step of half the range or more is taken as going back).
// What the first pass finds: the rate of the orientation output.
struct Rates {
  double mtdata2_hz = 0;  // from the output configuration (0xC1), 0 when the log has none
  double legacy_hz = 0;   // from the Configuration: 115200 / period / (skip factor + 1)
};

// The output configuration's pairs [u16 data id][u16 frequency]: the quaternion's frequency, or
// else the packet counter's. 0 when neither is there with a usable frequency.
double OutputConfigurationRate(std::span<const std::uint8_t> payload) {
  double quaternion = 0, counter = 0;
  if (payload.size() % 4 != 0) return 0;
  for (std::size_t at = 0; at < payload.size(); at += 4) {
    const std::uint16_t id = ReadU16(payload.data() + at);
    const std::uint16_t hz = ReadU16(payload.data() + at + 2);
    if (hz == 0 || hz == 0xFFFF) continue;  // 0xFFFF: whenever there is data, no fixed rate
    if ((id & 0xFFF0) == 0x2010) quaternion = hz;
    if (id == 0x1020) counter = hz;
  }
  return quaternion > 0 ? quaternion : counter;
}

Rates FindRates(std::span<const std::uint8_t> bytes) {
  Rates r;
  MtbLog ignored;
  // Errors cannot come from these callbacks; a malformed Configuration is the second pass's.
  (void)ForEachMessage(bytes, ignored, [&](std::size_t, const Message& m) {
    if (m.mid == kOutputConfigurationAck && r.mtdata2_hz == 0) {
      r.mtdata2_hz = OutputConfigurationRate(m.data);
    } else if (m.mid == kConfiguration && r.legacy_hz == 0) {
      const Result<BusConfiguration> c = ParseConfiguration(m.data);
      if (c.ok() && c->period > 0 && c->skip_factor != 0xFFFF)
        r.legacy_hz = 115200.0 / c->period / (c->skip_factor + 1.0);
    }
    return Status::Ok();
  });
  return r;
}

// One MT's samples as they are read.
struct DeviceSamples {
  MtExport data;
  std::uint32_t bus_id = 0;
  CounterUnwrapper counter{16};
  CounterUnwrapper time_fine{32};
  std::uint64_t index = 0;  // for samples without any counter
};

struct SnapshotState {
  MtbSnapshots report;
  std::unordered_set<std::uint32_t> seen;
};

class Reader {
 public:
  Reader(std::string_view file_name, Rates rates) : file_(file_name), rates_(rates) {}

  Status On(std::size_t n, const Message& m) {
    switch (m.mid) {
      case kConfiguration:
        return OnConfiguration(n, m);
      case kMtData:
        return OnMtData(n, m);
      case kMtData2:
        return OnMtData2(n, m);
      default:
        return Status::Ok();  // acknowledgements, requests and the rest: nothing to read
    }
  }

  Result<MtbLog> Finish(MtbLog log) && {
    if (config_) log.master_id = Hex8(config_->master_id);
    for (auto& [bus_id, state] : snapshots_) {
      MtbSnapshots& s = state.report;
      s.frames = state.seen.size();
      s.missing =
          static_cast<std::size_t>(std::uint64_t{s.last_frame} - s.first_frame + 1) - s.frames;
      log.snapshots.push_back(s);
    }
    log.out_of_order = out_of_order_;
    log.rate_hz = rate_hz_;
    for (auto& [bus_id, d] : devices_) {
      MtExport& e = d.data;
      if (e.counter.empty()) continue;  // every sample it sent was left out
      e.rate_hz = rate_hz_;
      e.orientation_kind = "quaternion";
      e.missing =
          static_cast<std::size_t>(e.counter.back() - e.counter.front() + 1) - e.counter.size();
      log.devices.push_back(std::move(e));
      log.bus_ids.push_back(bus_id);
    }
    if (log.devices.empty()) {
      if (!log.snapshots.empty()) {
        return Status::Unsupported(
            file_ + ": " + DescribeSnapshots(log.snapshots) +
            ". Their orientation increments are not read yet: what they mean is not settled "
            "(docs/capture-agent.md, \"Xsens MTw and the Awinda station\")");
      }
      return Status::InvalidArgument(file_ + ": no orientation in its " +
                                     std::to_string(log.messages) + " messages");
    }
    log.bad_orientations = bad_orientations_;
    return log;
  }

 private:
  Status Fail(std::size_t n, const Message& m, const std::string& why) const {
    return Status::InvalidArgument(file_ + ": message " + std::to_string(n) + " (" +
                                   MidName(m.mid) + " from bus id " + std::to_string(m.bid) +
                                   "): " + why);
  }

  Status OnConfiguration(std::size_t n, const Message& m) {
    Result<BusConfiguration> c = ParseConfiguration(m.data);
    if (!c.ok()) return Fail(n, m, c.status().message());
    config_ = std::move(*c);
    layouts_.clear();
    return Status::Ok();
  }

  // The rate of the data just read: set by the first data message, the same for all after it.
  Status UseRate(std::size_t n, const Message& m, double hz, const char* from) {
    if (!(hz >= 1 && hz <= 2000)) {
      return Fail(n, m,
                  std::string("no rate for its samples: the log has no ") + from +
                      " with one between 1 and 2000 Hz");
    }
    if (rate_hz_ == 0) rate_hz_ = hz;
    return Status::Ok();
  }

  // The device of bus id `bid` (0xFF: the single device), created on its first sample.
  Result<DeviceSamples*> Device(std::size_t n, const Message& m, std::uint32_t bid) {
    if (!config_)
      return Fail(n, m, "data before any Configuration: which device sent it is unknown");
    std::uint32_t id = 0;
    if (bid == kMasterBid) {
      id = config_->devices.size() == 1 ? config_->devices[0].device_id : config_->master_id;
    } else if (bid >= 1 && bid <= config_->devices.size()) {
      id = config_->devices[bid - 1].device_id;
    } else {
      return Fail(n, m,
                  "the Configuration lists " + std::to_string(config_->devices.size()) +
                      " devices, none at this bus id");
    }
    auto [it, added] = devices_.try_emplace(bid);
    if (added) {
      it->second.bus_id = bid;
      it->second.data.device_id = Hex8(id);
    }
    return &it->second;
  }

  // Appends a sample at `counter`; one not after the device's last is left out and counted
  // (whatever counted it: a log may mix outputs, or configure the device again).
  Status Add(std::size_t n, const Message& m, DeviceSamples& d,
             std::optional<std::uint64_t> counter, const Quat& q) {
    if (!counter || (!d.data.counter.empty() && *counter <= d.data.counter.back())) {
      ++out_of_order_;
      return Status::Ok();
    }
    const double norm = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    if (!std::isfinite(norm) || std::abs(norm - 1.0) > 0.01) {
      ++bad_orientations_;
      return Status::Ok();
    }
    if (d.data.counter.size() >= kMaxMtSamples) {
      return Fail(n, m,
                  "device " + d.data.device_id + " has more than " + std::to_string(kMaxMtSamples) +
                      " samples, the most an import takes");
    }
    d.data.counter.push_back(*counter);
    d.data.orientation.push_back(q / norm);
    return Status::Ok();
  }

  Status OnMtData(std::size_t n, const Message& m) {
    if (!config_) return Fail(n, m, "data before any Configuration: its layout is unknown");
    if (Status s = UseRate(n, m, rates_.legacy_hz, "Configuration"); !s.ok()) return s;
    if (layouts_.empty()) {
      for (std::size_t i = 0; i < config_->devices.size(); ++i) {
        const ConfiguredDevice& c = config_->devices[i];
        Result<LegacyLayout> l = LegacyLayout::From(c.output_mode, c.output_settings);
        if (!l.ok()) {
          return Fail(n, m, "device " + Hex8(c.device_id) + ": " + l.status().message());
        }
        layouts_.push_back(*l);
      }
      if (layouts_.empty()) return Fail(n, m, "the Configuration lists no device");
    }
    if (IsXbusMaster(config_->master_id)) {
      Result<BusData> bus = ParseBusData(m.data, layouts_);
      if (!bus.ok()) return Fail(n, m, bus.status().message());
      const std::optional<std::uint64_t> counter = master_counter_.Next(bus->counter);
      for (std::size_t i = 0; i < bus->devices.size(); ++i) {
        Result<DeviceSamples*> d = Device(n, m, static_cast<std::uint32_t>(i + 1));
        if (!d.ok()) return d.status();
        if (Status s = Add(n, m, **d, counter, *bus->devices[i].orientation); !s.ok()) return s;
      }
      return Status::Ok();
    }
    Result<OrientationSample> block = ParseLegacyBlock(m.data, layouts_.front());
    if (!block.ok()) return Fail(n, m, block.status().message());
    Result<DeviceSamples*> d = Device(n, m, kMasterBid);
    if (!d.ok()) return d.status();
    DeviceSamples& device = **d;
    const std::optional<std::uint64_t> counter =
        block->counter ? device.counter.Next(*block->counter) : device.index++;
    return Add(n, m, device, counter, *block->orientation);
  }

  Status OnMtData2(std::size_t n, const Message& m) {
    Result<OrientationSample> sample = ParseMtData2(m.data);
    if (!sample.ok()) return Fail(n, m, sample.status().message());
    if (sample->snapshot) {
      SnapshotState& state = snapshots_[m.bid];
      MtbSnapshots& r = state.report;
      const OrientationSample::Snapshot& snap = *sample->snapshot;
      if (state.seen.empty()) {
        r.device_id = Hex8(snap.device_id);
        r.bus_id = m.bid;
        r.first_frame = r.last_frame = snap.frame;
      }
      if (!state.seen.insert(snap.frame).second) {
        ++r.repeats;
      } else {
        if (state.seen.size() > kMaxMtSamples) {
          return Fail(n, m, "more than " + std::to_string(kMaxMtSamples) + " snapshots of one MTw");
        }
        if (snap.retransmitted) ++r.retransmissions;
        r.first_frame = std::min(r.first_frame, snap.frame);
        r.last_frame = std::max(r.last_frame, snap.frame);
      }
      return Status::Ok();
    }
    if (!sample->orientation) return Status::Ok();  // an MTData2 without orientation
    Result<DeviceSamples*> d = Device(n, m, m.bid);
    if (!d.ok()) return d.status();
    if (Status s = UseRate(n, m, rates_.mtdata2_hz > 0 ? rates_.mtdata2_hz : rates_.legacy_hz,
                           "output configuration or Configuration");
        !s.ok()) {
      return s;
    }
    DeviceSamples& device = **d;
    std::optional<std::uint64_t> counter;
    if (sample->counter) {
      counter = device.counter.Next(*sample->counter);
    } else if (sample->sample_time_fine) {
      const std::optional<std::uint64_t> ticks = device.time_fine.Next(*sample->sample_time_fine);
      if (ticks) {
        counter = static_cast<std::uint64_t>(
            std::llround(static_cast<double>(*ticks) * rate_hz_ / kSampleTimeFineHz));
      }
    } else {
      counter = device.index++;
    }
    return Add(n, m, device, counter, *sample->orientation);
  }

  std::string file_;
  Rates rates_;
  double rate_hz_ = 0;
  std::optional<BusConfiguration> config_;
  std::vector<LegacyLayout> layouts_;
  CounterUnwrapper master_counter_{16};
  std::map<std::uint32_t, DeviceSamples> devices_;  // by bus id: bus order
  std::map<std::uint32_t, SnapshotState> snapshots_;
  std::size_t out_of_order_ = 0, bad_orientations_ = 0;
};

}  // namespace

Result<MtbLog> ParseMtb(std::span<const std::uint8_t> bytes, std::string_view file_name) {
  if (bytes.size() > kMaxMtbBytes) {
    return Status::InvalidArgument(std::string(file_name) + ": " + std::to_string(bytes.size()) +
                                   " bytes; the most read is " + std::to_string(kMaxMtbBytes));
  }
  Reader reader(file_name, FindRates(bytes));
  MtbLog log;
  if (Status s = ForEachMessage(bytes, log,
                                [&](std::size_t n, const Message& m) { return reader.On(n, m); });
      !s.ok()) {
    return s;
  }
  if (log.messages == 0) {
    return Status::InvalidArgument(std::string(file_name) +
                                   ": not an .mtb log: no Xbus message in its " +
                                   std::to_string(bytes.size()) + " bytes");
  }
  return std::move(reader).Finish(std::move(log));
}

std::string DescribeSnapshots(const std::vector<MtbSnapshots>& snapshots) {
  std::string text = std::to_string(snapshots.size()) + " MTw sent Awinda snapshots:";
  for (std::size_t i = 0; i < snapshots.size(); ++i) {
    const MtbSnapshots& s = snapshots[i];
    text += (i == 0 ? " " : "; ") + s.device_id + " (bus id " + std::to_string(s.bus_id) +
            ") frames " + std::to_string(s.first_frame) + ".." + std::to_string(s.last_frame) +
            ", " + std::to_string(s.missing) + " missing, " + std::to_string(s.retransmissions) +
            " retransmitted";
  }
  return text;
}

}  // namespace emotion::agent::xbus

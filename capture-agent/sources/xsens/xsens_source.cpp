#include "capture-agent/sources/xsens/xsens_source.h"

#include <algorithm>
#include <boost/asio/post.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "capture-agent/sources/sensor_time.h"
#include "capture-agent/sources/spec_options.h"
#include "capture-agent/sources/xsens/xbus.h"
#include "capture-agent/sources/xsens/xbus_link.h"
#include "emotion/mutex.h"

namespace emotion::agent {
namespace asio = boost::asio;
using Clock = std::chrono::steady_clock;

namespace {

// The output may fill this share of what the line carries: the device also sends
// acknowledgements and errors, and the two ends' clocks may be a few per cent apart.
constexpr double kLineShare = 0.9;
constexpr unsigned kWiredBaud = 115200;
constexpr unsigned kBluetoothBaud = 921600;
// SetPeriod units: 1/115200 s.
constexpr double kPeriodHz = 115200.0;
// MTData2 as the agent configures it: packet counter (3 + 2), sample time fine (3 + 4) and a
// float quaternion (3 + 16), at 100 Hz.
constexpr std::size_t kMtData2Payload = 31;
constexpr double kMtData2Hz = 100;

std::string DeviceIdHex(std::uint32_t id) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%08X", id);
  return buf;
}

std::string Number(double v, int decimals = 0) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string IdList(const std::vector<std::uint32_t>& ids) {
  std::string s;
  for (std::uint32_t id : ids) s += (s.empty() ? "" : " ") + DeviceIdHex(id);
  return s;
}

// Bluetooth rfcomm ports carry no baud rate of their own: the wireless Xbus Master talks at
// 921600, whatever the host's termios says. Named rfcommN, or a link to one.
bool IsBluetoothPort(const std::string& path) {
  auto rfcomm = [](const std::filesystem::path& p) {
    return p.filename().string().rfind("rfcomm", 0) == 0;
  };
  std::error_code ec;
  const std::filesystem::path target = std::filesystem::canonical(path, ec);
  return rfcomm(path) || (!ec && rfcomm(target));
}

}  // namespace

Result<XsensOptions> ParseXsensOptions(const std::string& spec) {
  XsensOptions o;
  Result<SpecOptions> parsed = ParseSpecOptions(spec, '?', '&');
  if (!parsed.ok()) return parsed.status();
  o.path = parsed->head;
  if (o.path.empty())
    return Status::InvalidArgument("xsens: no serial port given (xsens:/dev/ttyUSB0)");
  for (const auto& [key, value] : parsed->options) {
    Result<long> n = ParseIntOption(key, value);
    if (key == "mode") {
      if (value == "auto")
        o.mode = XsensOptions::Mode::kAuto;
      else if (value == "mtdata2")
        o.mode = XsensOptions::Mode::kMtData2;
      else if (value == "legacy")
        o.mode = XsensOptions::Mode::kLegacy;
      else
        return Status::InvalidArgument("xsens: mode '" + value +
                                       "' is not auto, mtdata2 or legacy");
      continue;
    }
    if (!n.ok()) return n.status();
    if (key == "baud" && *n > 0 && *n <= 4000000)
      o.baud = static_cast<unsigned>(*n);
    else if (key == "negotiate" && (*n == 0 || *n == 1))
      o.negotiate = *n == 1;
    else if (key == "stopbits" && (*n == 1 || *n == 2))
      o.stop_bits = static_cast<unsigned>(*n);
    else if (key == "timeout_ms" && *n >= 10 && *n <= 60000)
      o.step_timeout_ms = static_cast<int>(*n);
    else if (key == "retries" && *n >= 1 && *n <= 10)
      o.retries = static_cast<int>(*n);
    else if (key == "wake_ms" && *n >= 50 && *n <= 60000)
      o.wake_ms = static_cast<int>(*n);
    else if (key == "buspower" && (*n == 0 || *n == 1))
      o.bus_power = *n == 1;
    else if (key == "period" && *n >= 225 && *n <= 65535)
      o.period = static_cast<std::uint16_t>(*n);
    else if (key == "reopen_ms" && *n >= 10 && *n <= 60000)
      o.reopen_min_ms = static_cast<int>(*n);
    else if (key == "reopen_max_ms" && *n >= 10 && *n <= 600000)
      o.reopen_max_ms = static_cast<int>(*n);
    else
      return Status::InvalidArgument(std::string("xsens: option ")
                                         .append(key)
                                         .append("=")
                                         .append(value)
                                         .append(" is unknown or out of range"));
  }
  if (o.reopen_max_ms < o.reopen_min_ms) o.reopen_max_ms = o.reopen_min_ms;
  return o;
}

// The port, the frame reader and what configuration found. Used by one thread at a time: the
// caller of Start() while configuring, then the reader thread. What configuration found is
// published under `config_mu` for the other threads (device_summary, sensors, ResetDeviceHeading).
// What configuration found on the link and the decoding of what the device then sends. Used by
// one thread at a time: the caller of Start() while configuring, then the reader thread. What
// configuration found is published under `config_mu` for the other threads (device_summary,
// sensors, ResetDeviceHeading).
struct XsensSource::Port {
  Port(std::string port_name, bool bluetooth, SampleSink& samples)
      : link(port_name, bluetooth), name(std::move(port_name)), sink(&samples) {
    link.set_sink(sink);
  }

  XbusLink link;
  const std::string name;  // "xsens:/dev/ttyUSB0", for dropped counts that belong to no sensor
  SampleSink* const sink;

  bool bus = false;
  bool mtdata2 = false;
  bool told_of_snapshots = false;  // the notice that MTw's snapshots are not read, said once
  xbus::DeviceId device_id;
  std::vector<std::uint32_t> bus_ids;  // bus order: bus id i + 1, BusData block i
  std::vector<xbus::LegacyLayout> layouts;

  // The same, for the other threads.
  struct Found {
    bool bus = false;
    xbus::DeviceId device_id;
    std::vector<std::uint32_t> bus_ids;
    std::string summary;
    unsigned baud = 0;
  };
  Mutex config_mu;
  Found found ABSL_GUARDED_BY(config_mu);

  // The device's clock: the Xbus Master's or a legacy MT's u16 sample counter at the configured
  // period, an MTData2 device's SampleTimeFine or else its packet counter. A device counts afresh
  // after each configuration, so each starts a new clock epoch.
  CounterClock counter_clock{65536, 0.01};
  CounterClock fine_clock{std::uint64_t{1} << 32, 1.0 / xbus::kSampleTimeFineHz};
  std::uint32_t clock_epoch = 0;

  // Makes sure the line carries `wire_bytes` a message `hz` times a second, with kLineShare to
  // spare. When the port's rate is too low, tries the rates above it that would do, highest first
  // (each byte on the wire is latency), with ChangeRate. Fails naming the numbers when no rate
  // will do; a bus that overflows is never streamed. True when the device was reset at a new
  // rate, so the caller configures it again there. `what` names the output ("10 MTx at 100 Hz");
  // `block_bytes`, for an Xbus Master, what one MT adds to the message.
  Result<bool> FitLink(const XsensOptions& o, std::size_t wire_bytes, double hz,
                       const std::string& what, std::size_t block_bytes) {
    const auto usable = [&](unsigned rate) {
      return xbus::LineBytesPerSecond(rate, o.stop_bits) * kLineShare;
    };
    const double need = static_cast<double>(wire_bytes) * hz;
    if (need <= usable(link.baud())) return false;
    const std::string numbers =
        what + " need " + Number(need) + " bytes/s (" + std::to_string(wire_bytes) +
        "-byte messages), more than " + std::to_string(link.baud()) + " baud 8N" +
        std::to_string(o.stop_bits) + " carries with " + Number((1 - kLineShare) * 100) +
        " % to spare (" + Number(usable(link.baud())) + " of " +
        Number(xbus::LineBytesPerSecond(link.baud(), o.stop_bits)) + " bytes/s)";
    std::string why;  // when the rate is not to be changed
    if (link.bluetooth())
      why = "a Bluetooth link has no rate the agent could change";
    else if (!o.negotiate)
      why = "negotiate=0 keeps the device's rate";
    std::vector<std::string> refused;  // what each SetBaudrate tried came to
    for (unsigned rate : kXbusRates) {
      if (link.bluetooth() || !o.negotiate) break;
      if (rate <= link.baud() || usable(rate) < need) continue;
      Result<std::optional<std::string>> tried = link.ChangeRate(o, rate);
      if (!tried.ok()) return tried.status();
      if (!tried->has_value()) {
        link.Notice(name + ": " + numbers + ": the device now talks at " + std::to_string(rate) +
                    " baud (SetBaudrate and Reset; WakeUp at the new rate, confirmed there)");
        return true;
      }
      refused.push_back(std::to_string(rate) + " " + **tried);
    }
    if (why.empty() && refused.empty()) why = "no rate up to 921600 baud carries that";
    if (!refused.empty())
      why += (why.empty() ? "" : "; ") + std::string("SetBaudrate ") + ListedWithAnd(refused);
    // What would fit at the rate there is.
    const double max_hz = usable(link.baud()) / static_cast<double>(wire_bytes);
    std::string fix;
    if (!mtdata2) {
      const double period = std::ceil(kPeriodHz / max_hz);
      if (period <= 65535)
        fix = "period=" + Number(period) + " (" + Number(kPeriodHz / period, 1) + " Hz)";
    }
    if (block_bytes > 0) {
      const double per_message = usable(link.baud()) / hz;
      const double mts =
          std::floor((per_message - static_cast<double>(xbus::WireBytes(2))) / block_bytes);
      if (mts >= 1)
        fix += (fix.empty() ? "" : " or ") + std::string("at most ") + Number(mts) + " MTx";
    }
    return Status::FailedPrecondition(name + ": " + numbers + "; " + why +
                                      ": not streaming output that would overflow the line" +
                                      (fix.empty() ? "" : "; use " + fix));
  }

  Status Configure(const XsensOptions& o) {
    ++clock_epoch;
    fine_clock.Reset();
    if (Status s = link.EnterConfig(o); !s.ok()) return s;
    Result<xbus::Message> did =
        link.Transact(xbus::kMasterBid, xbus::kReqDid, {}, xbus::kDeviceId, o);
    if (!did.ok()) return did.status();
    Result<xbus::DeviceId> id = xbus::ParseDeviceId(did->data);
    if (!id.ok()) return id.status().WithContext(name);
    device_id = *id;
    bus = xbus::IsXbusMaster(*id);
    {
      MutexLock config(config_mu);
      found.device_id = device_id;
      found.bus = bus;
    }

    // Configured, then the line fitted to the output; a device reset at a new rate for it is
    // configured again there (a reset keeps what was stored, but nothing is taken on trust), and
    // then fits.
    for (int pass = 0; pass < 2; ++pass) {
      mtdata2 = false;
      std::size_t payload = 0;
      double hz = kPeriodHz / o.period;
      std::string what;
      std::size_t block_bytes = 0;
      if (bus) {
        if (Status s = ConfigureBus(o, payload); !s.ok()) return s;
        what = std::to_string(bus_ids.size()) + " MTx at " +
               Number(hz, hz == std::floor(hz) ? 0 : 1) + " Hz";
        block_bytes = layouts.front().BlockBytes();
      } else {
        if (Status s = ConfigureSingle(o, payload); !s.ok()) return s;
        if (mtdata2) hz = kMtData2Hz;
        what = std::string(mtdata2 ? "MTData2" : "MTData") + " at " +
               Number(hz, hz == std::floor(hz) ? 0 : 1) + " Hz";
      }
      Result<bool> reset = FitLink(o, xbus::WireBytes(payload), hz, what, block_bytes);
      if (!reset.ok()) return reset.status();
      if (!*reset) break;
    }

    const std::string at =
        " at " + std::to_string(link.baud()) + " baud" + (link.bluetooth() ? " (Bluetooth)" : "");
    {
      MutexLock config(config_mu);
      if (bus) {
        found.summary = "Xbus Master " + device_id.Hex() + " with " +
                        std::to_string(bus_ids.size()) + " MTx" + at;
      } else {
        found.summary = std::string(mtdata2 ? "MTi " : "MT ") + device_id.Hex() +
                        (mtdata2 ? " (MTData2)" : " (MTData)") + at;
      }
      found.baud = link.baud();
    }
    // The MTData2 packet counter counts packets of the 100 Hz output configured above.
    counter_clock = CounterClock(65536, !bus && mtdata2 ? 1.0 / kMtData2Hz : o.period / kPeriodHz);
    return link.Ack(xbus::kMasterBid, xbus::kGoToMeasurement, {}, o);
  }

  // InitBus, the master's Configuration for the bus order, each MT's output, the period. Sets
  // `payload` to the BusData size the configured output makes.
  Status ConfigureBus(const XsensOptions& o, std::size_t& payload) {
    if (o.bus_power) {
      std::vector<std::uint8_t> on;
      xbus::AppendU16(on, 1);
      if (Status s = link.Ack(xbus::kMasterBid, xbus::kBusPower, on, o); !s.ok()) return s;
    }
    Result<xbus::Message> init =
        link.Transact(xbus::kMasterBid, xbus::kInitBus, {}, xbus::kInitBusResults, o);
    if (!init.ok()) return init.status();
    Result<std::vector<std::uint32_t>> listed = xbus::ParseDeviceIds(init->data);
    if (!listed.ok()) return listed.status().WithContext(name + ": InitBusResults");
    if (listed->empty())
      return Status::FailedPrecondition(name + ": the Xbus Master found no MTx on its bus");

    // The Configuration is what Xsens' host code takes the bus order from, and BusData follows it.
    Result<xbus::Message> conf =
        link.Transact(xbus::kMasterBid, xbus::kReqConfiguration, {}, xbus::kConfiguration, o);
    if (!conf.ok()) return conf.status();
    Result<xbus::BusConfiguration> c = xbus::ParseConfiguration(conf->data);
    if (!c.ok()) return c.status().WithContext(name + ": Configuration");
    std::vector<std::uint32_t> order;
    for (const xbus::ConfiguredDevice& d : c->devices) {
      if (std::find(order.begin(), order.end(), d.device_id) != order.end()) {
        return Status::Corrupt(name + ": the Xbus Master's configuration lists MT " +
                               DeviceIdHex(d.device_id) + " twice");
      }
      order.push_back(d.device_id);
    }
    if (order.empty()) {
      return Status::FailedPrecondition(
          name + ": the Xbus Master's configuration lists no MTx (InitBusResults listed " +
          std::to_string(listed->size()) + ")");
    }
    if (c->master_id != device_id.value) {
      link.Notice(name + ": the Xbus Master's configuration names master " +
                  DeviceIdHex(c->master_id) + ", its DeviceID " + device_id.Hex());
    }
    if (order != *listed) {
      link.Notice(name +
                  ": InitBusResults and the Xbus Master's configuration disagree on the MTx "
                  "(InitBusResults: " +
                  IdList(*listed) + "; configuration, in bus order: " + IdList(order) +
                  "); bus positions are taken from the configuration, the order BusData has");
    }
    bus_ids = order;
    {
      MutexLock config(config_mu);
      found.bus_ids = order;
    }

    layouts.clear();
    // Quaternions only; the MTs' own sample counters off (the master counts).
    std::vector<std::uint8_t> mode, settings;
    xbus::AppendU16(mode, xbus::kOutputModeOrientation);
    xbus::AppendU32(settings, xbus::kSettingsQuaternionFloat);
    const xbus::LegacyLayout layout =
        *xbus::LegacyLayout::From(xbus::kOutputModeOrientation, xbus::kSettingsQuaternionFloat);
    payload = 2;
    for (std::size_t i = 0; i < bus_ids.size(); ++i) {
      const auto bid = static_cast<std::uint8_t>(i + 1);
      if (Status s = link.Ack(bid, xbus::kSetOutputMode, mode, o); !s.ok()) return s;
      if (Status s = link.Ack(bid, xbus::kSetOutputSettings, settings, o); !s.ok()) return s;
      Result<xbus::Message> len =
          link.Transact(bid, xbus::kReqDataLength, {}, xbus::kDataLength, o);
      if (!len.ok()) return len.status();
      if (len->data.size() != 2 || xbus::ReadU16(len->data.data()) != layout.BlockBytes()) {
        return Status::Unsupported(name + ": bus device " + std::to_string(bid) +
                                   " reports a data length other than the " +
                                   std::to_string(layout.BlockBytes()) + " bytes of a quaternion");
      }
      layouts.push_back(layout);
      payload += layout.BlockBytes();
    }
    std::vector<std::uint8_t> period;
    xbus::AppendU16(period, o.period);
    return link.Ack(xbus::kMasterBid, xbus::kSetPeriod, period, o);
  }

  // A single MTi or MTx: MTData2 when it takes SetOutputConfiguration, else legacy MTData.
  // Sets `payload` to the data message's size.
  Status ConfigureSingle(const XsensOptions& o, std::size_t& payload) {
    mtdata2 = false;
    if (o.mode != XsensOptions::Mode::kLegacy) {
      // Quaternion at 100 Hz, packet counter and sample time fine with every packet (0xFFFF).
      std::vector<std::uint8_t> config;
      for (auto [id, rate] : {std::pair<std::uint16_t, std::uint16_t>{0x2010, 100},
                              {0x1020, 0xFFFF},
                              {0x1060, 0xFFFF}}) {
        xbus::AppendU16(config, id);
        xbus::AppendU16(config, rate);
      }
      Status s = link.Ack(xbus::kMasterBid, xbus::kSetOutputConfiguration, config, o);
      if (s.ok())
        mtdata2 = true;
      else if (o.mode == XsensOptions::Mode::kMtData2)
        return s;
    }
    if (mtdata2) {
      payload = kMtData2Payload;
      return Status::Ok();
    }
    std::vector<std::uint8_t> mode, settings, period, skip;
    xbus::AppendU16(mode, xbus::kOutputModeOrientation);
    xbus::AppendU32(settings, xbus::kSettingsSampleCounter);
    xbus::AppendU16(period, o.period);
    xbus::AppendU16(skip, 0);
    if (Status s = link.Ack(xbus::kMasterBid, xbus::kSetOutputMode, mode, o); !s.ok()) return s;
    if (Status s = link.Ack(xbus::kMasterBid, xbus::kSetOutputSettings, settings, o); !s.ok())
      return s;
    if (Status s = link.Ack(xbus::kMasterBid, xbus::kSetPeriod, period, o); !s.ok()) return s;
    // Every sample: a skip factor stored as 0xFFFF leaves the MT sending only when polled.
    Result<xbus::Message> skipped =
        link.Transact(xbus::kMasterBid, xbus::kSetOutputSkipFactor, skip,
                      xbus::kSetOutputSkipFactor + 1, o, XbusLink::OnError::kReturn);
    if (!skipped.ok()) return skipped.status();
    if (skipped->mid == xbus::kError) {
      // A device without the command has no skip factor to be stuck at.
      link.Notice(name + ": SetOutputSkipFactor (0xD4) refused (" + xbus::DescribeError(*skipped) +
                  "); going on");
    }
    layouts = {
        *xbus::LegacyLayout::From(xbus::kOutputModeOrientation, xbus::kSettingsSampleCounter)};
    payload = layouts[0].BlockBytes();
    return Status::Ok();
  }

  // Source time of a message's counter; kNoSourceTime without one.
  double SourceTime(const xbus::OrientationSample& s, Clock::time_point arrival) {
    if (s.sample_time_fine) return fine_clock.Read(*s.sample_time_fine, arrival);
    if (s.counter) return counter_clock.Read(*s.counter, arrival);
    return kNoSourceTime;
  }

  void Deliver(std::vector<SensorSample>& samples, const xbus::OrientationSample& s,
               const std::string& id_hex, std::size_t bus_position, Clock::time_point arrival,
               double source_time_s) {
    if (s.snapshot) return DropSnapshot(*s.snapshot);
    const std::string key = "xsens:" + id_hex;
    if (!s.orientation) {
      sink->OnDropped(key, "packet has no orientation");
      return;
    }
    Result<Quat> q = CheckedUnit(*s.orientation);
    if (!q.ok()) {
      sink->OnDropped(key, q.status().message());
      return;
    }
    SensorSample sample;
    sample.sensor = key;
    sample.orientation = *q;
    sample.arrival = arrival;
    sample.source_time_s = source_time_s;
    sample.clock_epoch = clock_epoch;
    if (bus_position > 0) sample.position = "xsens:bus" + std::to_string(bus_position);
    samples.push_back(std::move(sample));
  }

  // An MTw's snapshot is counted against the MTw that sent it, not the station; the first one
  // also says why, and what to do instead.
  void DropSnapshot(const xbus::OrientationSample::Snapshot& snapshot) {
    sink->OnDropped(
        "xsens:" + DeviceIdHex(snapshot.device_id),
        "Awinda snapshot (frame " + std::to_string(snapshot.frame) + "), not an orientation");
    if (told_of_snapshots) return;
    told_of_snapshots = true;
    sink->OnNotice(name + ": MTw " + DeviceIdHex(snapshot.device_id) +
                   " sends Awinda snapshots, which the agent does not read as orientations yet "
                   "(docs/capture-agent.md, \"Xsens MTw and the Awinda station\"); record the "
                   "MTw with MT Manager and import its text exports (emotionctl take import "
                   "--format mtmanager)");
  }

  void Dispatch(const xbus::Message& m, Clock::time_point arrival) {
    std::vector<SensorSample> samples;
    if (m.mid == xbus::kMtData && bus) {
      Result<xbus::BusData> data = xbus::ParseBusData(m.data, layouts);
      if (!data.ok()) return sink->OnDropped(name, data.status().message());
      const double t = counter_clock.Read(data->counter, arrival);
      for (std::size_t i = 0; i < data->devices.size(); ++i) {
        Deliver(samples, data->devices[i], DeviceIdHex(bus_ids[i]), i + 1, arrival, t);
      }
    } else if (m.mid == xbus::kMtData && !bus && !layouts.empty()) {
      Result<xbus::OrientationSample> s = xbus::ParseLegacyBlock(m.data, layouts[0]);
      if (!s.ok()) return sink->OnDropped(name, s.status().message());
      Deliver(samples, *s, device_id.Hex(), 0, arrival, SourceTime(*s, arrival));
    } else if (m.mid == xbus::kMtData2) {
      Result<xbus::OrientationSample> s = xbus::ParseMtData2(m.data);
      if (!s.ok()) return sink->OnDropped(name, s.status().message());
      Deliver(samples, *s, device_id.Hex(), 0, arrival, SourceTime(*s, arrival));
    } else if (m.mid == xbus::kError) {
      sink->OnNotice(name + ": device reports " + xbus::DescribeError(m));
    }
    if (!samples.empty()) sink->OnSamples(samples, true);
  }
};

XsensSource::XsensSource(XsensOptions options) : options_(std::move(options)) {}
XsensSource::~XsensSource() { Stop(); }

std::string XsensSource::Describe() const { return "xsens:" + options_.path; }

std::string XsensSource::device_summary() const {
  if (!port_) return "";
  MutexLock lock(port_->config_mu);
  return port_->found.summary;
}

std::vector<XsensSource::Sensor> XsensSource::sensors() const {
  std::vector<Sensor> out;
  if (!port_) return out;
  MutexLock lock(port_->config_mu);
  if (port_->found.bus) {
    for (std::size_t i = 0; i < port_->found.bus_ids.size(); ++i) {
      const std::string id = DeviceIdHex(port_->found.bus_ids[i]);
      out.push_back({id, 4, "xsens:" + id, "xsens:bus" + std::to_string(i + 1)});
    }
  } else {
    const std::string id = port_->found.device_id.Hex();
    out.push_back({id, port_->found.device_id.bytes, "xsens:" + id, ""});
  }
  return out;
}

unsigned XsensSource::link_baud() const {
  if (!port_) return 0;
  MutexLock lock(port_->config_mu);
  return port_->found.baud;
}

unsigned XsensSource::StartBaud() const {
  if (options_.baud) return options_.baud;
  return IsBluetoothPort(options_.path) ? kBluetoothBaud : kWiredBaud;
}

std::string XsensSource::Trouble() const {
  MutexLock lock(mu_);
  return trouble_;
}

void XsensSource::SetTrouble(std::string text) {
  MutexLock lock(mu_);
  trouble_ = std::move(text);
}

Status XsensSource::Start(SampleSink& sink) {
  Stop();
  port_ = std::make_unique<Port>(Describe(), IsBluetoothPort(options_.path), sink);
  Port& p = *port_;
  Status s = p.link.Open(options_, StartBaud());
  if (s.ok()) s = p.Configure(options_);
  if (!s.ok()) {
    port_.reset();
    return s;
  }
  SetTrouble("");
  stop_ = false;
  reader_ = std::thread([this] { ReadLoop(); });
  return Status::Ok();
}

void XsensSource::ReadLoop() {
  Port& port = *port_;
  while (!stop_) {
    Result<bool> r = port.link.ReadUntil(Clock::now() + std::chrono::milliseconds(100));
    if (!r.ok()) {
      Reopen(r.status().message());
      continue;
    }
    const Clock::time_point arrival = Clock::now();
    while (std::optional<xbus::Message> m = port.link.Next()) {
      if (m->mid == xbus::kWakeUp) {
        // The device restarted (power loss on the bus): configure it again.
        port.sink->OnNotice(port.name + ": the device restarted; configuring it again");
        if (Status s = port.Configure(options_); !s.ok()) port.sink->OnNotice(s.message());
        continue;
      }
      port.Dispatch(*m, arrival);
    }
  }
}

void XsensSource::Reopen(const std::string& why) {
  Port& port = *port_;
  port.link.Close();
  SetTrouble("device lost, reopening");
  port.sink->OnNotice(why + ": the device is gone; recording goes on, and " + options_.path +
                      " is opened again every " + std::to_string(options_.reopen_min_ms) +
                      " ms doubling to " + std::to_string(options_.reopen_max_ms) +
                      " ms until it answers");
  auto backoff = std::chrono::milliseconds(options_.reopen_min_ms);
  std::string said;
  for (;;) {
    {
      MutexLock lock(mu_);
      if (stop_cv_.WaitFor(lock, backoff, [this] { return stop_.load(); })) return;
    }
    Status s = port.link.Open(options_, StartBaud());
    if (s.ok()) s = port.Configure(options_);
    if (s.ok()) break;
    port.link.Close();
    // Each different reason once: the port missing, then present but not answering, ...
    if (s.message() != said) {
      said = s.message();
      port.sink->OnNotice(said + "; trying again");
    }
    backoff = std::min(backoff * 2, std::chrono::milliseconds(options_.reopen_max_ms));
  }
  SetTrouble("");
  port.sink->OnNotice(port.name + ": the device is back (" + device_summary() +
                      "), configured again; streaming");
}

void XsensSource::Stop() {
  {
    MutexLock lock(mu_);
    stop_ = true;
  }
  stop_cv_.NotifyAll();
  if (reader_.joinable()) reader_.join();
  port_.reset();
}

Status XsensSource::ResetDeviceHeading() {
  if (!port_ || !reader_.joinable())
    return Status::FailedPrecondition(Describe() + " is not streaming");
  if (std::string trouble = Trouble(); !trouble.empty())
    return Status::FailedPrecondition(Describe() + ": " + trouble);
  std::vector<std::uint8_t> heading;
  xbus::AppendU16(heading, 1);
  std::vector<std::uint8_t> frames;
  MutexLock config(port_->config_mu);
  const bool bus = port_->found.bus;
  const std::size_t n = bus ? port_->found.bus_ids.size() : 1;
  config.Unlock();
  for (std::size_t i = 0; i < n; ++i) {
    const auto bid = bus ? static_cast<std::uint8_t>(i + 1) : xbus::kMasterBid;
    const std::vector<std::uint8_t> f = xbus::Encode(bid, xbus::kResetOrientation, heading);
    frames.insert(frames.end(), f.begin(), f.end());
  }
  // Written from the reader's thread, which owns the port; the acks are read and ignored there.
  Port* p = port_.get();
  asio::post(p->link.io(), [p, frames = std::move(frames)] { (void)p->link.Write(frames); });
  return Status::Ok();
}

}  // namespace emotion::agent

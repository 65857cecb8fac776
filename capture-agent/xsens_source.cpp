#include "xsens_source.h"

#include <sys/ioctl.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/serial_port.hpp>
#include <boost/asio/write.hpp>
#include <cstdio>
#include <mutex>
#include <vector>

#include "options.h"
#include "sensor_time.h"
#include "xbus.h"

namespace emotion::agent {
namespace asio = boost::asio;
using Clock = std::chrono::steady_clock;

namespace {

std::string DeviceIdHex(std::uint32_t id) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%08X", id);
  return buf;
}

}  // namespace

Result<XsensOptions> ParseXsensOptions(const std::string& spec) {
  XsensOptions o;
  Result<SpecOptions> parsed = ParseSpecOptions(spec, '?', '&');
  if (!parsed.ok()) return parsed.status();
  o.path = parsed->head;
  if (o.path.empty()) return Status::InvalidArgument("xsens: no serial port given (xsens:/dev/ttyUSB0)");
  for (const auto& [key, value] : parsed->options) {
    Result<long> n = ParseIntOption(key, value);
    if (key == "mode") {
      if (value == "auto") o.mode = XsensOptions::Mode::kAuto;
      else if (value == "mtdata2") o.mode = XsensOptions::Mode::kMtData2;
      else if (value == "legacy") o.mode = XsensOptions::Mode::kLegacy;
      else return Status::InvalidArgument("xsens: mode '" + value + "' is not auto, mtdata2 or legacy");
      continue;
    }
    if (!n.ok()) return n.status();
    if (key == "baud" && *n > 0 && *n <= 4000000) o.baud = static_cast<unsigned>(*n);
    else if (key == "stopbits" && (*n == 1 || *n == 2)) o.stop_bits = static_cast<unsigned>(*n);
    else if (key == "timeout_ms" && *n >= 10 && *n <= 60000) o.step_timeout_ms = static_cast<int>(*n);
    else if (key == "retries" && *n >= 1 && *n <= 10) o.retries = static_cast<int>(*n);
    else if (key == "buspower" && (*n == 0 || *n == 1)) o.bus_power = *n == 1;
    else if (key == "period" && *n >= 225 && *n <= 65535) o.period = static_cast<std::uint16_t>(*n);
    else if (key == "reopen_ms" && *n >= 10 && *n <= 60000) o.reopen_min_ms = static_cast<int>(*n);
    else if (key == "reopen_max_ms" && *n >= 10 && *n <= 600000) o.reopen_max_ms = static_cast<int>(*n);
    else return Status::InvalidArgument("xsens: option " + key + "=" + value + " is unknown or out of range");
  }
  if (o.reopen_max_ms < o.reopen_min_ms) o.reopen_max_ms = o.reopen_min_ms;
  return o;
}

// The port, the frame reader and what configuration found. Used by one thread at a time: the
// caller of Start() while configuring, then the reader thread; what configuration found is also
// read by other threads (device_summary, ResetDeviceHeading) under `config_mu`.
struct XsensSource::Port {
  asio::io_context io;
  asio::serial_port serial{io};
  xbus::FrameReader reader;
  std::uint64_t reported_bad_checksums = 0;
  std::uint64_t reported_skipped = 0;

  bool bus = false;
  bool mtdata2 = false;
  std::uint32_t device_id = 0;
  std::vector<std::uint32_t> bus_ids;
  std::vector<xbus::LegacyLayout> layouts;
  std::string summary;
  std::mutex config_mu;  // guards bus, bus_ids, summary against readers on other threads
  std::string name;  // "xsens:/dev/ttyUSB0", for dropped counts that belong to no sensor
  SampleSink* sink = nullptr;

  // The device's clock: the Xbus Master's or a legacy MT's u16 sample counter at the configured
  // period, an MTData2 device's SampleTimeFine or else its packet counter. A device counts afresh
  // after each configuration, so each starts a new clock epoch.
  CounterClock counter_clock{65536, 0.01};
  CounterClock fine_clock{std::uint64_t{1} << 32, 1.0 / xbus::kSampleTimeFineHz};
  std::uint32_t clock_epoch = 0;

  // Opens `o.path` at 8 data bits, no parity, `o.stop_bits`, and raises RTS.
  Status Open(const XsensOptions& o) {
    boost::system::error_code ec;
    serial.open(o.path, ec);
    if (ec) return Status::Io(name + ": cannot open: " + ec.message());
    using asio::serial_port_base;
    serial.set_option(serial_port_base::baud_rate(o.baud), ec);
    if (!ec) serial.set_option(serial_port_base::character_size(8), ec);
    if (!ec) serial.set_option(serial_port_base::parity(serial_port_base::parity::none), ec);
    if (!ec) {
      serial.set_option(serial_port_base::stop_bits(o.stop_bits == 2 ? serial_port_base::stop_bits::two
                                                                     : serial_port_base::stop_bits::one), ec);
    }
    if (!ec) serial.set_option(serial_port_base::flow_control(serial_port_base::flow_control::none), ec);
    if (ec) {
      Close();
      return Status::Io(name + ": cannot set " + std::to_string(o.baud) + " 8N" + std::to_string(o.stop_bits) + ": " +
                        ec.message());
    }
    // The Xbus Master is powered through RTS in Xsens' host code; a port without modem lines
    // (a pseudo-terminal, some adapters) refuses, which is harmless.
    int rts = TIOCM_RTS;
    (void)::ioctl(serial.native_handle(), TIOCMBIS, &rts);
    return Status::Ok();
  }

  // Closes the port and forgets bytes of a frame that was cut off with it.
  void Close() {
    boost::system::error_code ec;
    serial.close(ec);
    reader = xbus::FrameReader();
    reported_bad_checksums = 0;
    reported_skipped = 0;
  }

  Status Write(const std::vector<std::uint8_t>& frame) {
    boost::system::error_code ec;
    asio::write(serial, asio::buffer(frame), ec);
    if (ec) return Status::Io(name + ": write failed: " + ec.message());
    return Status::Ok();
  }

  // Reads what arrives before `deadline` into the frame reader. False on timeout.
  Result<bool> ReadUntil(Clock::time_point deadline) {
    std::uint8_t buf[512];
    boost::system::error_code result;
    std::size_t got = 0;
    bool done = false;
    serial.async_read_some(asio::buffer(buf), [&](const boost::system::error_code& ec, std::size_t n) {
      result = ec;
      got = n;
      done = true;
    });
    io.restart();
    io.run_until(deadline);
    if (!done) {
      serial.cancel();
      io.restart();
      io.run();  // completes the cancelled read
      if (got == 0) return false;
    }
    if (result && result != asio::error::operation_aborted) {
      return Status::Io(name + ": read failed: " + result.message());
    }
    reader.Feed(std::span<const std::uint8_t>(buf, got));
    ReportCorruption();
    return got > 0;
  }

  void ReportCorruption() {
    if (!sink) return;
    while (reported_bad_checksums < reader.bad_checksums()) {
      ++reported_bad_checksums;
      sink->OnDropped(name, "bad checksum");
    }
    if (reported_skipped != reader.skipped_bytes()) {
      reported_skipped = reader.skipped_bytes();
    }
  }

  // Sends a request and waits for `expect` from `bid`, answering WakeUp on the way. An Error
  // message from the device fails the step with its code; silence fails naming the step.
  Result<xbus::Message> Transact(std::uint8_t bid, std::uint8_t mid, std::span<const std::uint8_t> data,
                                 std::uint8_t expect, const XsensOptions& o) {
    const std::string step = xbus::MidName(mid) + (bid == xbus::kMasterBid ? "" : " to bus device " + std::to_string(bid));
    for (int attempt = 0; attempt < o.retries; ++attempt) {
      if (Status s = Write(xbus::Encode(bid, mid, data)); !s.ok()) return s;
      const auto deadline = Clock::now() + std::chrono::milliseconds(o.step_timeout_ms);
      while (Clock::now() < deadline) {
        while (std::optional<xbus::Message> m = reader.Next()) {
          if (m->mid == xbus::kWakeUp) {
            if (Status s = Write(xbus::Encode(xbus::kMasterBid, xbus::kWakeUpAck)); !s.ok()) return s;
            continue;
          }
          if (m->mid == xbus::kError) {
            return Status::FailedPrecondition(name + ": " + step + " refused: " + xbus::DescribeError(*m));
          }
          if (m->mid == expect && m->bid == bid) return std::move(*m);
        }
        Result<bool> r = ReadUntil(deadline);
        if (!r.ok()) return r.status();
      }
    }
    return Status::FailedPrecondition(name + ": no answer to " + step + " within " +
                                      std::to_string(o.step_timeout_ms) + " ms (" +
                                      std::to_string(o.retries) + " attempts)");
  }

  Status Ack(std::uint8_t bid, std::uint8_t mid, std::span<const std::uint8_t> data, const XsensOptions& o) {
    Result<xbus::Message> r = Transact(bid, mid, data, static_cast<std::uint8_t>(mid + 1), o);
    return r.ok() ? Status::Ok() : r.status();
  }

  Status Configure(const XsensOptions& o) {
    ++clock_epoch;
    fine_clock.Reset();
    if (Status s = Ack(xbus::kMasterBid, xbus::kGoToConfig, {}, o); !s.ok()) return s;
    Result<xbus::Message> did = Transact(xbus::kMasterBid, xbus::kReqDid, {}, xbus::kDeviceId, o);
    if (!did.ok()) return did.status();
    if (did->data.size() != 4) return Status::Corrupt(name + ": DeviceID has " + std::to_string(did->data.size()) + " bytes");
    std::unique_lock config(config_mu);
    device_id = xbus::ReadU32(did->data.data());
    bus = xbus::IsXbusMaster(device_id);
    config.unlock();

    std::vector<std::uint8_t> period;
    xbus::AppendU16(period, o.period);
    std::vector<std::uint8_t> mode;
    xbus::AppendU16(mode, xbus::kOutputModeOrientation);

    if (bus) {
      if (o.bus_power) {
        std::vector<std::uint8_t> on;
        xbus::AppendU16(on, 1);
        if (Status s = Ack(xbus::kMasterBid, xbus::kBusPower, on, o); !s.ok()) return s;
      }
      Result<xbus::Message> init = Transact(xbus::kMasterBid, xbus::kInitBus, {}, xbus::kInitBusResults, o);
      if (!init.ok()) return init.status();
      Result<std::vector<std::uint32_t>> ids = xbus::ParseDeviceIds(init->data);
      if (!ids.ok()) return ids.status().WithContext(name + ": InitBusResults");
      if (ids->empty()) return Status::FailedPrecondition(name + ": the Xbus Master found no MTx on its bus");
      config.lock();
      bus_ids = *ids;
      config.unlock();
      layouts.clear();
      // Quaternions only; the MTs' own sample counters off (the master counts).
      std::vector<std::uint8_t> settings;
      xbus::AppendU32(settings, xbus::kSettingsQuaternionFloat);
      for (std::size_t i = 0; i < bus_ids.size(); ++i) {
        const auto bid = static_cast<std::uint8_t>(i + 1);
        if (Status s = Ack(bid, xbus::kSetOutputMode, mode, o); !s.ok()) return s;
        if (Status s = Ack(bid, xbus::kSetOutputSettings, settings, o); !s.ok()) return s;
        Result<xbus::LegacyLayout> layout = xbus::LegacyLayout::From(xbus::kOutputModeOrientation, xbus::kSettingsQuaternionFloat);
        Result<xbus::Message> len = Transact(bid, xbus::kReqDataLength, {}, xbus::kDataLength, o);
        if (!len.ok()) return len.status();
        if (len->data.size() != 2 || xbus::ReadU16(len->data.data()) != layout->BlockBytes()) {
          return Status::Unsupported(name + ": bus device " + std::to_string(bid) + " reports a data length other than the " +
                                     std::to_string(layout->BlockBytes()) + " bytes of a quaternion");
        }
        layouts.push_back(*layout);
      }
      if (Status s = Ack(xbus::kMasterBid, xbus::kSetPeriod, period, o); !s.ok()) return s;
      config.lock();
      summary = "Xbus Master " + DeviceIdHex(device_id) + " with " + std::to_string(bus_ids.size()) + " MTx";
      config.unlock();
    } else {
      mtdata2 = false;
      if (o.mode != XsensOptions::Mode::kLegacy) {
        // Quaternion at 100 Hz, packet counter and sample time fine with every packet (0xFFFF).
        std::vector<std::uint8_t> config;
        for (auto [id, rate] : {std::pair<std::uint16_t, std::uint16_t>{0x2010, 100}, {0x1020, 0xFFFF}, {0x1060, 0xFFFF}}) {
          xbus::AppendU16(config, id);
          xbus::AppendU16(config, rate);
        }
        Status s = Ack(xbus::kMasterBid, xbus::kSetOutputConfiguration, config, o);
        if (s.ok()) mtdata2 = true;
        else if (o.mode == XsensOptions::Mode::kMtData2) return s;
      }
      if (!mtdata2) {
        std::vector<std::uint8_t> settings;
        xbus::AppendU32(settings, xbus::kSettingsSampleCounter);
        if (Status s = Ack(xbus::kMasterBid, xbus::kSetOutputMode, mode, o); !s.ok()) return s;
        if (Status s = Ack(xbus::kMasterBid, xbus::kSetOutputSettings, settings, o); !s.ok()) return s;
        if (Status s = Ack(xbus::kMasterBid, xbus::kSetPeriod, period, o); !s.ok()) return s;
        layouts = {*xbus::LegacyLayout::From(xbus::kOutputModeOrientation, xbus::kSettingsSampleCounter)};
      }
      config.lock();
      summary = std::string(mtdata2 ? "MTi " : "MT ") + DeviceIdHex(device_id) + (mtdata2 ? " (MTData2)" : " (MTData)");
      config.unlock();
    }
    // The MTData2 packet counter counts packets of the 100 Hz output configured above.
    counter_clock = CounterClock(65536, !bus && mtdata2 ? 0.01 : o.period / 115200.0);
    return Ack(xbus::kMasterBid, xbus::kGoToMeasurement, {}, o);
  }

  // Source time of a message's counter; kNoSourceTime without one.
  double SourceTime(const xbus::OrientationSample& s, Clock::time_point arrival) {
    if (s.sample_time_fine) return fine_clock.Read(*s.sample_time_fine, arrival);
    if (s.counter) return counter_clock.Read(*s.counter, arrival);
    return kNoSourceTime;
  }

  void Deliver(std::vector<SensorSample>& samples, const xbus::OrientationSample& s, std::uint32_t id,
               std::size_t bus_position, Clock::time_point arrival, double source_time_s) {
    const std::string key = "xsens:" + DeviceIdHex(id);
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

  void Dispatch(const xbus::Message& m, Clock::time_point arrival) {
    std::vector<SensorSample> samples;
    if (m.mid == xbus::kMtData && bus) {
      Result<xbus::BusData> data = xbus::ParseBusData(m.data, layouts);
      if (!data.ok()) return sink->OnDropped(name, data.status().message());
      const double t = counter_clock.Read(data->counter, arrival);
      for (std::size_t i = 0; i < data->devices.size(); ++i) Deliver(samples, data->devices[i], bus_ids[i], i + 1, arrival, t);
    } else if (m.mid == xbus::kMtData && !bus && !layouts.empty()) {
      Result<xbus::OrientationSample> s = xbus::ParseLegacyBlock(m.data, layouts[0]);
      if (!s.ok()) return sink->OnDropped(name, s.status().message());
      Deliver(samples, *s, device_id, 0, arrival, SourceTime(*s, arrival));
    } else if (m.mid == xbus::kMtData2) {
      Result<xbus::OrientationSample> s = xbus::ParseMtData2(m.data);
      if (!s.ok()) return sink->OnDropped(name, s.status().message());
      Deliver(samples, *s, device_id, 0, arrival, SourceTime(*s, arrival));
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
  std::lock_guard lock(port_->config_mu);
  return port_->summary;
}

std::string XsensSource::Trouble() const {
  std::lock_guard lock(mu_);
  return trouble_;
}

void XsensSource::SetTrouble(std::string text) {
  std::lock_guard lock(mu_);
  trouble_ = std::move(text);
}

Status XsensSource::Start(SampleSink& sink) {
  Stop();
  port_ = std::make_unique<Port>();
  Port& p = *port_;
  p.name = Describe();
  p.sink = &sink;
  Status s = p.Open(options_);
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
    Result<bool> r = port.ReadUntil(Clock::now() + std::chrono::milliseconds(100));
    if (!r.ok()) {
      Reopen(r.status().message());
      continue;
    }
    const Clock::time_point arrival = Clock::now();
    while (std::optional<xbus::Message> m = port.reader.Next()) {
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
  port.Close();
  SetTrouble("device lost, reopening");
  port.sink->OnNotice(why + ": the device is gone; recording goes on, and " + options_.path +
                      " is opened again every " + std::to_string(options_.reopen_min_ms) + " ms doubling to " +
                      std::to_string(options_.reopen_max_ms) + " ms until it answers");
  auto backoff = std::chrono::milliseconds(options_.reopen_min_ms);
  std::string said;
  for (;;) {
    {
      std::unique_lock lock(mu_);
      if (stop_cv_.wait_for(lock, backoff, [this] { return stop_.load(); })) return;
    }
    Status s = port.Open(options_);
    if (s.ok()) s = port.Configure(options_);
    if (s.ok()) break;
    port.Close();
    // Each different reason once: the port missing, then present but not answering, ...
    if (s.message() != said) {
      said = s.message();
      port.sink->OnNotice(said + "; trying again");
    }
    backoff = std::min(backoff * 2, std::chrono::milliseconds(options_.reopen_max_ms));
  }
  SetTrouble("");
  port.sink->OnNotice(port.name + ": the device is back (" + device_summary() + "), configured again; streaming");
}

void XsensSource::Stop() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  stop_cv_.notify_all();
  if (reader_.joinable()) reader_.join();
  port_.reset();
}

Status XsensSource::ResetDeviceHeading() {
  if (!port_ || !reader_.joinable()) return Status::FailedPrecondition(Describe() + " is not streaming");
  if (std::string trouble = Trouble(); !trouble.empty()) return Status::FailedPrecondition(Describe() + ": " + trouble);
  std::vector<std::uint8_t> heading;
  xbus::AppendU16(heading, 1);
  std::vector<std::uint8_t> frames;
  std::unique_lock config(port_->config_mu);
  const bool bus = port_->bus;
  const std::size_t n = bus ? port_->bus_ids.size() : 1;
  config.unlock();
  for (std::size_t i = 0; i < n; ++i) {
    const auto bid = bus ? static_cast<std::uint8_t>(i + 1) : xbus::kMasterBid;
    const std::vector<std::uint8_t> f = xbus::Encode(bid, xbus::kResetOrientation, heading);
    frames.insert(frames.end(), f.begin(), f.end());
  }
  // Written from the reader's thread, which owns the port; the acks are read and ignored there.
  Port* p = port_.get();
  asio::post(p->io, [p, frames = std::move(frames)] { (void)p->Write(frames); });
  return Status::Ok();
}

}  // namespace emotion::agent

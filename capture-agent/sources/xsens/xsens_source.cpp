#include "capture-agent/sources/xsens/xsens_source.h"

#include <sys/ioctl.h>
#include <termios.h>

#include <algorithm>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/serial_port.hpp>
#include <boost/asio/write.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "capture-agent/sources/sensor_time.h"
#include "capture-agent/sources/spec_options.h"
#include "capture-agent/sources/xsens/xbus.h"
#include "emotion/mutex.h"

namespace emotion::agent {
namespace asio = boost::asio;
using Clock = std::chrono::steady_clock;

namespace {

// The output may fill this share of what the line carries: the device also sends
// acknowledgements and errors, and the two ends' clocks may be a few per cent apart.
constexpr double kLineShare = 0.9;
// Rates a device is looked for at, and raised to, highest first. 921600 is the MT manual's
// highest; the 2 M and 4 M codes exist on newer devices only.
constexpr unsigned kRates[] = {921600, 460800, 230400, 115200};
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

// "a", "a and b", "a, b and c".
std::string Listed(const std::vector<std::string>& parts) {
  std::string s;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (i > 0) s += i + 1 == parts.size() ? " and " : ", ";
    s += parts[i];
  }
  return s;
}

std::string IdList(const std::vector<std::uint32_t>& ids) {
  std::string s;
  for (std::uint32_t id : ids) s += (s.empty() ? "" : " ") + DeviceIdHex(id);
  return s;
}

// Bluetooth rfcomm ports carry no baud rate of their own: the wireless Xbus Master talks at
// 921600, whatever the host's termios says. Named rfcommN, or a link to one.
bool IsBluetoothPort(const std::string& path) {
  auto rfcomm = [](const std::filesystem::path& p) { return p.filename().string().rfind("rfcomm", 0) == 0; };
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
    else if (key == "negotiate" && (*n == 0 || *n == 1)) o.negotiate = *n == 1;
    else if (key == "stopbits" && (*n == 1 || *n == 2)) o.stop_bits = static_cast<unsigned>(*n);
    else if (key == "timeout_ms" && *n >= 10 && *n <= 60000) o.step_timeout_ms = static_cast<int>(*n);
    else if (key == "retries" && *n >= 1 && *n <= 10) o.retries = static_cast<int>(*n);
    else if (key == "wake_ms" && *n >= 50 && *n <= 60000)
      o.wake_ms = static_cast<int>(*n);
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
// caller of Start() while configuring, then the reader thread. What configuration found is
// published under `config_mu` for the other threads (device_summary, sensors, ResetDeviceHeading).
struct XsensSource::Port {
  asio::io_context io;
  asio::serial_port serial{io};
  xbus::FrameReader reader;
  std::uint64_t reported_bad_checksums = 0;
  std::uint64_t reported_skipped = 0;

  bool bluetooth = false;
  unsigned baud = 0;             // the rate the port is set to now
  unsigned negotiated_baud = 0;  // the last rate SetBaudrate gave the device: where it may be after a reopen

  bool bus = false;
  bool mtdata2 = false;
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
  std::string name;  // "xsens:/dev/ttyUSB0", for dropped counts that belong to no sensor
  SampleSink* sink = nullptr;

  // The device's clock: the Xbus Master's or a legacy MT's u16 sample counter at the configured
  // period, an MTData2 device's SampleTimeFine or else its packet counter. A device counts afresh
  // after each configuration, so each starts a new clock epoch.
  CounterClock counter_clock{65536, 0.01};
  CounterClock fine_clock{std::uint64_t{1} << 32, 1.0 / xbus::kSampleTimeFineHz};
  std::uint32_t clock_epoch = 0;

  // Opens `o.path` at `rate`, 8 data bits, no parity, `o.stop_bits`, and raises RTS.
  Status Open(const XsensOptions& o, unsigned rate) {
    boost::system::error_code ec;
    serial.open(o.path, ec);
    if (ec) return Status::Io(name + ": cannot open: " + ec.message());
    using asio::serial_port_base;
    serial.set_option(serial_port_base::baud_rate(rate), ec);
    if (!ec) serial.set_option(serial_port_base::character_size(8), ec);
    if (!ec) serial.set_option(serial_port_base::parity(serial_port_base::parity::none), ec);
    if (!ec) {
      serial.set_option(serial_port_base::stop_bits(o.stop_bits == 2 ? serial_port_base::stop_bits::two
                                                                     : serial_port_base::stop_bits::one), ec);
    }
    if (!ec) serial.set_option(serial_port_base::flow_control(serial_port_base::flow_control::none), ec);
    if (ec) {
      Close();
      return Status::Io(name + ": cannot set " + std::to_string(rate) + " 8N" + std::to_string(o.stop_bits) + ": " +
                        ec.message());
    }
    baud = rate;
    // The Xbus Master is powered through RTS in Xsens' host code; a port without modem lines
    // (a pseudo-terminal, some adapters) refuses, which is harmless.
    int rts = TIOCM_RTS;
    (void)::ioctl(serial.native_handle(), TIOCMBIS, &rts);
    return Status::Ok();
  }

  // The port's rate, on the open port: the device keeps its state, nothing is lost but what was
  // in flight, which DiscardInput drops.
  Status SetBaud(unsigned rate) {
    boost::system::error_code ec;
    serial.set_option(asio::serial_port_base::baud_rate(rate), ec);
    if (ec) return Status::Io(name + ": cannot set " + std::to_string(rate) + " baud: " + ec.message());
    baud = rate;
    return Status::Ok();
  }

  // Closes the port and forgets bytes of a frame that was cut off with it.
  void Close() {
    boost::system::error_code ec;
    serial.close(ec);
    ForgetReader();
  }

  void ForgetReader() {
    reader = xbus::FrameReader();
    reported_bad_checksums = 0;
    reported_skipped = 0;
  }

  // Drops what the port holds from before (streamed data, replies nobody read, noise from another
  // rate), in the kernel's buffer and in ours.
  void DiscardInput() {
    (void)::tcflush(serial.native_handle(), TCIFLUSH);
    ForgetReader();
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

  void Notice(const std::string& text) {
    if (sink) sink->OnNotice(text);
  }

  // What an Error message means to a step: it fails it, it is left over from streaming and
  // skipped, or the caller looks at it.
  enum class OnError { kFail, kSkip, kReturn };

  // Sends a request and waits for the reply `expect`, matched by message id alone, as Xsens' own
  // host code does: a master may answer for a bus device under another bus id. Answers WakeUp on
  // the way; skips anything else (data still streaming in). Silence after `attempts` (0: the
  // options' retries) fails naming the step and the rate.
  Result<xbus::Message> Transact(std::uint8_t bid, std::uint8_t mid, std::span<const std::uint8_t> data,
                                 std::uint8_t expect, const XsensOptions& o, OnError on_error = OnError::kFail,
                                 int attempts = 0) {
    if (attempts <= 0) attempts = o.retries;
    const std::string step = xbus::MidName(mid) + (bid == xbus::kMasterBid ? "" : " to bus device " + std::to_string(bid));
    std::optional<xbus::Message> skipped_error;
    for (int attempt = 0; attempt < attempts; ++attempt) {
      if (Status s = Write(xbus::Encode(bid, mid, data)); !s.ok()) return s;
      const auto deadline = Clock::now() + std::chrono::milliseconds(o.step_timeout_ms);
      while (Clock::now() < deadline) {
        while (std::optional<xbus::Message> m = reader.Next()) {
          if (m->mid == xbus::kWakeUp) {
            if (Status s = Write(xbus::Encode(xbus::kMasterBid, xbus::kWakeUpAck)); !s.ok()) return s;
            continue;
          }
          if (m->mid == xbus::kError) {
            if (on_error == OnError::kReturn) return std::move(*m);
            if (on_error == OnError::kSkip) {
              skipped_error = std::move(*m);
              continue;
            }
            return Status::FailedPrecondition(name + ": " + step + " refused: " + xbus::DescribeError(*m));
          }
          if (m->mid == expect) return std::move(*m);
        }
        Result<bool> r = ReadUntil(deadline);
        if (!r.ok()) return r.status();
      }
    }
    std::string text = name + ": no answer to " + step + " within " + std::to_string(o.step_timeout_ms) + " ms (" +
                       std::to_string(attempts) + (attempts == 1 ? " attempt" : " attempts") + ") at " +
                       std::to_string(baud) + " baud";
    if (skipped_error) text += "; it sent only " + xbus::DescribeError(*skipped_error);
    return Status::FailedPrecondition(text);
  }

  // Moves the device to `rate` as Xsens devices change rate (xbus.md, "Link layer"): SetBaudrate
  // in Config state stores it (acknowledged at the old rate); Reset (acknowledged at the old rate
  // too) restarts the device, which sends WakeUp at the new rate; WakeUpAck at once keeps it in
  // Config; ReqBaudrate there confirms the rate. Nothing (an empty optional) when the device now
  // talks at `rate`; else what came of the attempt ("refused (...)", "unanswered", "acknowledged,
  // but after Reset ..."), with the device back in Config at the old rate. Fails when the device
  // is then found at neither rate.
  Result<std::optional<std::string>> ChangeRate(const XsensOptions& o, unsigned rate) {
    const std::uint8_t code = *xbus::BaudrateCode(rate);
    const std::vector<std::uint8_t> set = {code};
    Result<xbus::Message> ack = Transact(xbus::kMasterBid, xbus::kSetBaudrate, set,
                                         xbus::kBaudrateAck, o, OnError::kReturn);
    if (!ack.ok() && ack.status().code() == ErrorCode::kIo) return ack.status();
    if (!ack.ok()) return std::optional<std::string>("unanswered");
    if (ack->mid == xbus::kError) {
      return std::optional<std::string>("refused (" + xbus::DescribeError(*ack) + ")");
    }
    // Stored from here on: a device that restarts later wakes at `rate` (EnterConfig looks there).
    negotiated_baud = rate;
    Result<xbus::Message> reset =
        Transact(xbus::kMasterBid, xbus::kReset, {}, xbus::kResetAck, o, OnError::kReturn);
    if (!reset.ok() && reset.status().code() == ErrorCode::kIo) return reset.status();
    const unsigned old = baud;
    std::string what;
    if (!reset.ok() || reset->mid == xbus::kError) {
      what =
          "acknowledged, but Reset " + (reset.ok() ? "refused (" + xbus::DescribeError(*reset) + ")"
                                                   : std::string("unanswered"));
    } else {
      if (Status s = SetBaud(rate); !s.ok()) return s;
      DiscardInput();
      Result<bool> woke = AwaitWakeUp(o);
      if (!woke.ok()) return woke.status();
      if (*woke) {
        Result<xbus::Message> now = Transact(xbus::kMasterBid, xbus::kSetBaudrate, {},
                                             xbus::kBaudrateAck, o, OnError::kReturn);
        if (!now.ok() && now.status().code() == ErrorCode::kIo) return now.status();
        if (now.ok() && now->mid == xbus::kBaudrateAck && now->data.size() == 1 &&
            now->data[0] == code) {
          return std::optional<std::string>();
        }
        what = "acknowledged and woke at " + std::to_string(rate) +
               " baud, but ReqBaudrate there " +
               (now.ok() ? std::string("gave another rate") : std::string("was unanswered"));
      } else {
        what = "acknowledged, but after Reset no WakeUp came at " + std::to_string(rate) +
               " baud within " + std::to_string(o.wake_ms) + " ms";
      }
      if (Status s = SetBaud(old); !s.ok()) return s;
      DiscardInput();
    }
    // Back in Config at the old rate: a device that woke there without a WakeUpAck is measuring.
    Result<xbus::Message> config =
        Transact(xbus::kMasterBid, xbus::kGoToConfig, {}, xbus::kGoToConfig + 1, o, OnError::kSkip);
    if (!config.ok()) {
      return Status::FailedPrecondition(name + ": SetBaudrate " + std::to_string(rate) + " " +
                                        what + "; and the device answers at " +
                                        std::to_string(old) +
                                        " baud no more: " + config.status().message());
    }
    return std::optional<std::string>(what);
  }

  // After a Reset: waits up to o.wake_ms for the device's WakeUp and answers it with WakeUpAck
  // (within the 500 ms it gives), so it stays in Config. False when none came.
  Result<bool> AwaitWakeUp(const XsensOptions& o) {
    const auto deadline = Clock::now() + std::chrono::milliseconds(o.wake_ms);
    while (Clock::now() < deadline) {
      while (std::optional<xbus::Message> m = reader.Next()) {
        if (m->mid != xbus::kWakeUp) continue;
        if (Status s = Write(xbus::Encode(xbus::kMasterBid, xbus::kWakeUpAck)); !s.ok()) return s;
        return true;
      }
      Result<bool> r = ReadUntil(deadline);
      if (!r.ok()) return r.status();
    }
    return false;
  }

  Status Ack(std::uint8_t bid, std::uint8_t mid, std::span<const std::uint8_t> data, const XsensOptions& o) {
    Result<xbus::Message> r = Transact(bid, mid, data, static_cast<std::uint8_t>(mid + 1), o);
    return r.ok() ? Status::Ok() : r.status();
  }

  // Flushes the input and puts the device in Config state. An Error before GoToConfig's
  // acknowledgement was sent while streaming and is skipped. A device silent at the port's rate
  // is looked for at the one SetBaudrate last gave it, then at each of kRates, once each.
  Status EnterConfig(const XsensOptions& o) {
    std::vector<unsigned> rates = {baud};
    if (!bluetooth) {
      if (negotiated_baud) rates.push_back(negotiated_baud);
      rates.insert(rates.end(), std::begin(kRates), std::end(kRates));
    }
    std::vector<unsigned> unique;
    for (unsigned r : rates) {
      if (std::find(unique.begin(), unique.end(), r) == unique.end()) unique.push_back(r);
    }
    const unsigned asked = baud;
    Status first;
    for (std::size_t i = 0; i < unique.size(); ++i) {
      if (unique[i] != baud) {
        if (Status s = SetBaud(unique[i]); !s.ok()) return s;
      }
      DiscardInput();
      Result<xbus::Message> r = Transact(xbus::kMasterBid, xbus::kGoToConfig, {}, xbus::kGoToConfig + 1, o,
                                         OnError::kSkip, i == 0 ? o.retries : 1);
      if (r.ok()) {
        if (baud != asked) {
          Notice(name + ": the device answers at " + std::to_string(baud) + " baud, not at " + std::to_string(asked) +
                 " (its rate was changed before); going on at " + std::to_string(baud));
        }
        return Status::Ok();
      }
      if (r.status().code() == ErrorCode::kIo) return r.status();
      if (i == 0) first = r.status();
    }
    if (unique.size() == 1) return first;
    std::vector<std::string> others;
    for (std::size_t i = 1; i < unique.size(); ++i) others.push_back(std::to_string(unique[i]));
    return Status::FailedPrecondition(first.message() + ", nor at " + Listed(others) + " baud");
  }

  // Makes sure the line carries `wire_bytes` a message `hz` times a second, with kLineShare to
  // spare. When the port's rate is too low, tries the rates above it that would do, highest first
  // (each byte on the wire is latency), with ChangeRate. Fails naming the numbers when no rate
  // will do; a bus that overflows is never streamed. True when the device was reset at a new
  // rate, so the caller configures it again there. `what` names the output ("10 MTx at 100 Hz");
  // `block_bytes`, for an Xbus Master, what one MT adds to the message.
  Result<bool> FitLink(const XsensOptions& o, std::size_t wire_bytes, double hz,
                       const std::string& what, std::size_t block_bytes) {
    const auto usable = [&](unsigned rate) { return xbus::LineBytesPerSecond(rate, o.stop_bits) * kLineShare; };
    const double need = static_cast<double>(wire_bytes) * hz;
    if (need <= usable(baud)) return false;
    const std::string numbers = what + " need " + Number(need) + " bytes/s (" + std::to_string(wire_bytes) +
                                "-byte messages), more than " + std::to_string(baud) + " baud 8N" +
                                std::to_string(o.stop_bits) + " carries with " + Number((1 - kLineShare) * 100) + " % to spare (" +
                                Number(usable(baud)) + " of " + Number(xbus::LineBytesPerSecond(baud, o.stop_bits)) +
                                " bytes/s)";
    std::string why;  // when the rate is not to be changed
    if (bluetooth) why = "a Bluetooth link has no rate the agent could change";
    else if (!o.negotiate) why = "negotiate=0 keeps the device's rate";
    std::vector<std::string> refused;  // what each SetBaudrate tried came to
    for (unsigned rate : kRates) {
      if (bluetooth || !o.negotiate) break;
      if (rate <= baud || usable(rate) < need) continue;
      Result<std::optional<std::string>> tried = ChangeRate(o, rate);
      if (!tried.ok()) return tried.status();
      if (!tried->has_value()) {
        Notice(name + ": " + numbers + ": the device now talks at " + std::to_string(rate) +
               " baud (SetBaudrate and Reset; WakeUp at the new rate, confirmed there)");
        return true;
      }
      refused.push_back(std::to_string(rate) + " " + **tried);
    }
    if (why.empty() && refused.empty()) why = "no rate up to 921600 baud carries that";
    if (!refused.empty()) why += (why.empty() ? "" : "; ") + std::string("SetBaudrate ") + Listed(refused);
    // What would fit at the rate there is.
    const double max_hz = usable(baud) / static_cast<double>(wire_bytes);
    std::string fix;
    if (!mtdata2) {
      const double period = std::ceil(kPeriodHz / max_hz);
      if (period <= 65535) fix = "period=" + Number(period) + " (" + Number(kPeriodHz / period, 1) + " Hz)";
    }
    if (block_bytes > 0) {
      const double per_message = usable(baud) / hz;
      const double mts = std::floor((per_message - static_cast<double>(xbus::WireBytes(2))) / block_bytes);
      if (mts >= 1) fix += (fix.empty() ? "" : " or ") + std::string("at most ") + Number(mts) + " MTx";
    }
    return Status::FailedPrecondition(name + ": " + numbers + "; " + why +
                                      ": not streaming output that would overflow the line" +
                                      (fix.empty() ? "" : "; use " + fix));
  }

  Status Configure(const XsensOptions& o) {
    ++clock_epoch;
    fine_clock.Reset();
    if (Status s = EnterConfig(o); !s.ok()) return s;
    Result<xbus::Message> did = Transact(xbus::kMasterBid, xbus::kReqDid, {}, xbus::kDeviceId, o);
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

    const std::string at = " at " + std::to_string(baud) + " baud" + (bluetooth ? " (Bluetooth)" : "");
    {
      MutexLock config(config_mu);
      if (bus) {
        found.summary = "Xbus Master " + device_id.Hex() + " with " + std::to_string(bus_ids.size()) + " MTx" + at;
      } else {
        found.summary = std::string(mtdata2 ? "MTi " : "MT ") + device_id.Hex() + (mtdata2 ? " (MTData2)" : " (MTData)") + at;
      }
      found.baud = baud;
    }
    // The MTData2 packet counter counts packets of the 100 Hz output configured above.
    counter_clock = CounterClock(65536, !bus && mtdata2 ? 1.0 / kMtData2Hz : o.period / kPeriodHz);
    return Ack(xbus::kMasterBid, xbus::kGoToMeasurement, {}, o);
  }

  // InitBus, the master's Configuration for the bus order, each MT's output, the period. Sets
  // `payload` to the BusData size the configured output makes.
  Status ConfigureBus(const XsensOptions& o, std::size_t& payload) {
    if (o.bus_power) {
      std::vector<std::uint8_t> on;
      xbus::AppendU16(on, 1);
      if (Status s = Ack(xbus::kMasterBid, xbus::kBusPower, on, o); !s.ok()) return s;
    }
    Result<xbus::Message> init = Transact(xbus::kMasterBid, xbus::kInitBus, {}, xbus::kInitBusResults, o);
    if (!init.ok()) return init.status();
    Result<std::vector<std::uint32_t>> listed = xbus::ParseDeviceIds(init->data);
    if (!listed.ok()) return listed.status().WithContext(name + ": InitBusResults");
    if (listed->empty()) return Status::FailedPrecondition(name + ": the Xbus Master found no MTx on its bus");

    // The Configuration is what Xsens' host code takes the bus order from, and BusData follows it.
    Result<xbus::Message> conf = Transact(xbus::kMasterBid, xbus::kReqConfiguration, {}, xbus::kConfiguration, o);
    if (!conf.ok()) return conf.status();
    Result<xbus::BusConfiguration> c = xbus::ParseConfiguration(conf->data);
    if (!c.ok()) return c.status().WithContext(name + ": Configuration");
    std::vector<std::uint32_t> order;
    for (const xbus::ConfiguredDevice& d : c->devices) {
      if (std::find(order.begin(), order.end(), d.device_id) != order.end()) {
        return Status::Corrupt(name + ": the Xbus Master's configuration lists MT " + DeviceIdHex(d.device_id) + " twice");
      }
      order.push_back(d.device_id);
    }
    if (order.empty()) {
      return Status::FailedPrecondition(name + ": the Xbus Master's configuration lists no MTx (InitBusResults listed " +
                                        std::to_string(listed->size()) + ")");
    }
    if (c->master_id != device_id.value) {
      Notice(name + ": the Xbus Master's configuration names master " + DeviceIdHex(c->master_id) + ", its DeviceID " +
             device_id.Hex());
    }
    if (order != *listed) {
      Notice(name + ": InitBusResults and the Xbus Master's configuration disagree on the MTx (InitBusResults: " +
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
    const xbus::LegacyLayout layout = *xbus::LegacyLayout::From(xbus::kOutputModeOrientation, xbus::kSettingsQuaternionFloat);
    payload = 2;
    for (std::size_t i = 0; i < bus_ids.size(); ++i) {
      const auto bid = static_cast<std::uint8_t>(i + 1);
      if (Status s = Ack(bid, xbus::kSetOutputMode, mode, o); !s.ok()) return s;
      if (Status s = Ack(bid, xbus::kSetOutputSettings, settings, o); !s.ok()) return s;
      Result<xbus::Message> len = Transact(bid, xbus::kReqDataLength, {}, xbus::kDataLength, o);
      if (!len.ok()) return len.status();
      if (len->data.size() != 2 || xbus::ReadU16(len->data.data()) != layout.BlockBytes()) {
        return Status::Unsupported(name + ": bus device " + std::to_string(bid) + " reports a data length other than the " +
                                   std::to_string(layout.BlockBytes()) + " bytes of a quaternion");
      }
      layouts.push_back(layout);
      payload += layout.BlockBytes();
    }
    std::vector<std::uint8_t> period;
    xbus::AppendU16(period, o.period);
    return Ack(xbus::kMasterBid, xbus::kSetPeriod, period, o);
  }

  // A single MTi or MTx: MTData2 when it takes SetOutputConfiguration, else legacy MTData.
  // Sets `payload` to the data message's size.
  Status ConfigureSingle(const XsensOptions& o, std::size_t& payload) {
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
    if (mtdata2) {
      payload = kMtData2Payload;
      return Status::Ok();
    }
    std::vector<std::uint8_t> mode, settings, period, skip;
    xbus::AppendU16(mode, xbus::kOutputModeOrientation);
    xbus::AppendU32(settings, xbus::kSettingsSampleCounter);
    xbus::AppendU16(period, o.period);
    xbus::AppendU16(skip, 0);
    if (Status s = Ack(xbus::kMasterBid, xbus::kSetOutputMode, mode, o); !s.ok()) return s;
    if (Status s = Ack(xbus::kMasterBid, xbus::kSetOutputSettings, settings, o); !s.ok()) return s;
    if (Status s = Ack(xbus::kMasterBid, xbus::kSetPeriod, period, o); !s.ok()) return s;
    // Every sample: a skip factor stored as 0xFFFF leaves the MT sending only when polled.
    Result<xbus::Message> skipped = Transact(xbus::kMasterBid, xbus::kSetOutputSkipFactor, skip,
                                             xbus::kSetOutputSkipFactor + 1, o, OnError::kReturn);
    if (!skipped.ok()) return skipped.status();
    if (skipped->mid == xbus::kError) {
      // A device without the command has no skip factor to be stuck at.
      Notice(name + ": SetOutputSkipFactor (0xD4) refused (" + xbus::DescribeError(*skipped) + "); going on");
    }
    layouts = {*xbus::LegacyLayout::From(xbus::kOutputModeOrientation, xbus::kSettingsSampleCounter)};
    payload = layouts[0].BlockBytes();
    return Status::Ok();
  }

  // Source time of a message's counter; kNoSourceTime without one.
  double SourceTime(const xbus::OrientationSample& s, Clock::time_point arrival) {
    if (s.sample_time_fine) return fine_clock.Read(*s.sample_time_fine, arrival);
    if (s.counter) return counter_clock.Read(*s.counter, arrival);
    return kNoSourceTime;
  }

  void Deliver(std::vector<SensorSample>& samples, const xbus::OrientationSample& s, const std::string& id_hex,
               std::size_t bus_position, Clock::time_point arrival, double source_time_s) {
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
  port_ = std::make_unique<Port>();
  Port& p = *port_;
  p.name = Describe();
  p.sink = &sink;
  p.bluetooth = IsBluetoothPort(options_.path);
  Status s = p.Open(options_, StartBaud());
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
      MutexLock lock(mu_);
      if (stop_cv_.WaitFor(lock, backoff, [this] { return stop_.load(); })) return;
    }
    Status s = port.Open(options_, StartBaud());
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
    MutexLock lock(mu_);
    stop_ = true;
  }
  stop_cv_.NotifyAll();
  if (reader_.joinable()) reader_.join();
  port_.reset();
}

Status XsensSource::ResetDeviceHeading() {
  if (!port_ || !reader_.joinable()) return Status::FailedPrecondition(Describe() + " is not streaming");
  if (std::string trouble = Trouble(); !trouble.empty()) return Status::FailedPrecondition(Describe() + ": " + trouble);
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
  asio::post(p->io, [p, frames = std::move(frames)] { (void)p->Write(frames); });
  return Status::Ok();
}

}  // namespace emotion::agent

// One serial line to an Xsens device and the Xbus messages on it (docs/capture-agent.md, "Xsens";
// ../shared/protocols/xbus.md, "Link layer"): the port opened at a rate, bytes read into the frame
// reader, frames written, a request and its reply as Xsens' own host code exchanges them, the
// device found in Config state at whatever rate it talks, and its rate changed. What the device
// is and what it sends are XsensSource's (xsens_source.cpp). Used by one thread at a time.
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/serial_port.hpp>
#include <chrono>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "capture-agent/sources/source.h"
#include "capture-agent/sources/xsens/xbus.h"
#include "capture-agent/sources/xsens/xsens_source.h"

namespace emotion::agent {

// Rates a device is looked for at, and raised to, highest first. 921600 is the MT manual's
// highest; the 2 M and 4 M codes exist on newer devices only.
inline constexpr unsigned kXbusRates[] = {921600, 460800, 230400, 115200};

// "a", "a and b", "a, b and c".
std::string ListedWithAnd(const std::vector<std::string>& parts);

class XbusLink {
 public:
  using Clock = std::chrono::steady_clock;

  // What an Error message means to a step: it fails it, it is left over from streaming and
  // skipped, or the caller looks at it.
  enum class OnError { kFail, kSkip, kReturn };

  // `name` ("xsens:/dev/ttyUSB0") begins every message; `sink` hears of bad checksums and notices.
  XbusLink(std::string name, bool bluetooth) : name_(std::move(name)), bluetooth_(bluetooth) {}
  void set_sink(SampleSink* sink) { sink_ = sink; }

  const std::string& name() const { return name_; }
  bool bluetooth() const { return bluetooth_; }
  unsigned baud() const { return baud_; }  // the rate the port is set to now
  // For writes from other threads: posted here, they run on the reading thread.
  boost::asio::io_context& io() { return io_; }

  // Opens `o.path` at `rate`, 8 data bits, no parity, `o.stop_bits`, and raises RTS.
  Status Open(const XsensOptions& o, unsigned rate);
  // The port's rate, on the open port: the device keeps its state, nothing is lost but what was
  // in flight, which DiscardInput drops.
  Status SetBaud(unsigned rate);
  // Closes the port and forgets bytes of a frame that was cut off with it.
  void Close();
  // Drops what the port holds from before (streamed data, replies nobody read, noise from
  // another rate), in the kernel's buffer and in ours.
  void DiscardInput();
  Status Write(const std::vector<std::uint8_t>& frame);
  // Reads what arrives before `deadline` into the frame reader. False on timeout.
  Result<bool> ReadUntil(Clock::time_point deadline);
  // The next whole message read, if any.
  std::optional<xbus::Message> Next() { return reader_.Next(); }

  // Sends a request and waits for the reply `expect`, matched by message id alone, as Xsens' own
  // host code does: a master may answer for a bus device under another bus id. Answers WakeUp on
  // the way; skips anything else (data still streaming in). Silence after `attempts` (0: the
  // options' retries) fails naming the step and the rate.
  Result<xbus::Message> Transact(std::uint8_t bid, std::uint8_t mid,
                                 std::span<const std::uint8_t> data, std::uint8_t expect,
                                 const XsensOptions& o, OnError on_error = OnError::kFail,
                                 int attempts = 0);
  // Transact for the acknowledgement (mid + 1).
  Status Ack(std::uint8_t bid, std::uint8_t mid, std::span<const std::uint8_t> data,
             const XsensOptions& o);

  // Flushes the input and puts the device in Config state. An Error before GoToConfig's
  // acknowledgement was sent while streaming and is skipped. A device silent at the port's rate
  // is looked for at the one SetBaudrate last gave it, then at each of kXbusRates, once each.
  Status EnterConfig(const XsensOptions& o);

  // Moves the device to `rate` as Xsens devices change rate (xbus.md, "Link layer"): SetBaudrate
  // in Config state stores it (acknowledged at the old rate); Reset (acknowledged at the old rate
  // too) restarts the device, which sends WakeUp at the new rate; WakeUpAck at once keeps it in
  // Config; ReqBaudrate there confirms the rate. Nothing (an empty optional) when the device now
  // talks at `rate`; else what came of the attempt ("refused (...)", "unanswered", "acknowledged,
  // but after Reset ..."), with the device back in Config at the old rate. Fails when the device
  // is then found at neither rate.
  Result<std::optional<std::string>> ChangeRate(const XsensOptions& o, unsigned rate);

  void Notice(const std::string& text) {
    if (sink_) sink_->OnNotice(text);
  }

 private:
  // After a Reset: waits up to o.wake_ms for the device's WakeUp and answers it with WakeUpAck
  // (within the 500 ms it gives), so it stays in Config. False when none came.
  Result<bool> AwaitWakeUp(const XsensOptions& o);
  void ForgetReader();
  void ReportCorruption();

  std::string name_;
  bool bluetooth_ = false;
  SampleSink* sink_ = nullptr;
  boost::asio::io_context io_;
  boost::asio::serial_port serial_{io_};
  xbus::FrameReader reader_;
  std::uint64_t reported_bad_checksums_ = 0;
  unsigned baud_ = 0;
  unsigned negotiated_baud_ =
      0;  // the last rate SetBaudrate gave the device: where it may be after a reopen
};

}  // namespace emotion::agent

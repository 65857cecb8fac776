#include "capture-agent/sources/xsens/xbus_link.h"

#include <sys/ioctl.h>
#include <termios.h>

#include <algorithm>
#include <boost/asio/write.hpp>

namespace emotion::agent {
namespace asio = boost::asio;

std::string ListedWithAnd(const std::vector<std::string>& parts) {
  std::string s;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    s += (i == 0 ? "" : i + 1 == parts.size() ? " and " : ", ") + parts[i];
  }
  return s;
}

Status XbusLink::Open(const XsensOptions& o, unsigned rate) {
  boost::system::error_code ec;
  serial_.open(o.path, ec);
  if (ec) return Status::Io(name_ + ": cannot open: " + ec.message());
  using asio::serial_port_base;
  serial_.set_option(serial_port_base::baud_rate(rate), ec);
  if (!ec) serial_.set_option(serial_port_base::character_size(8), ec);
  if (!ec) serial_.set_option(serial_port_base::parity(serial_port_base::parity::none), ec);
  if (!ec) {
    serial_.set_option(
        serial_port_base::stop_bits(o.stop_bits == 2 ? serial_port_base::stop_bits::two
                                                     : serial_port_base::stop_bits::one),
        ec);
  }
  if (!ec)
    serial_.set_option(serial_port_base::flow_control(serial_port_base::flow_control::none), ec);
  if (ec) {
    Close();
    return Status::Io(name_ + ": cannot set " + std::to_string(rate) + " 8N" +
                      std::to_string(o.stop_bits) + ": " + ec.message());
  }
  baud_ = rate;
  // The Xbus Master is powered through RTS in Xsens' host code; a port without modem lines
  // (a pseudo-terminal, some adapters) refuses, which is harmless.
  int rts = TIOCM_RTS;
  (void)::ioctl(serial_.native_handle(), TIOCMBIS, &rts);
  return Status::Ok();
}

Status XbusLink::SetBaud(unsigned rate) {
  boost::system::error_code ec;
  serial_.set_option(asio::serial_port_base::baud_rate(rate), ec);
  if (ec)
    return Status::Io(name_ + ": cannot set " + std::to_string(rate) + " baud: " + ec.message());
  baud_ = rate;
  return Status::Ok();
}

void XbusLink::Close() {
  boost::system::error_code ec;
  serial_.close(ec);
  ForgetReader();
}

void XbusLink::ForgetReader() {
  reader_ = xbus::FrameReader();
  reported_bad_checksums_ = 0;
}

void XbusLink::DiscardInput() {
  (void)::tcflush(serial_.native_handle(), TCIFLUSH);
  ForgetReader();
}

Status XbusLink::Write(const std::vector<std::uint8_t>& frame) {
  boost::system::error_code ec;
  asio::write(serial_, asio::buffer(frame), ec);
  if (ec) return Status::Io(name_ + ": write failed: " + ec.message());
  return Status::Ok();
}

Result<bool> XbusLink::ReadUntil(Clock::time_point deadline) {
  std::uint8_t buf[512];
  boost::system::error_code result;
  std::size_t got = 0;
  bool done = false;
  serial_.async_read_some(asio::buffer(buf),
                          [&](const boost::system::error_code& ec, std::size_t n) {
                            result = ec;
                            got = n;
                            done = true;
                          });
  io_.restart();
  io_.run_until(deadline);
  if (!done) {
    serial_.cancel();
    io_.restart();
    io_.run();  // completes the cancelled read
    if (got == 0) return false;
  }
  if (result && result != asio::error::operation_aborted) {
    return Status::Io(name_ + ": read failed: " + result.message());
  }
  reader_.Feed(std::span<const std::uint8_t>(buf, got));
  ReportCorruption();
  return got > 0;
}

void XbusLink::ReportCorruption() {
  if (!sink_) return;
  while (reported_bad_checksums_ < reader_.bad_checksums()) {
    ++reported_bad_checksums_;
    sink_->OnDropped(name_, "bad checksum");
  }
}

Result<xbus::Message> XbusLink::Transact(std::uint8_t bid, std::uint8_t mid,
                                         std::span<const std::uint8_t> data, std::uint8_t expect,
                                         const XsensOptions& o, OnError on_error, int attempts) {
  if (attempts <= 0) attempts = o.retries;
  const std::string step =
      xbus::MidName(mid) + (bid == xbus::kMasterBid ? "" : " to bus device " + std::to_string(bid));
  std::optional<xbus::Message> skipped_error;
  for (int attempt = 0; attempt < attempts; ++attempt) {
    if (Status s = Write(xbus::Encode(bid, mid, data)); !s.ok()) return s;
    const auto deadline = Clock::now() + std::chrono::milliseconds(o.step_timeout_ms);
    while (Clock::now() < deadline) {
      while (std::optional<xbus::Message> m = reader_.Next()) {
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
          return Status::FailedPrecondition(name_ + ": " + step +
                                            " refused: " + xbus::DescribeError(*m));
        }
        if (m->mid == expect) return std::move(*m);
      }
      Result<bool> r = ReadUntil(deadline);
      if (!r.ok()) return r.status();
    }
  }
  std::string text = name_ + ": no answer to " + step + " within " +
                     std::to_string(o.step_timeout_ms) + " ms (" + std::to_string(attempts) +
                     (attempts == 1 ? " attempt" : " attempts") + ") at " + std::to_string(baud_) +
                     " baud";
  if (skipped_error) text += "; it sent only " + xbus::DescribeError(*skipped_error);
  return Status::FailedPrecondition(text);
}

Status XbusLink::Ack(std::uint8_t bid, std::uint8_t mid, std::span<const std::uint8_t> data,
                     const XsensOptions& o) {
  Result<xbus::Message> r = Transact(bid, mid, data, static_cast<std::uint8_t>(mid + 1), o);
  return r.ok() ? Status::Ok() : r.status();
}

Result<std::optional<std::string>> XbusLink::ChangeRate(const XsensOptions& o, unsigned rate) {
  const std::uint8_t code = *xbus::BaudrateCode(rate);
  const std::vector<std::uint8_t> set = {code};
  Result<xbus::Message> ack =
      Transact(xbus::kMasterBid, xbus::kSetBaudrate, set, xbus::kBaudrateAck, o, OnError::kReturn);
  if (!ack.ok() && ack.status().code() == ErrorCode::kIo) return ack.status();
  if (!ack.ok()) return std::optional<std::string>("unanswered");
  if (ack->mid == xbus::kError) {
    return std::optional<std::string>("refused (" + xbus::DescribeError(*ack) + ")");
  }
  // Stored from here on: a device that restarts later wakes at `rate` (EnterConfig looks there).
  negotiated_baud_ = rate;
  Result<xbus::Message> reset =
      Transact(xbus::kMasterBid, xbus::kReset, {}, xbus::kResetAck, o, OnError::kReturn);
  if (!reset.ok() && reset.status().code() == ErrorCode::kIo) return reset.status();
  const unsigned old = baud_;
  std::string what;
  if (!reset.ok() || reset->mid == xbus::kError) {
    what =
        "acknowledged, but Reset " +
        (reset.ok() ? "refused (" + xbus::DescribeError(*reset) + ")" : std::string("unanswered"));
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
      what = "acknowledged and woke at " + std::to_string(rate) + " baud, but ReqBaudrate there " +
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
    return Status::FailedPrecondition(name_ + ": SetBaudrate " + std::to_string(rate) + " " + what +
                                      "; and the device answers at " + std::to_string(old) +
                                      " baud no more: " + config.status().message());
  }
  return std::optional<std::string>(what);
}

Result<bool> XbusLink::AwaitWakeUp(const XsensOptions& o) {
  const auto deadline = Clock::now() + std::chrono::milliseconds(o.wake_ms);
  while (Clock::now() < deadline) {
    while (std::optional<xbus::Message> m = reader_.Next()) {
      if (m->mid != xbus::kWakeUp) continue;
      if (Status s = Write(xbus::Encode(xbus::kMasterBid, xbus::kWakeUpAck)); !s.ok()) return s;
      return true;
    }
    Result<bool> r = ReadUntil(deadline);
    if (!r.ok()) return r.status();
  }
  return false;
}

Status XbusLink::EnterConfig(const XsensOptions& o) {
  std::vector<unsigned> rates = {baud_};
  if (!bluetooth_) {
    if (negotiated_baud_) rates.push_back(negotiated_baud_);
    rates.insert(rates.end(), std::begin(kXbusRates), std::end(kXbusRates));
  }
  std::vector<unsigned> unique;
  for (unsigned r : rates) {
    if (std::find(unique.begin(), unique.end(), r) == unique.end()) unique.push_back(r);
  }
  const unsigned asked = baud_;
  Status first;
  for (std::size_t i = 0; i < unique.size(); ++i) {
    if (unique[i] != baud_) {
      if (Status s = SetBaud(unique[i]); !s.ok()) return s;
    }
    DiscardInput();
    Result<xbus::Message> r =
        Transact(xbus::kMasterBid, xbus::kGoToConfig, {}, xbus::kGoToConfig + 1, o, OnError::kSkip,
                 i == 0 ? o.retries : 1);
    if (r.ok()) {
      if (baud_ != asked) {
        Notice(name_ + ": the device answers at " + std::to_string(baud_) + " baud, not at " +
               std::to_string(asked) + " (its rate was changed before); going on at " +
               std::to_string(baud_));
      }
      return Status::Ok();
    }
    if (r.status().code() == ErrorCode::kIo) return r.status();
    if (i == 0) first = r.status();
  }
  if (unique.size() == 1) return first;
  std::vector<std::string> others;
  for (std::size_t i = 1; i < unique.size(); ++i) others.push_back(std::to_string(unique[i]));
  return Status::FailedPrecondition(first.message() + ", nor at " + ListedWithAnd(others) +
                                    " baud");
}

}  // namespace emotion::agent

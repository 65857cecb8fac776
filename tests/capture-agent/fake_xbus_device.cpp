#include "fake_xbus_device.h"

#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <array>
#include <cstring>
#include <stdexcept>

namespace emotion::agent::testing {
namespace {

// termios speeds and the rates they stand for.
struct Speed {
  speed_t code;
  unsigned baud;
};
constexpr Speed kSpeeds[] = {
    {B4800, 4800},     {B9600, 9600},       {B19200, 19200},     {B38400, 38400},
    {B57600, 57600},   {B115200, 115200},   {B230400, 230400},   {B460800, 460800},
    {B921600, 921600}, {B2000000, 2000000}, {B4000000, 4000000},
};

// SetBaudrate codes of xbus.md, "Link layer".
struct BaudCode {
  std::uint8_t code;
  unsigned baud;
};
constexpr BaudCode kBaudCodes[] = {
    {0x80, 921600}, {0x00, 460800}, {0x01, 230400}, {0x02, 115200}, {0x03, 76800}, {0x04, 57600},
    {0x05, 38400},  {0x06, 28800},  {0x07, 19200},  {0x08, 14400},  {0x09, 9600},  {0x0B, 4800},
};

std::optional<unsigned> BaudOfCode(std::uint8_t code) {
  for (const BaudCode& b : kBaudCodes) {
    if (b.code == code) return b.baud;
  }
  return std::nullopt;
}
std::uint8_t CodeOfBaud(unsigned baud) {
  for (const BaudCode& b : kBaudCodes) {
    if (b.baud == baud) return b.code;
  }
  return 0xFF;
}

constexpr std::uint8_t kErrorInvalidMessage = 0x04;

}  // namespace

void PutU16(std::vector<std::uint8_t>& out, std::uint16_t v) {
  out.push_back(v >> 8);
  out.push_back(v & 0xFF);
}
void PutU32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back((v >> shift) & 0xFF);
}
void PutFloat(std::vector<std::uint8_t>& out, float f) {
  std::uint32_t bits;
  std::memcpy(&bits, &f, 4);
  PutU32(out, bits);
}

std::vector<std::uint8_t> XbusFrame(std::uint8_t bid, std::uint8_t mid,
                                    const std::vector<std::uint8_t>& data) {
  std::vector<std::uint8_t> f = {0xFA, bid, mid};
  if (data.size() >= 255) {
    f.push_back(0xFF);
    PutU16(f, static_cast<std::uint16_t>(data.size()));
  } else {
    f.push_back(static_cast<std::uint8_t>(data.size()));
  }
  f.insert(f.end(), data.begin(), data.end());
  std::uint8_t sum = 0;
  for (std::size_t i = 1; i < f.size(); ++i) sum += f[i];
  f.push_back(static_cast<std::uint8_t>(0x100 - sum));
  return f;
}

FakeXbusDevice::FakeXbusDevice(Kind kind, std::vector<std::uint32_t> bus_ids)
    : kind_(kind), bus_ids_(std::move(bus_ids)), init_bus_order_(bus_ids_) {
  // Xbus Master ids have 0x001xxxxx; MTi-100 family ids start 0x036, MTx 0x005.
  device_id_ = kind == Kind::kXbusMaster   ? 0x00100ABC
               : kind == Kind::kMtiMtData2 ? 0x0360123F
                                           : 0x00500A1B;
  // Xsens' factory output: quaternion with the sample counter (settings bit 0x1), and a legacy
  // MT's stored skip factor left at 0xFFFF (output on request only).
  settings_.assign(kind == Kind::kXbusMaster ? bus_ids_.size() : 1, 0x00000001);
  skip_factor_ = kind == Kind::kMtxLegacy ? 0xFFFF : 0;
  char name[256];
  if (openpty(&master_fd_, &slave_fd_, name, nullptr, nullptr) != 0)
    throw std::runtime_error("openpty");
  slave_path_ = name;
  termios t;
  tcgetattr(slave_fd_, &t);
  cfmakeraw(&t);
  cfsetispeed(&t, B115200);
  cfsetospeed(&t, B115200);
  tcsetattr(slave_fd_, TCSANOW, &t);
  thread_ = std::thread([this] { Serve(); });
}

FakeXbusDevice::~FakeXbusDevice() { Unplug(); }

void FakeXbusDevice::Unplug() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(write_mu_);
  if (master_fd_ >= 0) close(master_fd_);
  if (slave_fd_ >= 0) close(slave_fd_);
  master_fd_ = slave_fd_ = -1;
}

void FakeXbusDevice::Ignore(std::uint8_t mid) {
  std::lock_guard lock(mu_);
  ignored_.insert(mid);
}
void FakeXbusDevice::TalkAt(unsigned baud) { baud_ = baud; }
void FakeXbusDevice::AcceptBaudUpTo(unsigned baud) { max_baud_ = baud; }
void FakeXbusDevice::ListInInitBus(std::vector<std::uint32_t> ids) {
  std::lock_guard lock(mu_);
  init_bus_order_ = std::move(ids);
}
void FakeXbusDevice::UseDeviceId64(std::uint64_t id) {
  std::lock_guard lock(mu_);
  device_id64_ = id;
}
void FakeXbusDevice::UseDeviceIdBytes(std::vector<std::uint8_t> bytes) {
  std::lock_guard lock(mu_);
  device_id_bytes_ = std::move(bytes);
}
void FakeXbusDevice::AnswerFromBid(std::uint8_t bid) {
  std::lock_guard lock(mu_);
  reply_bid_ = bid;
}
void FakeXbusDevice::StreamingWithErrorInFlight() {
  measuring_ = true;
  error_in_flight_ = true;
}

std::vector<FakeXbusDevice::Command> FakeXbusDevice::commands() {
  std::lock_guard lock(mu_);
  return commands_;
}

unsigned FakeXbusDevice::agent_baud() const {
  termios t;
  if (tcgetattr(slave_fd_, &t) != 0) return 0;
  const speed_t s = cfgetospeed(&t);
  for (const Speed& k : kSpeeds) {
    if (k.code == s) return k.baud;
  }
  return 0;
}

unsigned FakeXbusDevice::agent_stop_bits() const {
  termios t;
  if (tcgetattr(slave_fd_, &t) != 0) return 0;
  return (t.c_cflag & CSTOPB) ? 2 : 1;
}

void FakeXbusDevice::Write(const std::vector<std::uint8_t>& bytes) {
  std::lock_guard lock(write_mu_);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(master_fd_, bytes.data() + done, bytes.size() - done);
    if (n <= 0) throw std::runtime_error("write to pty failed");
    done += static_cast<std::size_t>(n);
  }
}

void FakeXbusDevice::Emit(const std::vector<std::uint8_t>& bytes) {
  if (agent_baud() == baud_) return Write(bytes);
  Write(std::vector<std::uint8_t>(bytes.size(), 0));
}

std::vector<std::uint8_t> FakeXbusDevice::BusData(std::uint16_t counter,
                                                  const std::vector<std::array<float, 4>>& quats) {
  std::vector<std::uint8_t> d;
  PutU16(d, counter);
  for (const auto& q : quats)
    for (float c : q) PutFloat(d, c);
  return XbusFrame(0xFF, 0x32, d);
}

std::vector<std::uint8_t> FakeXbusDevice::AwindaSnapshotPayload(std::uint32_t device,
                                                                std::uint32_t frame,
                                                                bool retransmitted) {
  std::vector<std::uint8_t> d;
  PutU16(d, retransmitted ? 0xC811 : 0xC810);
  d.push_back(46);
  PutU32(d, device);
  PutU32(d, frame);
  d.insert(d.end(), 46 - 8, 0);
  PutU16(d, 0xE040);
  d.push_back(1);
  d.push_back(0);
  return d;
}

std::vector<std::uint8_t> FakeXbusDevice::MtData2Payload(std::uint16_t counter,
                                                         std::uint32_t time_fine,
                                                         const std::array<float, 4>& q) {
  std::vector<std::uint8_t> d = {0x10, 0x20, 0x02};
  PutU16(d, counter);
  d.insert(d.end(), {0x10, 0x60, 0x04});
  PutU32(d, time_fine);
  d.insert(d.end(), {0x20, 0x10, 0x10});
  for (float c : q) PutFloat(d, c);
  return d;
}

std::vector<std::uint8_t> FakeXbusDevice::MtData2(std::uint16_t counter, std::uint32_t time_fine,
                                                  const std::array<float, 4>& q) {
  return XbusFrame(0xFF, 0x36, MtData2Payload(counter, time_fine, q));
}

std::vector<std::uint8_t> FakeXbusDevice::LegacyMtData(std::uint16_t counter,
                                                       const std::array<float, 4>& q) {
  std::vector<std::uint8_t> d;
  for (float c : q) PutFloat(d, c);
  PutU16(d, counter);
  return XbusFrame(0xFF, 0x32, d);
}

void FakeXbusDevice::CountFrom(std::uint64_t first) {
  std::lock_guard lock(mu_);
  count_from_ = count_ = first;
}

std::uint64_t FakeXbusDevice::SendSample(const std::vector<std::array<float, 4>>& quats) {
  std::uint64_t n;
  bool send;
  {
    std::lock_guard lock(mu_);
    n = count_++;
    send = measuring_ && (kind_ != Kind::kMtxLegacy ||
                          (skip_factor_ != 0xFFFF && (n - count_from_) % (skip_factor_ + 1u) == 0));
  }
  if (!send) return n;
  const auto counter = static_cast<std::uint16_t>(n & 0xFFFF);
  switch (kind_) {
    case Kind::kXbusMaster:
      Emit(BusData(counter, quats));
      break;
    case Kind::kMtiMtData2:
      Emit(MtData2(counter, static_cast<std::uint32_t>((n * 100) & 0xFFFFFFFF), quats.at(0)));
      break;
    case Kind::kMtxLegacy:
      Emit(LegacyMtData(counter, quats.at(0)));
      break;
  }
  return n;
}

double FakeXbusDevice::output_bytes_per_s() {
  std::lock_guard lock(mu_);
  auto wire = [](std::size_t payload) {
    return static_cast<double>(payload + (payload < 255 ? 5 : 7));
  };
  auto block = [](std::uint32_t settings) { return std::size_t{16} + ((settings & 1) ? 2 : 0); };
  switch (kind_) {
    case Kind::kXbusMaster: {
      std::size_t payload = 2;
      for (std::uint32_t s : settings_) payload += block(s);
      return wire(payload) * 115200.0 / period_;
    }
    case Kind::kMtiMtData2:
      return wire(31) * 100.0;  // counter, sample time fine, quaternion at 100 Hz
    case Kind::kMtxLegacy:
      if (skip_factor_ == 0xFFFF) return 0;
      return wire(block(settings_[0])) * 115200.0 / period_ / (skip_factor_ + 1.0);
  }
  return 0;
}

std::uint8_t FakeXbusDevice::ReplyBid(const Command& c) const {
  return reply_bid_ ? *reply_bid_ : c.bid;
}

std::vector<std::uint8_t> FakeXbusDevice::Configuration(
    std::uint32_t id, std::uint16_t period, std::uint16_t skip,
    const std::vector<std::uint32_t>& ids, const std::vector<std::uint32_t>& settings) {
  // xbus.md, "Xbus Master": 98 bytes about the master, then 20 per MT in bus order.
  std::vector<std::uint8_t> d;
  PutU32(d, id);
  PutU16(d, period);
  PutU16(d, skip);
  PutU16(d, 0);  // syncin mode
  PutU16(d, 0);  // syncin skip factor
  PutU32(d, 0);  // syncin offset
  for (char c : std::string("20261216")) d.push_back(static_cast<std::uint8_t>(c));  // date
  for (char c : std::string("12000000")) d.push_back(static_cast<std::uint8_t>(c));  // time
  d.insert(d.end(), 64, 0);                                                          // reserved
  PutU16(d, static_cast<std::uint16_t>(ids.size()));
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const std::uint32_t s = settings.at(i);
    PutU32(d, ids[i]);
    PutU16(d, static_cast<std::uint16_t>(16 + ((s & 1) ? 2 : 0)));  // data length
    PutU16(d, 0x0004);                                              // output mode: orientation
    PutU32(d, s);
    d.insert(d.end(), 8, 0);  // reserved
  }
  return d;
}

std::vector<std::uint8_t> FakeXbusDevice::ConfigurationPayload() {
  return Configuration(
      device_id_, period_, 0,
      kind_ == Kind::kXbusMaster ? bus_ids_ : std::vector<std::uint32_t>{device_id_}, settings_);
}

void FakeXbusDevice::Answer(const Command& c) {
  std::unique_lock lock(mu_);
  commands_.push_back(c);
  if (ignored_.count(c.mid)) return;
  const std::uint8_t bid = ReplyBid(c);
  const auto refuse = [&] {
    lock.unlock();
    Emit(XbusFrame(bid, 0x42, {kErrorInvalidMessage}));
  };
  // The bus id's entry in settings_: a bus device's own, or a single device's.
  const bool bus = kind_ == Kind::kXbusMaster;
  const std::size_t index = bus ? static_cast<std::size_t>(c.bid) - 1 : 0;
  const bool addressed = bus ? c.bid >= 1 && c.bid <= bus_ids_.size() : c.bid == 0xFF;
  std::vector<std::uint8_t> data;
  switch (c.mid) {
    case 0x30:  // GoToConfig
      if (measuring_ && error_in_flight_) {
        error_in_flight_ = false;
        lock.unlock();
        Emit(XbusFrame(0xFF, 0x42, {kErrorInvalidMessage}));
        lock.lock();
      }
      measuring_ = false;
      break;
    case 0x10:  // GoToMeasurement: counting starts
      count_ = count_from_;
      measuring_ = true;
      lock.unlock();
      if (output_bytes_per_s() > baud_ / (1.0 + 8.0 + agent_stop_bits())) overflowed_ = true;
      lock.lock();
      break;
    case 0x00:  // ReqDID -> DeviceID
      if (device_id_bytes_) {
        data = *device_id_bytes_;
      } else if (device_id64_) {
        PutU32(data, static_cast<std::uint32_t>(*device_id64_ >> 32));
        PutU32(data, static_cast<std::uint32_t>(*device_id64_));
      } else {
        PutU32(data, device_id_);
      }
      break;
    case 0x02:  // InitBus -> InitBusResults
      if (!bus) return refuse();
      for (std::uint32_t id : init_bus_order_) PutU32(data, id);
      break;
    case 0x0C:  // ReqConfiguration -> Configuration
      data = ConfigurationPayload();
      break;
    case 0x0A:  // ReqDataLength: quaternion (+ counter)
      if (!addressed || kind_ == Kind::kMtiMtData2) return refuse();
      PutU16(data, static_cast<std::uint16_t>(16 + ((settings_[index] & 1) ? 2 : 0)));
      break;
    case 0xD2:  // SetOutputSettings
      if (!addressed || c.data.size() != 4) return refuse();
      settings_[index] = (static_cast<std::uint32_t>(c.data[0]) << 24) | (c.data[1] << 16) |
                         (c.data[2] << 8) | c.data[3];
      break;
    case 0x04:  // SetPeriod
      if (c.bid != 0xFF || c.data.size() != 2) return refuse();
      period_ = static_cast<std::uint16_t>((c.data[0] << 8) | c.data[1]);
      break;
    case 0xD4:  // SetOutputSkipFactor
      if (c.data.size() != 2) return refuse();
      skip_factor_ = static_cast<std::uint16_t>((c.data[0] << 8) | c.data[1]);
      break;
    case 0x18:  // SetBaudrate / ReqBaudrate
      if (c.data.empty()) {
        data.push_back(CodeOfBaud(baud_));
        break;
      }
      if (c.data.size() != 1) {
        return refuse();
      } else {
        const std::optional<unsigned> rate = BaudOfCode(c.data[0]);
        if (!rate || *rate > max_baud_) return refuse();
        stored_baud_ = *rate;  // taken at the next reset
      }
      break;
    case 0x40:  // Reset: acknowledged, then a restart
      measuring_ = false;
      restart_done_ = std::chrono::steady_clock::now() + std::chrono::milliseconds(kRestartMs);
      wake_ack_by_.reset();
      ++resets_;
      break;
    case 0xC0:  // SetOutputConfiguration
      if (kind_ != Kind::kMtiMtData2) return refuse();
      break;
    case 0x3F:  // WakeUpAck: stays in Config
      if (wake_ack_by_ && std::chrono::steady_clock::now() <= *wake_ack_by_) {
        wake_ack_by_.reset();
        ++wake_ups_acknowledged_;
      }
      return;
    case 0x08:
    case 0xD0:
    case 0xA4:
      break;
    default:
      return refuse();
  }
  lock.unlock();
  Emit(XbusFrame(bid, static_cast<std::uint8_t>(c.mid + 1), data));
}

void FakeXbusDevice::Restart() {
  const auto now = std::chrono::steady_clock::now();
  if (restart_done_ && now >= *restart_done_) {
    // Up again at the rate SetBaudrate stored (unless it does not take it), saying so.
    restart_done_.reset();
    if (stored_baud_ != 0 && !keep_baud_) baud_ = stored_baud_;
    Emit(XbusFrame(0xFF, 0x3E));
    wake_ack_by_ = now + std::chrono::milliseconds(kWakeUpAckMs);
  }
  if (wake_ack_by_ && now > *wake_ack_by_) {
    // No WakeUpAck: on to Measurement with the stored configuration.
    wake_ack_by_.reset();
    std::lock_guard lock(mu_);
    count_ = count_from_;
    measuring_ = true;
  }
}

void FakeXbusDevice::Serve() {
  std::vector<std::uint8_t> in;
  bool woke = false;
  while (!stop_) {
    Restart();
    pollfd p{master_fd_, POLLIN, 0};
    if (poll(&p, 1, 5) <= 0 || !(p.revents & POLLIN)) continue;
    std::uint8_t buf[256];
    const ssize_t n = ::read(master_fd_, buf, sizeof buf);
    if (n <= 0) continue;
    in.insert(in.end(), buf, buf + n);
    if (wake_up_first_ && !woke) {
      woke = true;
      Emit(XbusFrame(0xFF, 0x3E));
    }
    // The agent only sends well-formed frames with short lengths.
    while (in.size() >= 5) {
      if (in[0] != 0xFA) {
        in.erase(in.begin());
        continue;
      }
      const std::size_t len = in[3];
      if (in.size() < 5 + len) break;
      std::uint8_t sum = 0;
      for (std::size_t i = 1; i < 5 + len; ++i) sum += in[i];
      Command c{in[1], in[2], std::vector<std::uint8_t>(in.begin() + 4, in.begin() + 4 + len),
                baud_};
      in.erase(in.begin(), in.begin() + 5 + len);
      if (agent_baud() != baud_) {
        // At another rate the device would have read noise: no command, no answer.
        ++garbled_;
        continue;
      }
      if (restart_done_) continue;  // restarting: nobody listens
      if (sum == 0) Answer(c);  // a frame with a wrong checksum is not answered, as a device would
    }
  }
}

}  // namespace emotion::agent::testing

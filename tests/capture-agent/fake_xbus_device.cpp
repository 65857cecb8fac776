#include "fake_xbus_device.h"

#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <array>
#include <cstring>
#include <stdexcept>

namespace emotion::agent::testing {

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
    : kind_(kind), bus_ids_(std::move(bus_ids)) {
  // Xbus Master ids have 0x001xxxxx; MTi-100 family ids start 0x036, MTx 0x005.
  device_id_ = kind == Kind::kXbusMaster ? 0x00100ABC : kind == Kind::kMtiMtData2 ? 0x0360123F : 0x00500A1B;
  char name[256];
  if (openpty(&master_fd_, &slave_fd_, name, nullptr, nullptr) != 0) throw std::runtime_error("openpty");
  slave_path_ = name;
  termios t;
  tcgetattr(slave_fd_, &t);
  cfmakeraw(&t);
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

std::vector<FakeXbusDevice::Command> FakeXbusDevice::commands() {
  std::lock_guard lock(mu_);
  return commands_;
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

std::vector<std::uint8_t> FakeXbusDevice::BusData(std::uint16_t counter,
                                                  const std::vector<std::array<float, 4>>& quats) {
  std::vector<std::uint8_t> d;
  PutU16(d, counter);
  for (const auto& q : quats) for (float c : q) PutFloat(d, c);
  return XbusFrame(0xFF, 0x32, d);
}

std::vector<std::uint8_t> FakeXbusDevice::MtData2(std::uint16_t counter, std::uint32_t time_fine,
                                                  const std::array<float, 4>& q) {
  std::vector<std::uint8_t> d = {0x10, 0x20, 0x02};
  PutU16(d, counter);
  d.insert(d.end(), {0x10, 0x60, 0x04});
  PutU32(d, time_fine);
  d.insert(d.end(), {0x20, 0x10, 0x10});
  for (float c : q) PutFloat(d, c);
  return XbusFrame(0xFF, 0x36, d);
}

std::vector<std::uint8_t> FakeXbusDevice::LegacyMtData(std::uint16_t counter, const std::array<float, 4>& q) {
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
  {
    std::lock_guard lock(mu_);
    n = count_++;
  }
  const auto counter = static_cast<std::uint16_t>(n & 0xFFFF);
  switch (kind_) {
    case Kind::kXbusMaster: Write(BusData(counter, quats)); break;
    case Kind::kMtiMtData2: Write(MtData2(counter, static_cast<std::uint32_t>((n * 100) & 0xFFFFFFFF), quats.at(0))); break;
    case Kind::kMtxLegacy: Write(LegacyMtData(counter, quats.at(0))); break;
  }
  return n;
}

void FakeXbusDevice::Answer(const Command& c) {
  {
    std::lock_guard lock(mu_);
    commands_.push_back(c);
    if (ignored_.count(c.mid)) return;
  }
  const std::uint8_t ack = c.mid + 1;
  std::vector<std::uint8_t> data;
  switch (c.mid) {
    case 0x30: measuring_ = false; break;               // GoToConfig
    case 0x10: {                                         // GoToMeasurement: counting starts
      std::lock_guard lock(mu_);
      count_ = count_from_;
      measuring_ = true;
      break;
    }
    case 0x00: PutU32(data, device_id_); break;         // ReqDID -> DeviceID
    case 0x02:                                           // InitBus -> InitBusResults
      if (kind_ != Kind::kXbusMaster) return Write(XbusFrame(0xFF, 0x42, {0x04}));
      for (std::uint32_t id : bus_ids_) PutU32(data, id);
      break;
    case 0x0A:                                           // ReqDataLength: quaternion (+ counter)
      PutU16(data, kind_ == Kind::kMtxLegacy ? 18 : 16);
      break;
    case 0xC0:                                           // SetOutputConfiguration
      if (kind_ != Kind::kMtiMtData2) return Write(XbusFrame(0xFF, 0x42, {0x04}));
      break;
    case 0x3F: return;                                   // WakeUpAck: nothing to answer
    case 0x04: case 0x08: case 0xD0: case 0xD2: case 0xA4: break;
    default: return Write(XbusFrame(c.bid, 0x42, {0x04}));
  }
  Write(XbusFrame(c.bid, ack, data));
}

void FakeXbusDevice::Serve() {
  std::vector<std::uint8_t> in;
  bool woke = false;
  while (!stop_) {
    pollfd p{master_fd_, POLLIN, 0};
    if (poll(&p, 1, 20) <= 0 || !(p.revents & POLLIN)) continue;
    std::uint8_t buf[256];
    const ssize_t n = ::read(master_fd_, buf, sizeof buf);
    if (n <= 0) continue;
    in.insert(in.end(), buf, buf + n);
    if (wake_up_first_ && !woke) {
      woke = true;
      Write(XbusFrame(0xFF, 0x3E));
    }
    // The agent only sends well-formed frames with short lengths.
    while (in.size() >= 5) {
      if (in[0] != 0xFA) { in.erase(in.begin()); continue; }
      const std::size_t len = in[3];
      if (in.size() < 5 + len) break;
      std::uint8_t sum = 0;
      for (std::size_t i = 1; i < 5 + len; ++i) sum += in[i];
      Command c{in[1], in[2], std::vector<std::uint8_t>(in.begin() + 4, in.begin() + 4 + len)};
      in.erase(in.begin(), in.begin() + 5 + len);
      if (sum == 0) Answer(c);  // a frame with a wrong checksum is not answered, as a device would
    }
  }
}

}  // namespace emotion::agent::testing

// A fake SlimeVR tracker board on loopback UDP, for the agent's tests: its own socket, a MAC (or
// none, as old firmware), a packet counter, and packets built from the protocol facts
// (/work/shared/protocols/slimevr.md), not with the agent's encoder. PingAnswerer echoes the
// agent's pings as the firmware does, or loses them.
#pragma once

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "emotion/quat.h"

namespace emotion::agent::testing {

using Bytes = std::vector<std::uint8_t>;

inline void PutI32(Bytes& b, std::int32_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  for (int s = 24; s >= 0; s -= 8) b.push_back(static_cast<std::uint8_t>(u >> s));
}
inline void PutU64(Bytes& b, std::uint64_t v) {
  for (int s = 56; s >= 0; s -= 8) b.push_back(static_cast<std::uint8_t>(v >> s));
}
inline void PutF32(Bytes& b, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  PutI32(b, static_cast<std::int32_t>(u));
}
inline Bytes Header(std::int32_t type, std::uint64_t number) {
  Bytes b;
  PutI32(b, type);
  PutU64(b, number);
  return b;
}

// What a tracker's handshake says of its MAC: current firmware sends it; old firmware stops
// before it, or sends zeros.
enum class Mac { kSent, kNone, kZeros };

// One fake tracker board: its own UDP socket on loopback, a MAC, a packet counter.
class FakeTracker {
 public:
  FakeTracker(std::uint16_t server_port, std::uint8_t mac_last, Mac mac = Mac::kSent)
      : mac_{0x02, 0x11, 0x22, 0x33, 0x44, mac_last}, mac_mode_(mac) {
    fd_ = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in local{};
    local.sin_family = AF_INET;
    local.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    bind(fd_, reinterpret_cast<const sockaddr*>(&local), sizeof local);
    server_.sin_family = AF_INET;
    server_.sin_port = htons(server_port);
    server_.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  }
  ~FakeTracker() { close(fd_); }

  int fd() const { return fd_; }
  // "127.0.0.1:port", the address the agent sees it at.
  std::string address() const {
    sockaddr_in local{};
    socklen_t n = sizeof local;
    getsockname(fd_, reinterpret_cast<sockaddr*>(&local), &n);
    return "127.0.0.1:" + std::to_string(ntohs(local.sin_port));
  }
  // Its sensor's key: by MAC, or by address when it sends none.
  std::string id() const { return mac_mode_ == Mac::kSent ? mac_text() : address(); }

  std::string mac_text() const {
    char buf[18];
    std::snprintf(buf, sizeof buf, "%02x:%02x:%02x:%02x:%02x:%02x", mac_[0], mac_[1], mac_[2],
                  mac_[3], mac_[4], mac_[5]);
    return buf;
  }
  std::string key(int sensor) const { return "slimevr:" + id() + "/" + std::to_string(sensor); }

  void Send(const Bytes& b) {
    sendto(fd_, b.data(), b.size(), 0, reinterpret_cast<const sockaddr*>(&server_), sizeof server_);
  }
  // Waits up to `ms` for a datagram from the server.
  std::optional<Bytes> Receive(int ms = 2000) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, ms) <= 0) return std::nullopt;
    Bytes b(2048);
    const ssize_t n = recv(fd_, b.data(), b.size(), 0);
    if (n < 0) return std::nullopt;
    b.resize(static_cast<std::size_t>(n));
    return b;
  }
  // Waits for a datagram satisfying `match`, skipping heartbeats and the like.
  std::optional<Bytes> ReceiveMatching(const std::function<bool(const Bytes&)>& match) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    while (std::chrono::steady_clock::now() < deadline) {
      auto b = Receive(100);
      if (b && match(*b)) return b;
    }
    return std::nullopt;
  }

  Bytes HandshakePacket() {
    Bytes b = Header(3, 0);
    for (int v : {4, 5, 2, 0, 0, 0, 22}) PutI32(b, v);  // board, imu, mcu, legacy x3, protocol
    const std::string fw = "0.5.3";
    b.push_back(static_cast<std::uint8_t>(fw.size()));
    b.insert(b.end(), fw.begin(), fw.end());
    if (mac_mode_ == Mac::kSent) b.insert(b.end(), mac_.begin(), mac_.end());
    if (mac_mode_ == Mac::kZeros) b.insert(b.end(), 6, 0);
    return b;
  }
  bool Handshake() {
    Send(HandshakePacket());
    auto reply = ReceiveMatching([](const Bytes& b) { return b.size() == 64 && b[0] == 3; });
    return reply && std::memcmp(reply->data() + 1, "Hey OVR =D 5", 12) == 0;
  }
  Bytes SensorInfoPacket(std::uint8_t sensor) {
    Bytes b = Header(15, ++number_);
    b.insert(b.end(), {sensor, 1, 5});
    return b;
  }
  Bytes RotationPacket(std::uint8_t sensor, double yaw_deg, std::uint64_t number) {
    Bytes b = Header(17, number);
    b.push_back(sensor);
    b.push_back(1);
    const double h = yaw_deg * kRadPerDeg / 2;
    for (double c : {0.0, 0.0, std::sin(h), std::cos(h)})
      PutF32(b, static_cast<float>(c));  // x y z w
    b.push_back(0);
    return b;
  }
  std::uint64_t next_number() { return ++number_; }

 private:
  std::array<std::uint8_t, 6> mac_;
  Mac mac_mode_;
  int fd_;
  sockaddr_in server_{};
  std::uint64_t number_ = 0;
};

// Echoes the agent's pings to `tracker` from a thread of its own, as a tracker's firmware does
// (the datagram back unchanged), or not: `answer(n)` says whether to answer the n-th (from 0).
class PingAnswerer {
 public:
  PingAnswerer(FakeTracker& tracker, std::function<bool(int)> answer)
      : tracker_(tracker), answer_(std::move(answer)), thread_([this] { Run(); }) {}
  ~PingAnswerer() {
    stop_ = true;
    thread_.join();
  }
  int seen() const { return seen_; }

 private:
  void Run() {
    while (!stop_) {
      pollfd p{tracker_.fd(), POLLIN, 0};
      if (poll(&p, 1, 10) <= 0) continue;
      Bytes b(2048);
      const ssize_t n = recv(tracker_.fd(), b.data(), b.size(), 0);
      if (n != 16 || b[3] != 10) continue;  // heartbeats and the like
      b.resize(16);
      if (answer_(seen_++)) tracker_.Send(b);
    }
  }
  FakeTracker& tracker_;
  std::function<bool(int)> answer_;
  std::atomic<bool> stop_{false};
  std::atomic<int> seen_{0};
  std::thread thread_;
};

}  // namespace emotion::agent::testing

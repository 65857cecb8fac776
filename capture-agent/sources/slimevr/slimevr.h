// The SlimeVR tracker UDP protocol: parsing what trackers send and encoding what the server
// answers. Protocol facts: /work/shared/protocols/slimevr.md. Pure byte handling, no I/O: the UDP
// server (slimevr_source.h) and the fuzz target both use it.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "emotion/quat.h"
#include "emotion/status.h"

namespace emotion::agent::slimevr {

inline constexpr std::uint16_t kDefaultPort = 6969;
// A UDP datagram is at most 64 KiB; trackers send far less. Longer input is refused unread.
inline constexpr std::size_t kMaxDatagram = 2048;
inline constexpr std::size_t kMaxBundleItems = 64;
inline constexpr std::uint8_t kWholeDevice = 255;

enum PacketType : std::int32_t {
  kHeartbeat = 0,
  kRotationLegacy = 1,  // tracker -> server: float x y z w; server -> tracker: heartbeat
  kHandshake = 3,
  kAccel = 4,
  kPing = 10,
  kBattery = 12,
  kTap = 13,
  kError = 14,
  kSensorInfo = 15,
  kRotationData = 17,
  kMagnetometerAccuracy = 18,
  kSignalStrength = 19,
  kTemperature = 20,
  kFeatureFlags = 22,
  kBundle = 100,
};

struct Handshake {
  std::int32_t board = 0, imu = 0, mcu = 0, protocol_version = 0;
  std::string firmware;
  std::array<std::uint8_t, 6> mac{};
  bool mac_sent = false;        // older firmware stops before the MAC
  std::string MacText() const;  // "aa:bb:cc:dd:ee:ff"
  // A MAC that names the tracker: sent and not all zeros (which old firmware sends instead).
  bool HasMac() const;
};
struct SensorInfo {
  std::uint8_t sensor_id = 0;
  std::uint8_t status = 0;  // 0 offline, 1 ok, 2 error
  std::uint8_t imu = 0;
};
struct Rotation {
  std::uint8_t sensor_id = 0;
  std::uint8_t data_type = 1;     // 1 normal, 2 correction
  Quat orientation = Identity();  // as sent, (w, x, y, z) after reordering from x y z w
  std::uint8_t accuracy = 0;
};
struct Battery {
  float voltage = 0, level = 0;
};
struct Signal {
  std::uint8_t sensor_id = kWholeDevice;
  std::int8_t rssi = 0;
};
struct Ping {
  std::int32_t id = 0;
};
struct Heartbeat {};
struct Other {
  std::int32_t type = 0;
};  // understood framing, content the agent does not use

using Body = std::variant<Heartbeat, Handshake, SensorInfo, Rotation, Battery, Signal, Ping, Other>;

struct Packet {
  std::uint64_t number = 0;
  bool numbered = true;  // bundle items carry none
  Body body;
};

// Parses one datagram. A bundle (type 100) becomes its inner packets, all with the bundle's
// number. Fails, saying what and where, on short payloads, impossible bundle lengths, oversized
// datagrams. Unknown types with a valid header are returned as Other.
Result<std::vector<Packet>> Parse(std::span<const std::uint8_t> datagram);

// Server -> tracker.
std::vector<std::uint8_t> HandshakeReply();                                            // 64 bytes
std::vector<std::uint8_t> SensorInfoAck(std::uint8_t sensor_id, std::uint8_t status);  // 6 bytes
std::vector<std::uint8_t> HeartbeatToTracker();            // type 1, number 0
std::vector<std::uint8_t> PingToTracker(std::int32_t id);  // type 10, number 0, id; echoed back

}  // namespace emotion::agent::slimevr

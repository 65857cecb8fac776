#include "capture-agent/sources/slimevr/slimevr.h"

#include <cstdio>
#include <cstring>

namespace emotion::agent::slimevr {
namespace {

// Reads big-endian fields from a bounded span; every read says whether the bytes were there.
class Cursor {
 public:
  explicit Cursor(std::span<const std::uint8_t> bytes) : bytes_(bytes) {}
  std::size_t left() const { return bytes_.size() - at_; }
  bool U8(std::uint8_t& v) {
    if (left() < 1) return false;
    v = bytes_[at_++];
    return true;
  }
  bool U16(std::uint16_t& v) {
    if (left() < 2) return false;
    v = static_cast<std::uint16_t>((bytes_[at_] << 8) | bytes_[at_ + 1]);
    at_ += 2;
    return true;
  }
  bool U32(std::uint32_t& v) {
    if (left() < 4) return false;
    v = 0;
    for (int i = 0; i < 4; ++i) v = (v << 8) | bytes_[at_ + i];
    at_ += 4;
    return true;
  }
  bool I32(std::int32_t& v) {
    std::uint32_t u;
    if (!U32(u)) return false;
    v = static_cast<std::int32_t>(u);
    return true;
  }
  bool U64(std::uint64_t& v) {
    std::uint32_t hi, lo;
    if (left() < 8) return false;
    U32(hi);
    U32(lo);
    v = (static_cast<std::uint64_t>(hi) << 32) | lo;
    return true;
  }
  bool F32(float& f) {
    std::uint32_t u;
    if (!U32(u)) return false;
    std::memcpy(&f, &u, sizeof f);
    return true;
  }
  // A u8-length-prefixed ASCII string.
  bool ShortString(std::string& s) {
    std::uint8_t n;
    if (!U8(n) || left() < n) return false;
    s.assign(reinterpret_cast<const char*>(bytes_.data() + at_), n);
    at_ += n;
    return true;
  }
  bool Bytes(std::uint8_t* out, std::size_t n) {
    if (left() < n) return false;
    std::memcpy(out, bytes_.data() + at_, n);
    at_ += n;
    return true;
  }
  std::span<const std::uint8_t> Take(std::size_t n) {
    auto s = bytes_.subspan(at_, n);
    at_ += n;
    return s;
  }

 private:
  std::span<const std::uint8_t> bytes_;
  std::size_t at_ = 0;
};

Status Short(std::int32_t type, const char* what) {
  return Status::Corrupt("packet type " + std::to_string(type) + ": " + what + " cut off");
}

Result<Body> ParseBody(std::int32_t type, std::span<const std::uint8_t> payload) {
  Cursor c(payload);
  switch (type) {
    case kHeartbeat:
      return Body{Heartbeat{}};
    case kHandshake: {
      Handshake h;
      std::int32_t legacy;
      // Older firmware stops early; everything after the board id is optional.
      if (!c.I32(h.board)) return Short(type, "board id");
      if (c.I32(h.imu) && c.I32(h.mcu) && c.I32(legacy) && c.I32(legacy) && c.I32(legacy) &&
          c.I32(h.protocol_version) && c.ShortString(h.firmware)) {
        h.mac_sent = c.Bytes(h.mac.data(), h.mac.size());
      }
      return Body{h};
    }
    case kRotationLegacy: {
      float x, y, z, w;
      if (!(c.F32(x) && c.F32(y) && c.F32(z) && c.F32(w))) return Short(type, "quaternion");
      Rotation r;
      r.orientation = Quat(w, x, y, z);
      return Body{r};
    }
    case kRotationData: {
      Rotation r;
      float x, y, z, w;
      if (!(c.U8(r.sensor_id) && c.U8(r.data_type) && c.F32(x) && c.F32(y) && c.F32(z) &&
            c.F32(w))) {
        return Short(type, "rotation");
      }
      c.U8(r.accuracy);  // optional
      r.orientation = Quat(w, x, y, z);
      return Body{r};
    }
    case kSensorInfo: {
      SensorInfo s;
      if (!(c.U8(s.sensor_id) && c.U8(s.status))) return Short(type, "sensor info");
      c.U8(s.imu);
      return Body{s};
    }
    case kBattery: {
      Battery b;
      float first;
      if (!c.F32(first)) return Short(type, "battery");
      // Older firmware sends the level alone.
      if (c.F32(b.level))
        b.voltage = first;
      else
        b.level = first;
      return Body{b};
    }
    case kSignalStrength: {
      Signal s;
      std::uint8_t rssi;
      if (!(c.U8(s.sensor_id) && c.U8(rssi))) return Short(type, "signal strength");
      s.rssi = static_cast<std::int8_t>(rssi);
      return Body{s};
    }
    case kPing: {
      Ping p;
      if (!c.I32(p.id)) return Short(type, "ping id");
      return Body{p};
    }
    default:
      return Body{Other{type}};
  }
}

}  // namespace

std::string Handshake::MacText() const {
  char buf[18];
  std::snprintf(buf, sizeof buf, "%02x:%02x:%02x:%02x:%02x:%02x", mac[0], mac[1], mac[2], mac[3],
                mac[4], mac[5]);
  return buf;
}

bool Handshake::HasMac() const {
  if (!mac_sent) return false;
  for (std::uint8_t b : mac) {
    if (b != 0) return true;
  }
  return false;
}

Result<std::vector<Packet>> Parse(std::span<const std::uint8_t> datagram) {
  if (datagram.size() > kMaxDatagram) {
    return Status::Corrupt("datagram of " + std::to_string(datagram.size()) +
                           " bytes is longer than any tracker sends");
  }
  Cursor c(datagram);
  std::int32_t type;
  std::uint64_t number;
  if (!c.I32(type) || !c.U64(number)) {
    return Status::Corrupt("datagram of " + std::to_string(datagram.size()) +
                           " bytes is shorter than the 12-byte header");
  }
  std::vector<Packet> out;
  if (type != kBundle) {
    Result<Body> body = ParseBody(type, c.Take(c.left()));
    if (!body.ok()) return body.status();
    out.push_back({number, true, std::move(*body)});
    return out;
  }
  while (c.left() > 0) {
    std::uint16_t length;
    std::int32_t inner;
    if (!c.U16(length))
      return Status::Corrupt("bundle item " + std::to_string(out.size()) + ": length cut off");
    if (length < 4 || length > c.left()) {
      return Status::Corrupt("bundle item " + std::to_string(out.size()) + ": length " +
                             std::to_string(length) + " does not fit the " +
                             std::to_string(c.left()) + " bytes left");
    }
    if (out.size() >= kMaxBundleItems) return Status::Corrupt("bundle has more than 64 items");
    c.I32(inner);
    if (inner == kBundle)
      return Status::Corrupt("bundle item " + std::to_string(out.size()) + " is itself a bundle");
    Result<Body> body = ParseBody(inner, c.Take(length - 4u));
    if (!body.ok()) return body.status().WithContext("bundle item " + std::to_string(out.size()));
    out.push_back({number, false, std::move(*body)});
  }
  return out;
}

std::vector<std::uint8_t> HandshakeReply() {
  std::vector<std::uint8_t> r(64, 0);
  r[0] = 3;
  static constexpr char kHello[] = "Hey OVR =D 5";
  std::memcpy(r.data() + 1, kHello, sizeof kHello - 1);
  return r;
}

namespace {
std::vector<std::uint8_t> Header(std::int32_t type) {
  std::vector<std::uint8_t> h(12, 0);
  const auto u = static_cast<std::uint32_t>(type);
  h[0] = static_cast<std::uint8_t>(u >> 24);
  h[1] = static_cast<std::uint8_t>(u >> 16);
  h[2] = static_cast<std::uint8_t>(u >> 8);
  h[3] = static_cast<std::uint8_t>(u);
  return h;
}
}  // namespace

std::vector<std::uint8_t> SensorInfoAck(std::uint8_t sensor_id, std::uint8_t status) {
  return {0, 0, 0, static_cast<std::uint8_t>(kSensorInfo), sensor_id, status};
}

std::vector<std::uint8_t> HeartbeatToTracker() { return Header(kRotationLegacy); }

std::vector<std::uint8_t> PingToTracker(std::int32_t id) {
  std::vector<std::uint8_t> p = Header(kPing);
  const auto u = static_cast<std::uint32_t>(id);
  for (int shift = 24; shift >= 0; shift -= 8) p.push_back(static_cast<std::uint8_t>(u >> shift));
  return p;
}

}  // namespace emotion::agent::slimevr

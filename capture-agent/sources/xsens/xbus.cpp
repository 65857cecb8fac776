#include "capture-agent/sources/xsens/xbus.h"

#include <cstdio>
#include <cstring>

namespace emotion::agent::xbus {
namespace {

std::string Hex(unsigned v, int digits) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%0*X", digits, v);
  return buf;
}

// Bytes per value for the legacy output settings' format bits (0x300 mask).
std::size_t LegacyValueBytes(std::uint32_t settings) {
  switch (settings & 0x300) {
    case 0x000:  // float32
    case 0x100:  // fixed 12.20
      return 4;
    case 0x200:
      return 6;  // fixed 16.32
    default:
      return 8;  // double
  }
}

// One value in the given precision: 0 float32, 1 fixed 12.20, 2 fixed 16.32, 3 double.
double ReadValue(const std::uint8_t* p, unsigned precision) {
  switch (precision) {
    case 0: {
      const std::uint32_t bits = ReadU32(p);
      float f;
      std::memcpy(&f, &bits, sizeof f);
      return f;
    }
    case 1:
      return static_cast<double>(static_cast<std::int32_t>(ReadU32(p))) / 1048576.0;
    case 2: {
      const double fraction = static_cast<double>(ReadU32(p)) / 4294967296.0;
      const auto integer = static_cast<std::int16_t>(ReadU16(p + 4));
      return integer + fraction;
    }
    default: {
      const std::uint64_t bits = (static_cast<std::uint64_t>(ReadU32(p)) << 32) | ReadU32(p + 4);
      double d;
      std::memcpy(&d, &bits, sizeof d);
      return d;
    }
  }
}

std::size_t PrecisionBytes(unsigned precision) {
  static constexpr std::size_t kBytes[4] = {4, 4, 6, 8};
  return kBytes[precision & 3];
}

}  // namespace

std::uint16_t ReadU16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}
std::uint32_t ReadU32(const std::uint8_t* p) {
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
         (static_cast<std::uint32_t>(p[2]) << 8) | p[3];
}
void AppendU16(std::vector<std::uint8_t>& out, std::uint16_t v) {
  out.push_back(static_cast<std::uint8_t>(v >> 8));
  out.push_back(static_cast<std::uint8_t>(v));
}
void AppendU32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  AppendU16(out, static_cast<std::uint16_t>(v >> 16));
  AppendU16(out, static_cast<std::uint16_t>(v));
}

std::string MidName(std::uint8_t mid) {
  const char* name = nullptr;
  switch (mid) {
    case kReqDid:
      name = "ReqDID";
      break;
    case kDeviceId:
      name = "DeviceID";
      break;
    case kInitBus:
      name = "InitBus";
      break;
    case kInitBusResults:
      name = "InitBusResults";
      break;
    case kSetPeriod:
      name = "SetPeriod";
      break;
    case kBusPower:
      name = "BusPower";
      break;
    case kReqDataLength:
      name = "ReqDataLength";
      break;
    case kDataLength:
      name = "DataLength";
      break;
    case kReqConfiguration:
      name = "ReqConfiguration";
      break;
    case kConfiguration:
      name = "Configuration";
      break;
    case kGoToMeasurement:
      name = "GoToMeasurement";
      break;
    case kSetBaudrate:
      name = "SetBaudrate";
      break;
    case kBaudrateAck:
      name = "Baudrate";
      break;
    case kGoToConfig:
      name = "GoToConfig";
      break;
    case kMtData:
      name = "MTData";
      break;
    case kMtData2:
      name = "MTData2";
      break;
    case kWakeUp:
      name = "WakeUp";
      break;
    case kWakeUpAck:
      name = "WakeUpAck";
      break;
    case kReset:
      name = "Reset";
      break;
    case kResetAck:
      name = "ResetAck";
      break;
    case kError:
      name = "Error";
      break;
    case kResetOrientation:
      name = "ResetOrientation";
      break;
    case kSetOutputConfiguration:
      name = "SetOutputConfiguration";
      break;
    case kSetOutputMode:
      name = "SetOutputMode";
      break;
    case kSetOutputSettings:
      name = "SetOutputSettings";
      break;
    case kSetOutputSkipFactor:
      name = "SetOutputSkipFactor";
      break;
    default:
      break;
  }
  const std::string hex = Hex(mid, 2);
  return name ? std::string(name) + " (" + hex + ")" : "message " + hex;
}

std::vector<std::uint8_t> Encode(std::uint8_t bid, std::uint8_t mid,
                                 std::span<const std::uint8_t> data) {
  std::vector<std::uint8_t> out;
  out.reserve(data.size() + 7);
  out.push_back(kPreamble);
  out.push_back(bid);
  out.push_back(mid);
  if (data.size() < 0xFF) {
    out.push_back(static_cast<std::uint8_t>(data.size()));
  } else {
    out.push_back(0xFF);
    AppendU16(out, static_cast<std::uint16_t>(data.size()));
  }
  out.insert(out.end(), data.begin(), data.end());
  unsigned sum = 0;
  for (std::size_t i = 1; i < out.size(); ++i) sum += out[i];
  out.push_back(static_cast<std::uint8_t>(-sum));
  return out;
}

void FrameReader::Feed(std::span<const std::uint8_t> bytes) {
  // Compact before growing so the buffer never holds more than one maximal frame of history.
  // The running sums keep their differences, which is all that is read of them.
  if (start_ > 0 && start_ >= buffer_.size() / 2) {
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(start_));
    sums_.erase(sums_.begin(), sums_.begin() + static_cast<std::ptrdiff_t>(start_));
    start_ = 0;
  }
  buffer_.insert(buffer_.end(), bytes.begin(), bytes.end());
  sums_.reserve(buffer_.size() + 1);
  for (const std::uint8_t b : bytes) sums_.push_back(static_cast<std::uint8_t>(sums_.back() + b));
}

void FrameReader::EndOfInput() { ended_ = true; }

void FrameReader::Skip(std::size_t n) {
  start_ += n;
  skipped_bytes_ += n;
}

std::optional<FrameReader::Claim> FrameReader::ClaimAt(std::size_t at) const {
  const std::size_t avail = buffer_.size() - at;
  const std::uint8_t* p = buffer_.data() + at;
  if (avail < 4) return std::nullopt;
  Claim c;
  c.length = p[3];
  if (c.length == 0xFF) {
    if (avail < 6) return std::nullopt;
    c.header = 6;
    c.length = ReadU16(p + 4);
  }
  c.total = c.header + c.length + 1;
  return c;
}

bool FrameReader::ChecksumOk(std::size_t at, std::size_t total) const {
  // BID through the checksum byte add up to 0 mod 256: two running sums, whatever the length.
  return static_cast<std::uint8_t>(sums_[at + total] - sums_[at + 1]) == 0;
}

bool FrameReader::CompleteFrameWithin(std::size_t from, std::size_t end) const {
  for (std::size_t i = from; i < end; ++i) {
    if (buffer_[i] != kPreamble) continue;
    const std::optional<Claim> c = ClaimAt(i);
    if (c && c->length <= max_payload_ && c->total <= end - i && ChecksumOk(i, c->total))
      return true;
  }
  return false;
}

std::optional<Message> FrameReader::Next() {
  while (true) {
    // Find a preamble.
    const std::size_t avail = buffer_.size() - start_;
    const std::uint8_t* p = buffer_.data() + start_;
    if (avail == 0) return std::nullopt;
    if (p[0] != kPreamble) {
      const void* found = std::memchr(p, kPreamble, avail);
      const std::size_t skip =
          found ? static_cast<std::size_t>(static_cast<const std::uint8_t*>(found) - p) : avail;
      Skip(skip);
      continue;
    }
    const std::optional<Claim> claim = ClaimAt(start_);
    if (!claim) {
      if (!ended_) return std::nullopt;
      Skip(avail);  // the end of a file: a header cut off is no frame
      continue;
    }
    if (claim->length > max_payload_) {
      ++oversized_;
      Skip(1);
      continue;
    }
    if (avail < claim->total) {
      // The rest of the claimed frame has not come. In a file it is coming, until the end, after
      // which nothing does: the claim was noise. On a line a stray preamble in noise can claim a
      // long length and hold back the real frames behind it until that many bytes arrive: when a
      // complete valid frame already starts inside the claimed span, the claim was noise.
      const bool noise =
          ended_ || (input_ == Input::kLine && CompleteFrameWithin(start_ + 1, buffer_.size()));
      if (!noise) return std::nullopt;
      Skip(1);
      continue;
    }
    if (!ChecksumOk(start_, claim->total)) {
      ++bad_checksums_;
      Skip(1);  // the real frame may start inside this one
      continue;
    }
    Message m;
    m.bid = p[1];
    m.mid = p[2];
    m.data.assign(p + claim->header, p + claim->header + claim->length);
    start_ += claim->total;
    return m;
  }
}

Result<LegacyLayout> LegacyLayout::From(std::uint16_t mode, std::uint32_t settings) {
  constexpr std::uint16_t kSupportedMode = 0x0001 | 0x0002 | 0x0004 | 0x0800;
  if (mode & ~kSupportedMode) {
    return Status::Unsupported(
        "output mode " + Hex(mode, 4) +
        " has fields the agent does not read (raw, aux, position, velocity)");
  }
  if (!(mode & 0x0004))
    return Status::Unsupported("output mode " + Hex(mode, 4) + " has no orientation");
  if ((settings & 0x0C) != 0) {
    return Status::Unsupported("output settings " + Hex(settings, 8) +
                               " ask for Euler or matrix orientation; the agent reads quaternions");
  }
  LegacyLayout l;
  l.output_mode = mode;
  l.output_settings = settings;
  return l;
}

std::size_t LegacyLayout::BlockBytes() const {
  const std::size_t v = LegacyValueBytes(output_settings);
  std::size_t n = 0;
  if (output_mode & 0x0001) n += v;  // temperature
  if (output_mode & 0x0002) {        // calibrated acc, gyr, mag unless omitted
    for (std::uint32_t omit : {0x10u, 0x20u, 0x40u}) {
      if (!(output_settings & omit)) n += 3 * v;
    }
  }
  if (output_mode & 0x0004) n += 4 * v;  // quaternion
  if (output_mode & 0x0800) n += 1;      // status
  if (output_settings & 0x1) n += 2;     // sample counter
  if (output_settings & 0x2) n += 12;    // UTC
  return n;
}

Result<OrientationSample> ParseLegacyBlock(std::span<const std::uint8_t> block,
                                           const LegacyLayout& layout) {
  if (block.size() != layout.BlockBytes()) {
    return Status::Corrupt("MTData block has " + std::to_string(block.size()) +
                           " bytes, the configured output has " +
                           std::to_string(layout.BlockBytes()));
  }
  const std::size_t v = LegacyValueBytes(layout.output_settings);
  const unsigned precision = (layout.output_settings >> 8) & 3;
  std::size_t at = 0;
  if (layout.output_mode & 0x0001) at += v;
  if (layout.output_mode & 0x0002) {
    for (std::uint32_t omit : {0x10u, 0x20u, 0x40u}) {
      if (!(layout.output_settings & omit)) at += 3 * v;
    }
  }
  OrientationSample s;
  const std::uint8_t* q = block.data() + at;
  s.orientation = Quat(ReadValue(q, precision), ReadValue(q + v, precision),
                       ReadValue(q + 2 * v, precision), ReadValue(q + 3 * v, precision));
  at += 4 * v;
  if (layout.output_mode & 0x0800) at += 1;
  if (layout.output_settings & 0x1) s.counter = ReadU16(block.data() + at);
  return s;
}

Result<BusData> ParseBusData(std::span<const std::uint8_t> payload,
                             std::span<const LegacyLayout> layouts) {
  std::size_t expected = 2;
  for (const LegacyLayout& l : layouts) expected += l.BlockBytes();
  if (payload.size() != expected) {
    return Status::Corrupt("BusData has " + std::to_string(payload.size()) + " bytes, " +
                           std::to_string(layouts.size()) + " devices need " +
                           std::to_string(expected));
  }
  BusData bus;
  bus.counter = ReadU16(payload.data());
  std::size_t at = 2;
  for (std::size_t i = 0; i < layouts.size(); ++i) {
    const std::size_t n = layouts[i].BlockBytes();
    Result<OrientationSample> s = ParseLegacyBlock(payload.subspan(at, n), layouts[i]);
    if (!s.ok()) return s.status().WithContext("bus device " + std::to_string(i + 1));
    bus.devices.push_back(*s);
    at += n;
  }
  return bus;
}

Result<OrientationSample> ParseMtData2(std::span<const std::uint8_t> payload) {
  OrientationSample s;
  std::size_t at = 0;
  while (at < payload.size()) {
    if (payload.size() - at < 3) {
      return Status::Corrupt("MTData2 item header cut off at byte " + std::to_string(at));
    }
    const std::uint16_t id = ReadU16(payload.data() + at);
    const std::size_t size = payload[at + 2];
    const std::uint8_t* d = payload.data() + at + 3;
    if (payload.size() - at - 3 < size) {
      return Status::Corrupt("MTData2 item " + Hex(id, 4) + " claims " + std::to_string(size) +
                             " bytes past the end");
    }
    const std::uint16_t kind = id & 0xFFF0;
    const unsigned precision = id & 0x3;
    if (kind == 0x2010) {
      if ((id & 0xC) == 0x4) {
        return Status::Unsupported("MTData2 quaternion in NED; configure ENU or NWU output");
      }
      if (size != 4 * PrecisionBytes(precision)) {
        return Status::Corrupt("MTData2 quaternion item has " + std::to_string(size) + " bytes");
      }
      const std::size_t v = PrecisionBytes(precision);
      s.orientation = Quat(ReadValue(d, precision), ReadValue(d + v, precision),
                           ReadValue(d + 2 * v, precision), ReadValue(d + 3 * v, precision));
    } else if (id == 0x1020) {
      if (size != 2)
        return Status::Corrupt("MTData2 packet counter has " + std::to_string(size) + " bytes");
      s.counter = ReadU16(d);
    } else if (id == 0x1060) {
      if (size != 4)
        return Status::Corrupt("MTData2 sample time fine has " + std::to_string(size) + " bytes");
      s.sample_time_fine = ReadU32(d);
    } else if (id == 0xC810 || id == 0xC811) {
      if (size != kAwindaSnapshotBytes)
        return Status::Corrupt("MTData2 Awinda snapshot has " + std::to_string(size) + " bytes");
      s.snapshot = OrientationSample::Snapshot{ReadU32(d), ReadU32(d + 4), id == 0xC811};
    }
    at += 3 + size;
  }
  return s;
}

Result<std::vector<std::uint32_t>> ParseDeviceIds(std::span<const std::uint8_t> payload) {
  if (payload.size() % 4 != 0) {
    return Status::Corrupt("device id list of " + std::to_string(payload.size()) +
                           " bytes is not a multiple of 4");
  }
  if (payload.size() / 4 > kMaxBusDevices) {
    return Status::Unsupported(std::to_string(payload.size() / 4) +
                               " devices on the bus; the agent reads at most 10");
  }
  std::vector<std::uint32_t> ids;
  for (std::size_t i = 0; i < payload.size(); i += 4) ids.push_back(ReadU32(payload.data() + i));
  return ids;
}

bool IsXbusMaster(std::uint32_t device_id) { return (device_id & 0x00F00000) == 0x00100000; }
bool IsXbusMaster(const DeviceId& id) {
  return id.bytes == 4 && IsXbusMaster(static_cast<std::uint32_t>(id.value));
}

std::string DeviceId::Hex() const {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%0*llX", bytes == 8 ? 16 : 8,
                static_cast<unsigned long long>(value));
  return buf;
}

Result<DeviceId> ParseDeviceId(std::span<const std::uint8_t> payload) {
  DeviceId id;
  if (payload.size() == 4) {
    id.value = ReadU32(payload.data());
  } else if (payload.size() == 8) {
    id.value =
        (static_cast<std::uint64_t>(ReadU32(payload.data())) << 32) | ReadU32(payload.data() + 4);
    id.bytes = 8;
  } else {
    return Status::Corrupt(
        "DeviceID has " + std::to_string(payload.size()) +
        " bytes; a device sends 4 (MTx, MTi-1 to MTi-300, Xbus Master) or 8 (MTi-600 series)");
  }
  return id;
}

Result<BusConfiguration> ParseConfiguration(std::span<const std::uint8_t> payload) {
  if (payload.size() < kConfigurationHeaderBytes) {
    return Status::Corrupt("Configuration has " + std::to_string(payload.size()) +
                           " bytes, less than the " + std::to_string(kConfigurationHeaderBytes) +
                           " of its header");
  }
  const std::size_t n = ReadU16(payload.data() + 96);
  if (n > kMaxBusDevices) {
    return Status::Unsupported("Configuration lists " + std::to_string(n) +
                               " devices; the agent reads at most 10");
  }
  const std::size_t expected = kConfigurationHeaderBytes + kConfigurationDeviceBytes * n;
  if (payload.size() != expected) {
    return Status::Corrupt("Configuration has " + std::to_string(payload.size()) + " bytes; " +
                           std::to_string(n) + " devices need " + std::to_string(expected));
  }
  BusConfiguration c;
  c.master_id = ReadU32(payload.data());
  c.period = ReadU16(payload.data() + 4);
  c.skip_factor = ReadU16(payload.data() + 6);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* d =
        payload.data() + kConfigurationHeaderBytes + kConfigurationDeviceBytes * i;
    c.devices.push_back({ReadU32(d), ReadU16(d + 4), ReadU16(d + 6), ReadU32(d + 8)});
  }
  return c;
}

double LineBytesPerSecond(unsigned baud, unsigned stop_bits) {
  return static_cast<double>(baud) / (1.0 + 8.0 + stop_bits);
}

std::size_t WireBytes(std::size_t payload) { return payload + (payload < 0xFF ? 5 : 7); }

namespace {
struct BaudrateCodeEntry {
  unsigned baud;
  std::uint8_t code;
};
constexpr BaudrateCodeEntry kBaudrateCodes[] = {
    {921600, 0x80}, {460800, 0x00}, {230400, 0x01},  {115200, 0x02},  {76800, 0x03},
    {57600, 0x04},  {38400, 0x05},  {28800, 0x06},   {19200, 0x07},   {14400, 0x08},
    {9600, 0x09},   {4800, 0x0B},   {2000000, 0x0C}, {4000000, 0x0D},
};
}  // namespace

std::optional<std::uint8_t> BaudrateCode(unsigned baud) {
  for (const BaudrateCodeEntry& e : kBaudrateCodes) {
    if (e.baud == baud) return e.code;
  }
  return std::nullopt;
}

std::optional<unsigned> BaudrateFromCode(std::uint8_t code) {
  for (const BaudrateCodeEntry& e : kBaudrateCodes) {
    if (e.code == code) return e.baud;
  }
  return std::nullopt;
}

std::string DescribeError(const Message& error) {
  if (error.data.empty()) return "error without a code";
  std::string s = "error code " + Hex(error.data[0], 2);
  if (error.data.size() >= 2) s += " from bus device " + std::to_string(error.data[1]);
  return s;
}

}  // namespace emotion::agent::xbus

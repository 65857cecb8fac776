// The Xsens Xbus wire format: framing, checksums, and the payloads the agent reads (legacy MTData,
// Xbus Master BusData, MTData2, InitBusResults, DeviceID, Error). Protocol facts:
// /work/shared/protocols/xbus.md. Pure byte handling, no I/O: the serial driver (xsens_source.h)
// and the fuzz target both use it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "emotion/quat.h"
#include "emotion/status.h"

namespace emotion::agent::xbus {

inline constexpr std::uint8_t kPreamble = 0xFA;
inline constexpr std::uint8_t kMasterBid = 0xFF;
// The largest payload an Xsens device sends. Extended lengths go up to 65535 in the format, but
// nothing we configure comes close; a longer claim is garbage and we resynchronise.
inline constexpr std::size_t kMaxPayload = 2048;
inline constexpr std::size_t kMaxBusDevices = 10;

// Message ids (xbus.md, "Message ids"). An acknowledgement is the request's id + 1.
enum Mid : std::uint8_t {
  kReqDid = 0x00,
  kDeviceId = 0x01,
  kInitBus = 0x02,
  kInitBusResults = 0x03,
  kSetPeriod = 0x04,
  kBusPower = 0x08,
  kReqDataLength = 0x0A,
  kDataLength = 0x0B,
  kReqConfiguration = 0x0C,
  kConfiguration = 0x0D,
  kGoToMeasurement = 0x10,
  kGoToConfig = 0x30,
  kMtData = 0x32,  // legacy MTData; BusData on an Xbus Master
  kMtData2 = 0x36,
  kWakeUp = 0x3E,
  kWakeUpAck = 0x3F,
  kError = 0x42,
  kResetOrientation = 0xA4,
  kSetOutputConfiguration = 0xC0,
  kSetOutputMode = 0xD0,
  kSetOutputSettings = 0xD2,
};

// The name of a message id for error messages: "InitBus (0x02)".
std::string MidName(std::uint8_t mid);

struct Message {
  std::uint8_t bid = kMasterBid;
  std::uint8_t mid = 0;
  std::vector<std::uint8_t> data;
};

// A whole frame: preamble, BID, MID, LEN (extended when data exceeds 254 bytes), data, checksum.
std::vector<std::uint8_t> Encode(std::uint8_t bid, std::uint8_t mid,
                                 std::span<const std::uint8_t> data = {});

// Incremental frame reader for a byte stream that may contain garbage. Feed it whatever the port
// delivered; Next() returns complete, checksum-valid messages in order. After garbage, a bad
// checksum or an impossible length it skips to the next preamble and counts what it skipped, so a
// corrupted frame costs that frame and nothing after it. Memory is bounded by kMaxPayload.
class FrameReader {
 public:
  void Feed(std::span<const std::uint8_t> bytes);
  std::optional<Message> Next();

  std::uint64_t bad_checksums() const { return bad_checksums_; }
  std::uint64_t skipped_bytes() const { return skipped_bytes_; }
  std::uint64_t oversized() const { return oversized_; }

 private:
  void Skip(std::size_t n);
  std::vector<std::uint8_t> buffer_;
  std::size_t start_ = 0;  // first unconsumed byte in buffer_
  std::uint64_t bad_checksums_ = 0;
  std::uint64_t skipped_bytes_ = 0;
  std::uint64_t oversized_ = 0;
};

// --- Payloads -----------------------------------------------------------------------------------

// Legacy output mode / settings the agent configures: orientation only, as float32 quaternion.
inline constexpr std::uint16_t kOutputModeOrientation = 0x0004;
inline constexpr std::uint32_t kSettingsSampleCounter = 0x00000001;
inline constexpr std::uint32_t kSettingsQuaternionFloat = 0x00000000;

// How a legacy MTData block (one MT's part of BusData) is laid out, from the mode and settings
// the device acknowledged. Only what the agent reads is described; other bits are refused up
// front by LegacyLayout::From so the parser never guesses a field's size.
struct LegacyLayout {
  std::uint16_t output_mode = kOutputModeOrientation;
  std::uint32_t output_settings = kSettingsQuaternionFloat;
  // Bytes of one block; Result fails for modes with fields we do not size (raw GPS, aux, ...).
  static Result<LegacyLayout> From(std::uint16_t mode, std::uint32_t settings);
  std::size_t BlockBytes() const;
};

struct OrientationSample {
  std::optional<Quat> orientation;       // as sent, not yet checked for unit norm; absent in an
                                         // MTData2 packet configured without it
  std::optional<std::uint16_t> counter;  // sample counter / packet counter when sent
  std::optional<std::uint32_t> sample_time_fine;  // MTData2 sample time fine: 10 kHz ticks, wrapping
};

// MTData2 SampleTimeFine ticks per second.
inline constexpr double kSampleTimeFineHz = 10000.0;

// One MT's legacy MTData block (or a single MT's whole MTData payload).
Result<OrientationSample> ParseLegacyBlock(std::span<const std::uint8_t> block,
                                           const LegacyLayout& layout);

// Xbus Master BusData: [u16 master counter][block per MT in BID order].
struct BusData {
  std::uint16_t counter = 0;
  std::vector<OrientationSample> devices;  // index i = BID i + 1
};
Result<BusData> ParseBusData(std::span<const std::uint8_t> payload,
                             std::span<const LegacyLayout> layouts);

// MTData2: items [u16 id][u8 size][data]. Reads quaternion (float32, fixed 12.20, fixed 16.32 or
// double), packet counter and sample time fine; skips other items by their size. Fails when an
// item runs past the end or a known item has the wrong size.
Result<OrientationSample> ParseMtData2(std::span<const std::uint8_t> payload);

// InitBusResults: N x 4-byte device ids, N <= kMaxBusDevices.
Result<std::vector<std::uint32_t>> ParseDeviceIds(std::span<const std::uint8_t> payload);

// Device ids of Xbus Masters satisfy (id & 0x00F00000) == 0x00100000.
bool IsXbusMaster(std::uint32_t device_id);

// An Error message as text: "error 0x04 (...) from bus device 3".
std::string DescribeError(const Message& error);

// Big-endian helpers, shared with tests' encoders only through the protocol, not this header.
std::uint16_t ReadU16(const std::uint8_t* p);
std::uint32_t ReadU32(const std::uint8_t* p);
void AppendU16(std::vector<std::uint8_t>& out, std::uint16_t v);
void AppendU32(std::vector<std::uint8_t>& out, std::uint32_t v);

}  // namespace emotion::agent::xbus

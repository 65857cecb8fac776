// The Xsens Xbus wire format: framing, checksums, and the payloads the agent reads (legacy MTData,
// Xbus Master BusData, MTData2, InitBusResults, DeviceID, Configuration, Error), and what a serial
// line carries. Protocol facts:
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
  kSetBaudrate = 0x18,  // with one byte: set; without: ReqBaudrate (the reply carries the byte)
  kBaudrateAck = 0x19,
  kGoToConfig = 0x30,
  kMtData = 0x32,  // legacy MTData; BusData on an Xbus Master
  kMtData2 = 0x36,
  kWakeUp = 0x3E,
  kWakeUpAck = 0x3F,
  kReset = 0x40,
  kResetAck = 0x41,
  kError = 0x42,
  kResetOrientation = 0xA4,
  kSetOutputConfiguration = 0xC0,
  kSetOutputMode = 0xD0,
  kSetOutputSettings = 0xD2,
  kSetOutputSkipFactor = 0xD4,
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
// corrupted frame costs that frame and nothing after it. Memory is bounded by the largest payload.
class FrameReader {
 public:
  // kLine: bytes from a serial line, where a frame cut off may be noise holding back the frames
  // behind it. kFile: a log read in pieces, where the rest of a frame is always coming until
  // EndOfInput().
  enum class Input { kLine, kFile };
  // A message claiming more than `max_payload` bytes of data is garbage (kMaxPayload on a live
  // line; a log of everything a device sent may hold longer ones, up to 65535).
  explicit FrameReader(std::size_t max_payload = kMaxPayload, Input input = Input::kLine)
      : max_payload_(max_payload), input_(input) {}
  void Feed(std::span<const std::uint8_t> bytes);
  // Nothing more will be fed: what is left is read to its end, a frame cut off by it skipped.
  void EndOfInput();
  std::optional<Message> Next();

  std::uint64_t bad_checksums() const { return bad_checksums_; }
  std::uint64_t skipped_bytes() const { return skipped_bytes_; }
  std::uint64_t oversized() const { return oversized_; }

 private:
  // What the header at buffer_[at] claims; nullopt while the header itself is incomplete.
  struct Claim {
    std::size_t header = 4, length = 0, total = 0;  // total: header, data and checksum
  };
  std::optional<Claim> ClaimAt(std::size_t at) const;
  bool ChecksumOk(std::size_t at, std::size_t total) const;
  // Whether a complete, checksum-valid frame starts in buffer_[from, end).
  bool CompleteFrameWithin(std::size_t from, std::size_t end) const;
  void Skip(std::size_t n);
  std::size_t max_payload_;
  Input input_;
  bool ended_ = false;
  std::vector<std::uint8_t> buffer_;
  // sums_[k]: buffer_[0] + ... + buffer_[k - 1] mod 256, so that a frame's checksum costs the
  // same whatever length it claims (garbage claiming long frames costs no more to skip).
  std::vector<std::uint8_t> sums_ = {0};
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
  std::optional<std::uint32_t>
      sample_time_fine;  // MTData2 sample time fine: 10 kHz ticks, wrapping
  // An MTw's Awinda snapshot in MTData2 (0xC810, 46 bytes; 0xC811 a retransmission): its device
  // id and frame number, the first two of its fields (docs/capture-agent.md). Not an orientation.
  struct Snapshot {
    std::uint32_t device_id = 0;
    std::uint32_t frame = 0;
    bool retransmitted = false;
  };
  std::optional<Snapshot> snapshot;
};

// Bytes of an Awinda snapshot item.
inline constexpr std::size_t kAwindaSnapshotBytes = 46;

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
// double), packet counter, sample time fine and an Awinda snapshot's device id and frame; skips
// other items by their size. Fails when an
// item runs past the end or a known item has the wrong size.
Result<OrientationSample> ParseMtData2(std::span<const std::uint8_t> payload);

// InitBusResults: N x 4-byte device ids, N <= kMaxBusDevices.
Result<std::vector<std::uint32_t>> ParseDeviceIds(std::span<const std::uint8_t> payload);

// A DeviceID reply: 4 bytes (MTx, MTi-1 to MTi-300, Xbus Master) or 8 (the MTi-600 series).
struct DeviceId {
  std::uint64_t value = 0;
  std::size_t bytes = 4;  // 4 or 8
  // 8 hex digits for a 4-byte id, 16 for an 8-byte one: "00500A1B", "0080000012345678".
  std::string Hex() const;
};
Result<DeviceId> ParseDeviceId(std::span<const std::uint8_t> payload);

// Device ids of Xbus Masters satisfy (id & 0x00F00000) == 0x00100000. The test is defined for
// 4-byte ids only; a device with an 8-byte id is never a master.
bool IsXbusMaster(std::uint32_t device_id);
bool IsXbusMaster(const DeviceId& id);

// The Xbus Master's Configuration (0x0D): 98 bytes about the master, then 20 per MT in bus
// order, which is also the order of the blocks in BusData (xbus.md).
struct ConfiguredDevice {
  std::uint32_t device_id = 0;
  std::uint16_t data_length = 0;
  std::uint16_t output_mode = 0;
  std::uint32_t output_settings = 0;
};
struct BusConfiguration {
  std::uint32_t master_id = 0;
  std::uint16_t period = 0;
  std::uint16_t skip_factor = 0;          // output every (skip_factor + 1)-th sample; 0xFFFF: none
  std::vector<ConfiguredDevice> devices;  // index i = BID i + 1
};
inline constexpr std::size_t kConfigurationHeaderBytes = 98;
inline constexpr std::size_t kConfigurationDeviceBytes = 20;
// Fails when the payload is not 98 + 20 N bytes for the N it states at offset 96, or N > 10.
Result<BusConfiguration> ParseConfiguration(std::span<const std::uint8_t> payload);

// --- The serial line ---------------------------------------------------------------------------

// Bytes a second that 8 data bits, no parity and `stop_bits` carry at `baud` (a start bit too).
double LineBytesPerSecond(unsigned baud, unsigned stop_bits);
// Bytes on the wire of a message with `payload` bytes: preamble, BID, MID, LEN (+ 2 extended),
// data, checksum. A BusData of N quaternion MTs: 7 + 16 N.
std::size_t WireBytes(std::size_t payload);
// SetBaudrate codes (xbus.md, "Link layer"); nullopt for a rate without one.
std::optional<std::uint8_t> BaudrateCode(unsigned baud);
std::optional<unsigned> BaudrateFromCode(std::uint8_t code);

// An Error message as text: "error 0x04 (...) from bus device 3".
std::string DescribeError(const Message& error);

// Big-endian helpers, shared with tests' encoders only through the protocol, not this header.
std::uint16_t ReadU16(const std::uint8_t* p);
std::uint32_t ReadU32(const std::uint8_t* p);
void AppendU16(std::vector<std::uint8_t>& out, std::uint16_t v);
void AppendU32(std::vector<std::uint8_t>& out, std::uint32_t v);

}  // namespace emotion::agent::xbus

// A fake Xsens device on a pseudo-terminal, written from the protocol facts in
// /work/shared/protocols/xbus.md and sharing no code with the agent: its own encoder and parser.
// It plays an Xbus Master with N MTx, a single MTi speaking MTData2, or a single MTx with legacy
// MTData; answers the configuration commands; and lets the test write any bytes (streamed data,
// garbage, broken frames) to the agent's side.
//
// The link rate: a pseudo-terminal carries bytes at any speed, but the termios speed the agent
// sets on its end can be read back on the slave side. The fake talks at its own rate (115200
// unless told otherwise) and treats the line as a real one would be: a command that arrives while
// the agent's side is set to another rate is not understood (counted in garbled()), and what the
// fake sends then reaches the agent as zero bytes (the framing errors a UART reads as NUL). It
// changes its rate as Xsens devices do (xbus.md, "Link layer"): SetBaudrate is acknowledged and
// stored, and the device goes on at its old rate; Reset is acknowledged at the old rate, the
// device restarts (kRestartMs, deaf meanwhile) and sends WakeUp at the stored rate; a WakeUpAck
// within 500 ms keeps it in Config, else it goes to Measurement with its stored configuration
// (which a reset keeps). GoToMeasurement with an output that needs more bytes a second than its
// rate carries sets overflowed().
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace emotion::agent::testing {

// Test-side Xbus encoding: FA, BID, MID, LEN (0xFF + u16 when long), data, checksum.
std::vector<std::uint8_t> XbusFrame(std::uint8_t bid, std::uint8_t mid,
                                    const std::vector<std::uint8_t>& data = {});
void PutU16(std::vector<std::uint8_t>& out, std::uint16_t v);
void PutU32(std::vector<std::uint8_t>& out, std::uint32_t v);
void PutFloat(std::vector<std::uint8_t>& out, float f);

class FakeXbusDevice {
 public:
  enum class Kind { kXbusMaster, kMtiMtData2, kMtxLegacy };
  struct Command {
    std::uint8_t bid;
    std::uint8_t mid;
    std::vector<std::uint8_t> data;
    unsigned baud;  // the rate the fake talked at when the command came
  };

  // `bus_ids` are the MTs in bus order (bus ids 1..N, the Configuration's order and BusData's).
  FakeXbusDevice(Kind kind, std::vector<std::uint32_t> bus_ids = {});
  ~FakeXbusDevice();

  // The path the agent opens.
  const std::string& path() const { return slave_path_; }
  std::uint32_t device_id() const { return device_id_; }

  // --- How the device behaves; call before the agent opens it -------------------------------
  // Message ids the device will not answer (a device that stops answering).
  void Ignore(std::uint8_t mid);
  // Sends WakeUp as soon as the agent's first bytes arrive, as a device does after power-up.
  void SendWakeUpFirst() { wake_up_first_ = true; }
  // The rate the device talks at until a SetBaudrate (default 115200; a Bluetooth Xbus Master
  // talks at 921600).
  void TalkAt(unsigned baud);
  // SetBaudrate to a rate above this is refused with an Error message; 0 refuses every one.
  // Default 921600, the MT manual's highest rate.
  void AcceptBaudUpTo(unsigned baud);
  // InitBusResults lists the MTs in this order instead of the bus order (the Configuration
  // still gives the bus order).
  void ListInInitBus(std::vector<std::uint32_t> ids);
  // DeviceID answers with these 8 bytes, as an MTi-600 does.
  void UseDeviceId64(std::uint64_t id);
  // DeviceID answers with exactly these bytes (a length no device sends).
  void UseDeviceIdBytes(std::vector<std::uint8_t> bytes);
  // SetBaudrate is acknowledged but a reset leaves the rate as it was: the device wakes at its old
  // rate (one that does not take the rate it acknowledged).
  void AcknowledgeBaudWithoutChange() { keep_baud_ = true; }
  // How long a reset takes before the WakeUp, and how long the device waits for WakeUpAck.
  static constexpr int kRestartMs = 40;
  static constexpr int kWakeUpAckMs = 500;
  // Every reply carries bus id `bid` whatever the command was addressed to.
  void AnswerFromBid(std::uint8_t bid);
  // The device is streaming when the agent opens it (left so by an earlier run), and an Error it
  // sent while streaming is still on its way when it acknowledges GoToConfig.
  void StreamingWithErrorInFlight();

  // Bytes to the agent, exactly as given.
  void Write(const std::vector<std::uint8_t>& bytes);
  // Convenience frames for streaming: BusData with one float quaternion (w, x, y, z) per MT;
  // MTData2 with packet counter, sample time fine and quaternion; legacy MTData with counter.
  static std::vector<std::uint8_t> BusData(std::uint16_t counter,
                                           const std::vector<std::array<float, 4>>& quats);
  static std::vector<std::uint8_t> MtData2(std::uint16_t counter, std::uint32_t time_fine,
                                           const std::array<float, 4>& q);
  static std::vector<std::uint8_t> LegacyMtData(std::uint16_t counter,
                                                const std::array<float, 4>& q);
  // The payloads themselves: MTData2's items as above, for a message of any bus id (an MTw's);
  // the Configuration of a device `id` with `period`, skip factor `skip` and these MTs (each
  // with orientation output and its settings) as xbus.md lays it out.
  // An MTw's Awinda snapshot item (0xC810, or 0xC811 retransmitted: the device id, the frame,
  // 38 bytes left zero) and the 1-byte 0xE040 item MTw send with it, as an MTData2 payload.
  static std::vector<std::uint8_t> AwindaSnapshotPayload(std::uint32_t device, std::uint32_t frame,
                                                         bool retransmitted);
  static std::vector<std::uint8_t> MtData2Payload(std::uint16_t counter, std::uint32_t time_fine,
                                                  const std::array<float, 4>& q);
  static std::vector<std::uint8_t> Configuration(std::uint32_t id, std::uint16_t period,
                                                 std::uint16_t skip,
                                                 const std::vector<std::uint32_t>& ids,
                                                 const std::vector<std::uint32_t>& settings);

  // The device's own sample count, as a real device keeps it: set back to `first` at every
  // GoToMeasurement (a device configured again counts afresh) and advanced by SendSample. Its
  // counters are cut from it as the device's are: the u16 sample / packet counter wraps at 65536,
  // the u32 SampleTimeFine (100 ticks of 10 kHz a sample: 100 Hz) at 2^32.
  void CountFrom(std::uint64_t first);
  // Sends the next sample in the device's own format, stamped with its count, at its own rate:
  // BusData with one quaternion per MT, or (single devices) MTData2 / legacy MTData with the first
  // quaternion. A legacy MT sends only every (skip factor + 1)-th sample, and nothing with the
  // skip factor 0xFFFF it starts with (a stored value that leaves output to polling). Returns the
  // count it used.
  std::uint64_t SendSample(const std::vector<std::array<float, 4>>& quats);

  // Pulls the plug: the device stops and both ends of the pseudo-terminal close, so the agent's
  // reads fail as they do when a USB-serial adapter goes away. Safe to call twice.
  void Unplug();

  std::vector<Command> commands();
  bool in_measurement() const { return measuring_; }
  // Resets done, and WakeUps answered in time (the device stayed in Config).
  int resets() const { return resets_; }
  int wake_ups_acknowledged() const { return wake_ups_acknowledged_; }
  unsigned baud() const { return baud_; }
  // The termios speed the agent's side is set to now, and its stop bits.
  unsigned agent_baud() const;
  unsigned agent_stop_bits() const;
  // Commands that came while the agent's side was at another rate than the device's.
  std::size_t garbled() const { return garbled_; }
  // GoToMeasurement came with an output the link cannot carry at the device's rate.
  bool overflowed() const { return overflowed_; }
  // Bytes a second the configured output needs on the wire.
  double output_bytes_per_s();

 private:
  void Serve();
  // The reset's timers: the WakeUp when the restart is done, Measurement when no WakeUpAck came.
  void Restart();
  void Answer(const Command& c);
  // Sends at the device's rate: zero bytes when the agent's side is set to another.
  void Emit(const std::vector<std::uint8_t>& bytes);
  std::uint8_t ReplyBid(const Command& c) const;
  std::vector<std::uint8_t> ConfigurationPayload();

  Kind kind_;
  std::vector<std::uint32_t> bus_ids_;
  std::vector<std::uint32_t> init_bus_order_;
  std::uint32_t device_id_;
  std::optional<std::uint64_t> device_id64_;
  std::optional<std::vector<std::uint8_t>> device_id_bytes_;
  std::optional<std::uint8_t> reply_bid_;
  int master_fd_ = -1;
  int slave_fd_ = -1;
  std::string slave_path_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> measuring_{false};
  std::atomic<bool> wake_up_first_{false};
  std::atomic<bool> error_in_flight_{false};
  std::atomic<bool> keep_baud_{false};
  std::atomic<unsigned> baud_{115200};
  std::atomic<unsigned> max_baud_{921600};
  std::atomic<std::size_t> garbled_{0};
  std::atomic<int> resets_{0};
  std::atomic<int> wake_ups_acknowledged_{0};
  // Serve's thread alone: the rate SetBaudrate stored (0: none), and a reset under way.
  unsigned stored_baud_ = 0;
  std::optional<std::chrono::steady_clock::time_point> restart_done_;  // WakeUp due then
  std::optional<std::chrono::steady_clock::time_point> wake_ack_by_;   // WakeUpAck awaited
  std::atomic<bool> overflowed_{false};
  std::mutex mu_;  // guards what follows, and what the agent configured
  std::set<std::uint8_t> ignored_;
  std::vector<Command> commands_;
  std::uint64_t count_from_ = 0;
  std::uint64_t count_ = 0;
  std::uint16_t period_ = 1152;
  std::uint16_t skip_factor_ = 0;
  std::vector<std::uint32_t> settings_;  // per bus id (index 0: bus id 1), or [0] for a single MT
  std::mutex write_mu_;
  std::thread thread_;
};

}  // namespace emotion::agent::testing

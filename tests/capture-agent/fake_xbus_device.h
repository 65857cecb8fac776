// A fake Xsens device on a pseudo-terminal, written from the protocol facts in
// /work/shared/protocols/xbus.md and sharing no code with the agent: its own encoder and parser.
// It plays an Xbus Master with N MTx, a single MTi speaking MTData2, or a single MTx with legacy
// MTData; answers the configuration commands; and lets the test write any bytes (streamed data,
// garbage, broken frames) to the agent's side.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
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
  };

  FakeXbusDevice(Kind kind, std::vector<std::uint32_t> bus_ids = {});
  ~FakeXbusDevice();

  // The path the agent opens.
  const std::string& path() const { return slave_path_; }
  std::uint32_t device_id() const { return device_id_; }

  // Message ids the device will not answer (a device that stops answering).
  void Ignore(std::uint8_t mid);
  // Sends WakeUp as soon as the agent's first bytes arrive, as a device does after power-up.
  void SendWakeUpFirst() { wake_up_first_ = true; }

  // Bytes to the agent, exactly as given.
  void Write(const std::vector<std::uint8_t>& bytes);
  // Convenience frames for streaming: BusData with one float quaternion (w, x, y, z) per MT;
  // MTData2 with packet counter, sample time fine and quaternion; legacy MTData with counter.
  static std::vector<std::uint8_t> BusData(std::uint16_t counter,
                                           const std::vector<std::array<float, 4>>& quats);
  static std::vector<std::uint8_t> MtData2(std::uint16_t counter, std::uint32_t time_fine,
                                           const std::array<float, 4>& q);
  static std::vector<std::uint8_t> LegacyMtData(std::uint16_t counter, const std::array<float, 4>& q);

  // The device's own sample count, as a real device keeps it: set back to `first` at every
  // GoToMeasurement (a device configured again counts afresh) and advanced by SendSample. Its
  // counters are cut from it as the device's are: the u16 sample / packet counter wraps at 65536,
  // the u32 SampleTimeFine (100 ticks of 10 kHz a sample: 100 Hz) at 2^32.
  void CountFrom(std::uint64_t first);
  // Sends the next sample in the device's own format, stamped with its count: BusData with one
  // quaternion per MT, or (single devices) MTData2 / legacy MTData with the first quaternion.
  // Returns the count it used.
  std::uint64_t SendSample(const std::vector<std::array<float, 4>>& quats);

  // Pulls the plug: the device stops and both ends of the pseudo-terminal close, so the agent's
  // reads fail as they do when a USB-serial adapter goes away. Safe to call twice.
  void Unplug();

  std::vector<Command> commands();
  bool in_measurement() const { return measuring_; }

 private:
  void Serve();
  void Answer(const Command& c);

  Kind kind_;
  std::vector<std::uint32_t> bus_ids_;
  std::uint32_t device_id_;
  int master_fd_ = -1;
  int slave_fd_ = -1;
  std::string slave_path_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> measuring_{false};
  std::atomic<bool> wake_up_first_{false};
  std::mutex mu_;
  std::set<std::uint8_t> ignored_;
  std::vector<Command> commands_;
  std::uint64_t count_from_ = 0;
  std::uint64_t count_ = 0;
  std::mutex write_mu_;
  std::thread thread_;
};

}  // namespace emotion::agent::testing

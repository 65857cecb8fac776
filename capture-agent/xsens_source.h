// Xsens hardware over a serial port (USB-serial, Bluetooth rfcomm): an Xbus Master with up to ten
// MTx, a single MTx/MTi with legacy MTData, or an MTi with MTData2. Start() configures the device
// (docs/capture-agent.md, "Xsens") and fails naming the step that got no answer; then a thread reads
// orientations until Stop(). When the port fails while streaming (the device unplugged, a read
// error, end of file) the source says so, keeps retrying the same path with backoff and, once it
// opens, configures the device again and goes on delivering.
#pragma once

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "source.h"

namespace emotion::agent {

struct XsensOptions {
  std::string path;              // /dev/ttyUSB0
  unsigned baud = 115200;
  unsigned stop_bits = 2;        // Xsens' host code uses 2 for MTx and Xbus Master; 2 is also read fine by 1-stop-bit devices
  int step_timeout_ms = 1000;    // per configuration step
  int retries = 3;               // attempts per configuration step
  bool bus_power = false;        // send BusPower(1) before InitBus (polarity uncertain, xbus.md)
  enum class Mode { kAuto, kMtData2, kLegacy } mode = Mode::kAuto;  // for a single device
  std::uint16_t period = 1152;   // 1/115200 s units: 100 Hz
  // A port that fails while streaming (unplugged) is reopened after this, doubling to the max.
  int reopen_min_ms = 500;
  int reopen_max_ms = 5000;
};

// Parses "/dev/ttyUSB0?baud=115200&stopbits=1&timeout_ms=500&retries=2&buspower=1&mode=legacy"
// (also period, reopen_ms, reopen_max_ms).
Result<XsensOptions> ParseXsensOptions(const std::string& spec);

class XsensSource final : public Source {
 public:
  explicit XsensSource(XsensOptions options);
  ~XsensSource() override;

  std::string Describe() const override;
  Status Start(SampleSink& sink) override;
  void Stop() override;
  // Sends ResetOrientation(heading) to every MT (to the device itself when single).
  Status ResetDeviceHeading() override;
  std::string Trouble() const override;

  // After Start: what was found. "Xbus Master 00100ABC with 10 MTx", "MTi 0360123F (MTData2)".
  std::string device_summary() const;

  struct Port;  // Boost.Asio state, kept out of this header

 private:
  void ReadLoop();
  // After the port failed with `why`: reopens and reconfigures until it works or Stop().
  void Reopen(const std::string& why);
  void SetTrouble(std::string text);

  XsensOptions options_;
  std::unique_ptr<Port> port_;
  std::thread reader_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;  // guards trouble_; with stop_cv_, the wait between reopen attempts
  std::condition_variable stop_cv_;
  std::string trouble_;
};

}  // namespace emotion::agent

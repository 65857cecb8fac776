// Xsens hardware over a serial port (USB-serial, Bluetooth rfcomm): an Xbus Master with up to ten
// MTx, a single MTx/MTi with legacy MTData, or an MTi with MTData2. Start() configures the device
// (docs/capture-agent.md, "Xsens") and fails naming the step that got no answer; then a thread
// reads orientations until Stop(). When the port fails while streaming (the device unplugged, a
// read error, end of file) the source says so, keeps retrying the same path with backoff and, once
// it opens, configures the device again and goes on delivering.
//
// The link rate: configuration works out how many bytes a second the configured output needs and
// never streams more than the line carries. When the device's rate is too low it changes it with
// SetBaudrate and confirms it at the new rate before going to measurement; when the device refuses
// every rate that would do, Start fails naming the numbers and a period that fits.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "capture-agent/sources/source.h"
#include "emotion/mutex.h"

namespace emotion::agent {

struct XsensOptions {
  std::string path;  // /dev/ttyUSB0
  // The rate the device is expected at; 0: 921600 on a Bluetooth port (rfcommN: the wireless
  // Xbus Master's rate), 115200 otherwise. A device that does not answer there is looked for at
  // 921600, 460800, 230400 and 115200 (an earlier run may have changed its rate).
  unsigned baud = 0;
  // Whether the agent may change the device's rate (SetBaudrate) when the output needs more than
  // the line carries. Never over Bluetooth, where the host's rate setting means nothing.
  bool negotiate = true;
  unsigned stop_bits = 2;  // Xsens' host code uses 2 for MTx and Xbus Master; 2 is also read fine
                           // by 1-stop-bit devices
  int step_timeout_ms = 1000;  // per configuration step
  int retries = 3;             // attempts per configuration step
  // After the Reset that makes a new rate take effect: how long the device may take to restart
  // and send WakeUp at that rate (xbus.md, "Link layer").
  int wake_ms = 2000;
  bool bus_power = false;  // send BusPower(1) before InitBus (polarity uncertain, xbus.md)
  enum class Mode { kAuto, kMtData2, kLegacy } mode = Mode::kAuto;  // for a single device
  std::uint16_t period = 1152;                                      // 1/115200 s units: 100 Hz
  // A port that fails while streaming (unplugged) is reopened after this, doubling to the max.
  int reopen_min_ms = 500;
  int reopen_max_ms = 5000;
};

// Parses "/dev/ttyUSB0?baud=115200&stopbits=1&timeout_ms=500&retries=2&buspower=1&mode=legacy"
// (also negotiate, period, wake_ms, reopen_ms, reopen_max_ms).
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

  // After Start: what was found. "Xbus Master 00100ABC with 10 MTx at 921600 baud",
  // "MTi 0360123F (MTData2) at 115200 baud".
  std::string device_summary() const;

  // After Start: each sensor the device has, for `emotion-agent devices`.
  struct Sensor {
    std::string id;  // as the device gave it: 8 hex digits (4-byte id) or 16 (8-byte id)
    std::size_t id_bytes = 4;
    std::string key;       // "xsens:<id>"
    std::string position;  // "xsens:busN" on an Xbus Master, else ""
  };
  std::vector<Sensor> sensors() const;
  // The rate the port talks at after Start (the negotiated one).
  unsigned link_baud() const;

  struct Port;  // Boost.Asio state, kept out of this header

 private:
  void ReadLoop();
  // After the port failed with `why`: reopens and reconfigures until it works or Stop().
  void Reopen(const std::string& why);
  void SetTrouble(std::string text);
  // The rate the port is opened at: the options', or the default for its kind of port.
  unsigned StartBaud() const;

  XsensOptions options_;
  std::unique_ptr<Port> port_;
  std::thread reader_;
  std::atomic<bool> stop_{false};
  mutable Mutex mu_;  // with stop_cv_, also the wait between reopen attempts
  CondVar stop_cv_;
  std::string trouble_ ABSL_GUARDED_BY(mu_);
};

}  // namespace emotion::agent

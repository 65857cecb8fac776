// The one interface every sensor source implements (Xsens serial, SlimeVR UDP, the simulated
// player, replay). The rest of the agent sees only this: sensors identified by a key string,
// orientations already checked unit, and counters for what was dropped and why.
#pragma once

#include <chrono>
#include <cstdint>
#include <limits>
#include <span>
#include <string>

#include "emotion/quat.h"
#include "emotion/status.h"

namespace emotion::agent {

using SteadyTime = std::chrono::steady_clock::time_point;

// SensorSample::source_time_s of a source without a clock of its own.
inline constexpr double kNoSourceTime = std::numeric_limits<double>::quiet_NaN();

// One orientation reading of one sensor.
struct SensorSample {
  // Stable per sensor, used by the mapping config: "xsens:00500A1B" (device id, hex),
  // "slimevr:aa:bb:cc:dd:ee:ff/0" (MAC and sensor id), "sim:forearm_l", "replay:pelvis",
  // "mtb:pelvis" (an .mtb log played with its map).
  std::string sensor;
  // A second key by where the sensor is, when the source knows it: "xsens:bus3" (Xbus position).
  std::string position;
  Quat orientation = Identity();  // sensor -> the sensor's world (Z up), unit
  SteadyTime arrival{};           // when the bytes carrying it were read
  // When the sensor took the reading, in seconds on the source's own clock: the simulated time,
  // the replayed take's frame time, an Xsens sample counter times its sample period. The origin
  // is the source's; the frame's time in the take keeps this clock's spacing exactly. Within one
  // `clock_epoch` it never decreases (a decrease, or a jump far beyond the wall time that passed,
  // is taken as the clock restarting). kNoSourceTime (NaN) when the source has no clock shared
  // by its sensors (SlimeVR): the frame is timed by `arrival`. Every sample of one OnSamples call
  // with complete = true has the same source time.
  double source_time_s = kNoSourceTime;
  // Changes whenever the source's clock starts again from a new origin (an Xsens device reopened
  // or restarted and counting afresh); the agent then continues the take from where it was.
  std::uint32_t clock_epoch = 0;
};

// Battery and radio of a sensor, for the status line; sent whenever a source learns them.
struct SensorHealth {
  std::string sensor;
  float battery = -1;  // 0..1, negative when unknown
  int signal_dbm = 0;  // 0 when unknown
  // The link to a sensor the source pings (SlimeVR): the median round trip of the recent pings
  // that were answered, in ms (0 when unknown: not pinged, or none answered yet), and the share
  // of the recent pings that were not (0..1; 0 also when not pinged).
  float latency_ms = 0;
  float packet_loss = 0;
};

// What a source tells the agent. Called from the source's own thread; implementations lock.
class SampleSink {
 public:
  virtual ~SampleSink() = default;
  // One set of readings that arrived together: a BusData with every MT, one SlimeVR rotation
  // packet, one simulated frame. `complete` says the set holds every sensor the source has, so a
  // frame can be made at once without waiting for others.
  virtual void OnSamples(std::span<const SensorSample> samples, bool complete) = 0;
  // A reading that was refused (bad checksum, NaN, non-unit, out of order); `sensor` may be the
  // source itself ("xsens:/dev/ttyUSB0") when the bytes could not be attributed.
  virtual void OnDropped(const std::string& sensor, const std::string& why) = 0;
  virtual void OnHealth(const SensorHealth& health) = 0;
  // Something the person running the agent must know: a sensor timed out, the device reported an
  // error, the source stopped. Not for every dropped sample.
  virtual void OnNotice(const std::string& text) = 0;
};

// What the server says about the routine, for sources that act it out (the simulated player).
struct CoachEvent {
  enum class Kind { kMilestoneReached, kMilestoneCompleted, kFinished, kCalibrationCountdown };
  Kind kind = Kind::kMilestoneReached;
  std::uint32_t milestone = 0;
  double countdown_s = 0;  // kCalibrationCountdown: the player should stand in the origin pose
};

class Source {
 public:
  virtual ~Source() = default;
  // "xsens:/dev/ttyUSB0", "slimevr:6969", ...
  virtual std::string Describe() const = 0;
  // Configures the hardware and starts delivering to `sink` from a thread of the source's own.
  // Fails when the device cannot be opened or configured; the message names the step.
  virtual Status Start(SampleSink& sink) = 0;
  // Stops delivering; after it returns the sink is not called again. Safe to call twice.
  virtual void Stop() = 0;
  // The server's coaching events; sources that are real sensors ignore them.
  virtual void OnCoachEvent(const CoachEvent&) {}
  // What is wrong with the source as a whole right now, for the status line ("device lost,
  // reopening", "tracker aa:bb:cc:dd:ee:ff lost"); empty when all is well. Any thread.
  virtual std::string Trouble() const { return {}; }
  // Source seconds per wall second (`--speed` for the simulated player and replay). The agent
  // uses it to tell a source clock that jumped from one that merely runs fast.
  virtual double clock_speed() const { return 1.0; }
  // Asks the hardware itself to reset its heading (Xsens ResetOrientation). Sources without such
  // a command return Unsupported; the agent's own heading reset works for every source.
  virtual Status ResetDeviceHeading() {
    return Status::Unsupported(Describe() + " has no device heading reset");
  }
};

}  // namespace emotion::agent

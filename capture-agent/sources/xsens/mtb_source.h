// MT Manager's .mtb log played back as if its MTs were on the line (docs/capture-agent.md, "MT
// Manager's .mtb logs"): each packet counter's orientations delivered together, at the log's own
// rate or `speed` times faster, the source time the counter over the rate. Sensor keys are the
// live Xsens source's ("xsens:00B42279", position "xsens:bus3"), so the agent's map and its
// bus-order default read them as they read the hardware; with `map=FILE` (MT Manager's map: lines
// 'DEVICE_ID segment' or OpenSim's myIMUMappings.xml), they are "mtb:<segment>" instead and a
// device the map does not place is left out. Awinda snapshots in the log are said, not played.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "capture-agent/sources/paced_thread.h"
#include "capture-agent/sources/source.h"
#include "capture-agent/sources/xsens/mtb.h"

namespace emotion::agent {

struct MtbOptions {
  std::string path;
  std::string map_path;  // empty: the live source's keys
  double speed = 1;      // 0.1 to 100
};

// "walk.mtb", "walk.mtb,map=myIMUMappings.xml,speed=2"; `speed` is the agent's --speed, which
// speed= overrides.
Result<MtbOptions> ParseMtbOptions(const std::string& spec, double speed);

class MtbSource final : public Source {
 public:
  // Reads and checks the whole log (and the map) up front; fails naming the file.
  static Result<std::unique_ptr<MtbSource>> Open(const MtbOptions& options);
  ~MtbSource() override;

  std::string Describe() const override { return "mtb:" + options_.path; }
  Status Start(SampleSink& sink) override;
  void Stop() override;
  double clock_speed() const override { return options_.speed; }

  // One packet counter's orientations, each with its device's place in keys_.
  struct Step {
    double time_s = 0;  // the counter over the rate, from the log's first
    std::vector<std::pair<std::uint32_t, Quat>> orientations;
  };

 private:
  MtbSource(MtbOptions options, std::vector<SensorSample> keys, std::vector<Step> steps,
            std::string notice);
  MtbOptions options_;
  std::vector<SensorSample> keys_;  // per device played: its sensor and position keys
  std::vector<Step> steps_;
  std::string notice_;  // said when playing starts: devices left out, snapshots
  PacedThread player_;
};

}  // namespace emotion::agent

// Sensor time: a device counter unwrapped into seconds, the mapping of a source's clock onto the
// take (restarts, jumps, sources without a clock, continuing a take), and the simulated player and
// replay through a real Agent: frames timed by the source's clock, not by when they arrived.
#include "capture-agent/sources/sensor_time.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include "capture-agent/agent.h"
#include "capture-agent/sources/replay/replay_source.h"
#include "capture-agent/sources/sim/sim_source.h"
#include "emotion/take_file.h"
#include "temp_dir.h"
#include "wait_until.h"

namespace emotion::agent {
namespace {

using std::chrono::milliseconds;
using testing::WaitUntil;

const SteadyTime kT0 = std::chrono::steady_clock::now();
SteadyTime At(double s) {
  return kT0 + std::chrono::duration_cast<SteadyTime::duration>(std::chrono::duration<double>(s));
}

TEST_CASE(
    "CounterClock: a u16 counter unwrapped across its wrap and across a silence longer than a wrap",
    "[time]") {
  CounterClock clock(65536, 0.01);
  CHECK(clock.Read(65534, At(0)) == 0);
  CHECK(clock.Read(65535, At(0)) == Approx(0.01));  // several samples in one read
  CHECK(clock.Read(0, At(0.02)) == Approx(0.02));
  CHECK(clock.Read(3, At(0.05)) == Approx(0.05));  // two lost
  // 1000 s of silence, more than a whole wrap (655.36 s): the wall clock says how many wraps.
  CHECK(clock.Read((65534 + 100005) % 65536, At(1000.05)) == Approx(1000.05));
  // A little behind the last reading: the counter went back, it did not wrap.
  CHECK(clock.Read((65534 + 100000) % 65536, At(1000.06)) == Approx(1000.0));
  clock.Reset();
  CHECK(clock.Read(12345, At(1001)) == 0);
}

TEST_CASE("CounterClock: SampleTimeFine's u32 of 10 kHz ticks", "[time]") {
  CounterClock clock(std::uint64_t{1} << 32, 1e-4);
  CHECK(clock.Read(4294967000u, At(0)) == 0);
  CHECK(clock.Read(4294967200u, At(0.02)) == Approx(0.02));
  CHECK(clock.Read(104u, At(0.04)) == Approx(0.04));  // wrapped
}

TEST_CASE("TakeClock: a source clock keeps its spacing, from 0 or after what the take holds",
          "[time]") {
  TakeClock fresh(0.01, 1.0);
  fresh.Start(At(0));
  // A source clock with its own origin, delivered in bursts: the arrival does not matter.
  CHECK(fresh.Map(500.0, 1, At(0.3)) == 0);
  CHECK(fresh.Map(500.01, 1, At(0.3)) == Approx(0.01));
  CHECK(fresh.Map(500.05, 1, At(0.31)) == Approx(0.05));

  TakeClock resumed(0.01, 1.0);
  resumed.Continue(12.5);  // the spool ends there
  resumed.Start(At(0));
  CHECK(resumed.Map(3.0, 0, At(0.2)) == Approx(12.51));
  CHECK(resumed.Map(3.02, 0, At(0.22)) == Approx(12.53));
  // The server holds frames up to 20 s: the clock moves up after them and keeps its spacing.
  resumed.Continue(20.0);
  CHECK(resumed.Map(3.03, 0, At(0.23)) == Approx(20.01));
  CHECK(resumed.Map(3.04, 0, At(0.24)) == Approx(20.02));
  // Something earlier than the take's last time does not move it back.
  resumed.Continue(15.0);
  CHECK(resumed.Map(3.05, 0, At(0.25)) == Approx(20.03));
}

TEST_CASE("TakeClock: a restarted clock continues the take by the pause the wall clock saw",
          "[time]") {
  TakeClock clock(0.01, 1.0);
  clock.Start(At(0));
  REQUIRE(clock.Map(300.00, 1, At(1.00)) == 0);
  REQUIRE(clock.Map(300.10, 1, At(1.10)) == Approx(0.10));
  SECTION("a new epoch, even with the clock a little ahead") {
    CHECK(clock.Map(300.20, 2, At(3.10)) == Approx(2.10));
    CHECK(clock.Map(300.21, 2, At(3.11)) == Approx(2.11));
  }
  SECTION("the clock going back in the same epoch") {
    CHECK(clock.Map(0.0, 1, At(1.60)) == Approx(0.60));
    CHECK(clock.Map(0.01, 1, At(1.61)) == Approx(0.61));
  }
  SECTION("the clock jumping far beyond the wall time") {
    CHECK(clock.Map(900.0, 1, At(1.20)) == Approx(0.20));
    CHECK(clock.Map(900.01, 1, At(1.21)) == Approx(0.21));
  }
  SECTION("a gap the wall clock saw too is kept") {
    CHECK(clock.Map(305.10, 1, At(6.10)) == Approx(5.10));
  }
  SECTION("back to the same time: at least one period on") {
    CHECK(clock.Map(300.10, 2, At(1.10)) == Approx(0.11));
  }
}

TEST_CASE(
    "TakeClock: a fast source (speed 8) is not a jump, and its restart gap is in source seconds",
    "[time]") {
  TakeClock clock(0.01, 8.0);
  clock.Start(At(0));
  double t = 0;
  for (int k = 0; k < 400; ++k) t = clock.Map(k * 0.01, 0, At(k * 0.01 / 8));
  CHECK(t == Approx(3.99));
  // A second ahead in a quarter of a wall second is still the same clock at speed 8.
  CHECK(clock.Map(5.0, 0, At(4.99 / 8 + 0.125)) == Approx(5.0));
  // Started again from 0 after half a wall second: four source seconds later.
  CHECK(clock.Map(0.0, 0, At(4.99 / 8 + 0.625)) == Approx(9.0));
}

TEST_CASE("TakeClock: without a source clock, the arrival time since the start, as before",
          "[time]") {
  TakeClock clock(0.01, 1.0);
  clock.Continue(7.0);
  clock.Start(At(0));
  CHECK(clock.Map(kNoSourceTime, 0, At(0.5)) == Approx(7.51));
  CHECK(clock.Map(kNoSourceTime, 0, At(0.5)) == Approx(7.51));  // never back, may repeat
  CHECK(clock.Map(kNoSourceTime, 0, At(2.0)) == Approx(9.01));
  // A source clock appearing, and going away again, continue from the last frame.
  CHECK(clock.Map(100.0, 0, At(2.5)) == Approx(9.51));
  CHECK(clock.Map(100.01, 0, At(2.51)) == Approx(9.52));
  CHECK(clock.Map(std::numeric_limits<double>::infinity(), 0, At(2.61)) == Approx(9.62));
  CHECK(clock.Map(kNoSourceTime, 0, At(2.71)) == Approx(9.72));
}

TEST_CASE("TakeClock: times are finite and never decrease, whatever the source says", "[time]") {
  TakeClock clock(0.01, 1.0);
  clock.Start(At(0));
  double last = 0;
  const double odd[] = {1.0, -1e300, 1e300,        -1e300, 0.0,    1e-300,
                        3.0, 2.0,    std::nan(""), 1e308,  -1e308, 5.0};
  for (std::size_t k = 0; k < std::size(odd); ++k) {
    const double t = clock.Map(odd[k], 0, At(0.01 * static_cast<double>(k)));
    INFO("source time " << odd[k]);
    CHECK(std::isfinite(t));
    CHECK(t >= last);
    CHECK(t < 1.0);
    last = t;
  }
}

std::vector<double> SpoolTimes(const std::string& path) {
  Result<Take> take = ReadTakeFile(path);
  REQUIRE(take.ok());
  std::vector<double> times;
  for (const Frame& f : take->frames) times.push_back(f.time_s);
  return times;
}

std::unique_ptr<Agent> RecordingAgent(const std::string& spool, std::unique_ptr<Source> source) {
  AgentOptions options;
  options.spool_path = spool;
  auto agent = Agent::Create(std::move(options), std::move(source), SensorMap{});
  REQUIRE(agent.ok());
  return std::move(*agent);
}

TEST_CASE(
    "Sim at speed 8 through the agent: 100 frames per sensor second, 8 times faster in wall time",
    "[time][sim][agent]") {
  emotion::testing::TempDir dir;
  Result<SimOptions> options = ParseSimOptions("speed=8");
  REQUIRE(options.ok());
  auto sim = SimSource::Create(*options);
  REQUIRE(sim.ok());
  auto agent = RecordingAgent(dir.file("spool.take"), std::move(*sim));
  constexpr std::uint64_t kFrames = 400;  // 4 sensor seconds, half a second of wall time
  const auto started = std::chrono::steady_clock::now();
  REQUIRE(agent->Start().ok());
  REQUIRE(WaitUntil([&] { return agent->frames_recorded() >= kFrames; }));
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  agent->Stop();

  const std::vector<double> times = SpoolTimes(dir.file("spool.take"));
  REQUIRE(times.size() >= kFrames);
  for (std::size_t k = 0; k < times.size(); ++k) {
    INFO("frame " << k);
    CHECK(times[k] == Approx(static_cast<double>(k) * 0.01).margin(1e-9));
  }
  // The sim paces itself at 8 sensor seconds per wall second; well under real time even on a
  // busy machine.
  CHECK(wall >= 0.9 * (kFrames - 1) * 0.01 / 8);
  CHECK(wall < 0.5 * (kFrames - 1) * 0.01);
}

Take PausedTake() {
  Take take;
  take.info.routine = "sun-salutation";
  take.info.player = "test";
  take.info.recorded_at = "2026-12-13T10:00:00Z";
  take.info.source = "test";
  for (int k = 0; k < 40; ++k) {
    Frame f;
    // 100 Hz, with a pause of 0.3 s after frame 19.
    f.time_s = k * 0.01 + (k >= 20 ? 0.3 : 0.0);
    f.pose[Index(Segment::kForearmL)] = RotZDeg(k);
    take.frames.push_back(f);
  }
  return take;
}

TEST_CASE(
    "Replay through the agent: frame times are the take's, continued after what the spool holds",
    "[time][replay][agent]") {
  emotion::testing::TempDir dir;
  const Take take = PausedTake();
  REQUIRE(WriteTakeFile(dir.file("expert.take"), take).ok());
  const std::string spool = dir.file("spool.take");
  for (int run = 0; run < 2; ++run) {
    auto replay = ReplaySource::Open(dir.file("expert.take"), 10.0);
    REQUIRE(replay.ok());
    auto agent = RecordingAgent(spool, std::move(*replay));
    REQUIRE(agent->Start().ok());
    REQUIRE(WaitUntil([&] { return agent->frames_recorded() == take.frames.size(); }));
    agent->Stop();
  }
  const std::vector<double> times = SpoolTimes(spool);
  REQUIRE(times.size() == 2 * take.frames.size());
  const double second_run = take.frames.back().time_s + 0.01;  // one frame after the first run
  for (std::size_t k = 0; k < take.frames.size(); ++k) {
    INFO("frame " << k);
    CHECK(times[k] == take.frames[k].time_s);
    CHECK(times[take.frames.size() + k] == Approx(second_run + take.frames[k].time_s).margin(1e-9));
  }
}

}  // namespace
}  // namespace emotion::agent

// Milestone holds as drift references, end to end (issue 12): the simulated player's sensors
// drift apart, the real server measures the drift at every passed hold and tells the agent, and
// the agent's frames come out corrected.
#include <algorithm>
#include <catch2/catch.hpp>

#include "capture-agent/sources/sim/sim_source.h"
#include "emotion/v1/history.grpc.pb.h"
#include "fresh_server.h"
#include "server_fixture.h"

namespace emotion::agent {
namespace {

namespace v1 = emotion::v1;
using namespace testing;

TEST_CASE("Agent: the server's drift corrections from held milestones undo the sensors' drift",
          "[agent][server]") {
  FreshServer fresh;
  const Player player = MakePlayerWithSession(fresh.address());
  SimOptions sim;
  sim.sensor_drift_deg_per_min =
      5;  // apart: each sensor 5 degrees a minute, give or take, either way
  sim.noise_deg = 0.2;
  // Sensor time from the simulator: the routine's 80 s in 8. (A correction reaches the agent a
  // round trip after its hold, here a second or two of simulated time, still long before the next
  // one.)
  sim.speed = 10;
  sim.reaction_s = 0.2;
  auto source = SimSource::Create(sim);
  REQUIRE(source.ok());
  const std::array<double, kSegmentCount> rates = (*source)->sensor_drift_deg_per_min();
  std::mutex mu;
  std::vector<std::string> notices;
  AgentOptions o;
  o.spool_path = fresh.dir.file("spool.take");
  o.upload = FastUploadOptions(fresh.address(), player.token);
  o.notice = [&](const std::string& text) {
    std::lock_guard lock(mu);
    notices.push_back(text);
  };
  auto agent = Agent::Create(std::move(o), std::move(*source), SensorMap{});
  REQUIRE(agent.ok());
  REQUIRE((*agent)->Start().ok());
  REQUIRE(Eventually([&] { return SessionFinished(fresh.address(), player); },
                     std::chrono::seconds(60)));
  (*agent)->Stop();

  // One correction per passed hold, less any too small to send.
  CHECK((*agent)->drift_corrections() >= 8);
  const std::vector<v1::TakeFrame> stored = StoredTake(fresh.address(), player);
  // The last correction came from the last hold, which ended on the frame marked 12.
  const auto last_hold = std::find_if(stored.begin(), stored.end(),
                                      [](const v1::TakeFrame& f) { return f.milestone() == 12; });
  REQUIRE(last_hold != stored.end());
  const double end_s = last_hold->frame().sensor_time_s();
  // Each segment's correction is its sensor's drift until the last hold, less a turn common to
  // all (the body's own heading, which the coach need not know): what is left is the same for
  // every segment.
  const Pose drift = (*agent)->drift();
  std::vector<double> left;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    left.push_back(TwistHeadingDeg(drift[s]) + rates[s] * end_s / 60.0);
    UNSCOPED_INFO(s << ": rate " << rates[s] << " turn " << TwistHeadingDeg(drift[s]) << " left "
                    << left.back());
  }
  std::sort(left.begin(), left.end());
  CAPTURE(left);
  CHECK(left.back() - left.front() < 2.0);
  // Uncorrected, the sensors would be this far apart by the end.
  const auto [slowest, fastest] = std::minmax_element(rates.begin(), rates.end());
  CHECK((*fastest - *slowest) * end_s / 60.0 > 12.0);
}

}  // namespace
}  // namespace emotion::agent

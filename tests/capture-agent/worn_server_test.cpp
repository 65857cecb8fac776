// A knee patient's five sensors end to end (docs/conventions.md §11): the agent run with
// --segments of the legs (the simulator still sends all ten) tells the real server what it
// wears, the session follows the sun salutation to its end, and every stored frame holds the
// identity on the segments nobody wore.
#include <algorithm>
#include <catch2/catch.hpp>
#include <mutex>

#include "capture-agent/agent.h"
#include "capture-agent/sources/sim/sim_source.h"
#include "emotion/v1/history.grpc.pb.h"
#include "fresh_server.h"
#include "server_fixture.h"
#include "wait_until.h"

namespace emotion::agent {
namespace {

namespace v1 = emotion::v1;
using namespace testing;

TEST_CASE("Agent: with some segments worn, the session knows it and stores the identity elsewhere",
          "[agent][server]") {
  FreshServer fresh;
  const Player player = MakePlayerWithSession(fresh.address());
  SimOptions sim;
  sim.speed = 10;
  sim.reaction_s = 0.2;
  auto source = SimSource::Create(sim);
  REQUIRE(source.ok());
  std::mutex mu;
  std::vector<std::string> notices;
  AgentOptions o;
  o.spool_path = fresh.dir.file("spool.take");
  o.upload = FastUploadOptions(fresh.address(), player.token);
  o.worn = *ParseSegmentSet("pelvis,thigh_l,shank_l,thigh_r,shank_r");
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

  const std::vector<v1::TakeFrame> stored = StoredTake(fresh.address(), player);
  REQUIRE(stored.size() > 100);
  std::size_t bent = 0;
  for (const v1::TakeFrame& f : stored) {
    REQUIRE(f.frame().segments_size() == static_cast<int>(kSegmentCount));
    for (Segment s : {Segment::kChest, Segment::kUpperArmL, Segment::kForearmL, Segment::kUpperArmR,
                      Segment::kForearmR}) {
      const v1::Quaternion& q = f.frame().segments(static_cast<int>(Index(s)));
      REQUIRE(q.w() == 1);
      REQUIRE(q.x() == 0);
    }
    if (f.frame().segments(static_cast<int>(Index(Segment::kShankL))).w() < 0.99) ++bent;
  }
  CHECK(bent > 10);  // the knees bend in the routine's lunges
  // The agent said once per sensor that it ignores those on the segments left out.
  std::lock_guard lock(mu);
  CHECK(std::count_if(notices.begin(), notices.end(), [](const std::string& n) {
          return n.find("which --segments leaves out; its samples are ignored") !=
                 std::string::npos;
        }) == 5);
}

}  // namespace
}  // namespace emotion::agent

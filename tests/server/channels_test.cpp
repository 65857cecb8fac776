// The outbound queues of a live session (server/channels.h) on their own: what they keep, what
// they drop, and when they refuse, with a writer that takes messages only when the test says.
#include <catch2/catch.hpp>

#include "channels.h"

namespace emotion::server {
namespace {

// A stream whose write never completes by itself: the queue stays active after the first wake.
struct StalledWriter final : StreamWriter {
  int wakes = 0;
  void Wake() override { ++wakes; }
};

v1::CalibrationRequest Calibration(std::int64_t session) {
  v1::CalibrationRequest r;
  r.set_session_id(session);
  r.set_kind(v1::CALIBRATION_KIND_HEADING_RESET);
  return r;
}

TEST_CASE("channels: an agent that does not read gets at most eight calibration requests queued") {
  AgentChannel channel;
  StalledWriter writer;
  channel.Attach(&writer);
  for (std::size_t i = 0; i < AgentChannel::kMaxCalibrations; ++i) {
    CHECK(channel.PushCalibration(Calibration(7)));
  }
  CHECK(writer.wakes == 1);  // one write in flight; the rest wait
  CHECK_FALSE(channel.PushCalibration(Calibration(7)));

  // Milestone events are not bounded by that: they are the session's own, a few per milestone.
  v1::IngestReply milestone;
  milestone.mutable_milestone()->set_number(1);
  channel.PushReply(milestone);

  // The agent reads one: there is room for one more.
  v1::IngestReply out;
  REQUIRE(channel.Next(&out) == Pull::kItem);
  CHECK(out.has_calibration());
  CHECK(channel.PushCalibration(Calibration(7)));
  CHECK_FALSE(channel.PushCalibration(Calibration(7)));

  // In order: the seven left of the first eight, the milestone, then the newest.
  for (int i = 0; i < 7; ++i) {
    REQUIRE(channel.Next(&out) == Pull::kItem);
    CHECK(out.has_calibration());
  }
  REQUIRE(channel.Next(&out) == Pull::kItem);
  CHECK(out.has_milestone());
  REQUIRE(channel.Next(&out) == Pull::kItem);
  CHECK(out.has_calibration());
  CHECK(channel.Next(&out) == Pull::kIdle);

  // A closed channel takes nothing.
  channel.Close();
  CHECK_FALSE(channel.PushCalibration(Calibration(7)));
}

}  // namespace
}  // namespace emotion::server

// The outbound queues of a live session (server/live/channels.h) on their own: what they keep, what
// they drop, what they hold for a watcher's rate and when they refuse, with a writer that takes
// messages only when the test says and a clock the test sets.
#include "server/live/channels.h"

#include <catch2/catch.hpp>

namespace emotion::server {
namespace {

using std::chrono::milliseconds;

// A stream whose write never completes by itself: the queue stays active after the first wake.
struct StalledWriter final : StreamWriter {
  int wakes = 0;
  void Wake() override { ++wakes; }
};

CalibrationOrder Calibration(std::int64_t session) { return CalibrationOrder{session, true, 0}; }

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
  CoachEvent reached;
  reached.kind = CoachEvent::Kind::kMilestoneReached;
  reached.milestone = 1;
  channel.PushReply(reached);

  auto is_calibration = [](const AgentMessage& m) {
    return std::holds_alternative<AgentReply>(m) &&
           std::holds_alternative<CalibrationOrder>(std::get<AgentReply>(m));
  };
  // The agent reads one: there is room for one more.
  AgentMessage out;
  REQUIRE(channel.Next(&out) == Pull::kItem);
  CHECK(is_calibration(out));
  CHECK(channel.PushCalibration(Calibration(7)));
  CHECK_FALSE(channel.PushCalibration(Calibration(7)));

  // In order: the seven left of the first eight, the milestone, then the newest.
  for (int i = 0; i < 7; ++i) {
    REQUIRE(channel.Next(&out) == Pull::kItem);
    CHECK(is_calibration(out));
  }
  REQUIRE(channel.Next(&out) == Pull::kItem);
  CHECK(std::holds_alternative<CoachEvent>(std::get<AgentReply>(out)));
  REQUIRE(channel.Next(&out) == Pull::kItem);
  CHECK(is_calibration(out));
  CHECK(channel.Next(&out) == Pull::kIdle);

  // A closed channel takes nothing.
  channel.Close();
  CHECK_FALSE(channel.PushCalibration(Calibration(7)));
}

TEST_CASE("channels: acks coalesce to the newest and never go backwards") {
  AgentChannel channel;
  StalledWriter writer;
  channel.Attach(&writer);
  channel.PushAck(5);
  channel.PushAck(9);
  channel.PushAck(7);
  AgentMessage out;
  REQUIRE(channel.Next(&out) == Pull::kItem);
  REQUIRE(std::holds_alternative<DurableAck>(out));
  CHECK(std::get<DurableAck>(out).durable_sequence == 9);
  CHECK(channel.Next(&out) == Pull::kIdle);
  channel.PushAck(9);  // already acked
  CHECK(channel.Next(&out) == Pull::kIdle);
}

// A frame update of player sequence `seq`, with the expert and a gate when asked.
SessionEventPtr FrameEvent(std::uint64_t seq, bool expert = false, bool gate = false,
                           bool gate_changed = false) {
  FrameUpdate u;
  u.player_sequence = seq;
  u.player.time_s = 0.01 * static_cast<double>(seq);
  if (expert) {
    u.expert_index = seq;
  }
  if (gate) {
    u.gate = GateState{};
    u.gate->milestone = static_cast<std::uint32_t>(seq);
    u.gate_changed = gate_changed;
  }
  return std::make_shared<SessionEvent>(SessionEvent{u.player.time_s, std::move(u)});
}

SessionEventPtr MilestoneEvent(std::uint32_t number) {
  CoachEvent e;
  e.kind = CoachEvent::Kind::kMilestoneCompleted;
  e.milestone = number;
  return std::make_shared<SessionEvent>(SessionEvent{0, std::move(e)});
}

std::vector<std::uint64_t> Sequences(const WatchOut& out) {
  std::vector<std::uint64_t> seqs;
  for (const auto& f : out.frames) seqs.push_back(f->frame()->player_sequence);
  return seqs;
}

TEST_CASE("channels: an unpaced watcher gets one event per frame, in order") {
  WatchQueue queue({}, 512, 4096);
  StalledWriter writer;
  queue.Attach(&writer);
  const auto t = std::chrono::steady_clock::now();
  queue.Push(FrameEvent(1), t);
  queue.Push(FrameEvent(2), t);
  queue.Push(MilestoneEvent(1), t);
  CHECK(writer.wakes == 1);
  WatchOut out;
  REQUIRE(queue.Next(&out, t) == Pull::kItem);
  CHECK(Sequences(out) == std::vector<std::uint64_t>{1});
  REQUIRE(queue.Next(&out, t) == Pull::kItem);
  CHECK(Sequences(out) == std::vector<std::uint64_t>{2});
  REQUIRE(queue.Next(&out, t) == Pull::kItem);
  REQUIRE(out.body);
  CHECK(std::holds_alternative<CoachEvent>(out.body->body));
  CHECK(queue.Next(&out, t) == Pull::kIdle);
}

TEST_CASE("channels: a paced watcher gets the frames since its last event at most at its rate") {
  WatchQueue queue({/*max_rate_hz=*/20, /*every_frame=*/true}, 512, 4096);
  StalledWriter writer;
  queue.Attach(&writer);
  const auto t0 = std::chrono::steady_clock::now();
  WatchOut out;

  // The first frame is due at once.
  queue.Push(FrameEvent(1), t0);
  CHECK(writer.wakes == 1);
  REQUIRE(queue.Next(&out, t0) == Pull::kItem);
  CHECK(Sequences(out) == std::vector<std::uint64_t>{1});
  // Written; the next event is due 50 ms later. Frames until then are held, and no push wakes.
  CHECK(queue.Next(&out, t0) == Pull::kIdle);
  queue.Push(FrameEvent(2), t0 + milliseconds(10));
  queue.Push(FrameEvent(3), t0 + milliseconds(20));
  queue.Tick(t0 + milliseconds(30));
  CHECK(writer.wakes == 1);
  // Once due, a tick wakes the writer, which takes both frames in one event.
  queue.Tick(t0 + milliseconds(50));
  CHECK(writer.wakes == 2);
  REQUIRE(queue.Next(&out, t0 + milliseconds(50)) == Pull::kItem);
  CHECK(Sequences(out) == std::vector<std::uint64_t>{2, 3});
  CHECK(out.frames_dropped == 0);
  CHECK(queue.Next(&out, t0 + milliseconds(50)) == Pull::kIdle);

  // Something essential is not held: it wakes the writer at once, after the frames before it.
  queue.Push(FrameEvent(4), t0 + milliseconds(60));
  CHECK(writer.wakes == 2);
  queue.Push(MilestoneEvent(2), t0 + milliseconds(61));
  CHECK(writer.wakes == 3);
  REQUIRE(queue.Next(&out, t0 + milliseconds(61)) == Pull::kItem);
  CHECK(Sequences(out) == std::vector<std::uint64_t>{4});
  REQUIRE(queue.Next(&out, t0 + milliseconds(61)) == Pull::kItem);
  CHECK(out.body);
  CHECK(queue.Next(&out, t0 + milliseconds(61)) == Pull::kIdle);

  // A gate change is essential too, and goes with the frames held before it.
  queue.Push(FrameEvent(5), t0 + milliseconds(70));
  queue.Push(FrameEvent(6, false, true, /*gate_changed=*/true), t0 + milliseconds(71));
  CHECK(writer.wakes == 4);
  REQUIRE(queue.Next(&out, t0 + milliseconds(71)) == Pull::kItem);
  CHECK(Sequences(out) == std::vector<std::uint64_t>{5, 6});
  CHECK(queue.Next(&out, t0 + milliseconds(71)) == Pull::kIdle);

  // Closing sends what is held before the stream ends.
  queue.Push(FrameEvent(7), t0 + milliseconds(80));
  queue.Close();
  CHECK(writer.wakes == 5);
  REQUIRE(queue.Next(&out, t0 + milliseconds(80)) == Pull::kItem);
  CHECK(Sequences(out) == std::vector<std::uint64_t>{7});
  CHECK(queue.Next(&out, t0 + milliseconds(80)) == Pull::kClosed);
}

TEST_CASE("channels: frames a display did not want are not counted as dropped, a recorder's are") {
  for (bool every_frame : {false, true}) {
    WatchQueue queue({/*max_rate_hz=*/30, every_frame}, /*frame_capacity=*/4, 4096);
    StalledWriter writer;
    queue.Attach(&writer);
    const auto t0 = std::chrono::steady_clock::now();
    WatchOut out;
    queue.Push(FrameEvent(1), t0);
    REQUIRE(queue.Next(&out, t0) == Pull::kItem);
    for (std::uint64_t s = 2; s <= 10; ++s) queue.Push(FrameEvent(s), t0 + milliseconds(1));
    queue.Tick(t0 + milliseconds(40));
    REQUIRE(queue.Next(&out, t0 + milliseconds(40)) == Pull::kItem);
    // The newest four are kept.
    CHECK(Sequences(out) == std::vector<std::uint64_t>{7, 8, 9, 10});
    CHECK(out.frames_dropped == (every_frame ? 5u : 0u));
  }
}

TEST_CASE(
    "channels: a watcher without the player's frames queues only what moved the expert or the "
    "gate") {
  WatchPreferences beside;
  beside.without_player = true;
  WatchQueue queue(beside, 512, 4096);
  StalledWriter writer;
  queue.Attach(&writer);
  const auto t = std::chrono::steady_clock::now();
  queue.Push(FrameEvent(1), t);  // the player alone: nothing to send, nothing to wake for
  CHECK(writer.wakes == 0);
  queue.Push(FrameEvent(2, /*expert=*/true), t);
  queue.Push(FrameEvent(3), t);
  queue.Push(FrameEvent(4, false, /*gate=*/true), t);
  CHECK(writer.wakes == 1);
  WatchOut out;
  REQUIRE(queue.Next(&out, t) == Pull::kItem);
  CHECK(Sequences(out) == std::vector<std::uint64_t>{2});
  REQUIRE(queue.Next(&out, t) == Pull::kItem);
  CHECK(Sequences(out) == std::vector<std::uint64_t>{4});
  CHECK(queue.Next(&out, t) == Pull::kIdle);
  CHECK(out.frames_dropped == 0);  // what it never wanted is not lost
}

TEST_CASE("channels: a watcher that falls too far behind on essential events is cut off") {
  WatchQueue queue({}, 512, /*essential_capacity=*/3);
  StalledWriter writer;
  queue.Attach(&writer);
  for (std::uint32_t m = 1; m <= 4; ++m) queue.Push(MilestoneEvent(m));
  WatchOut out;
  CHECK(queue.Next(&out) == Pull::kClosed);
  CHECK(queue.closing_status().code() == ApiCode::kResourceExhausted);
}

}  // namespace
}  // namespace emotion::server

// Frames in batches and watchers at their rate, over the real gRPC streams of a real server
// (docs/server.md, "Batches and watch rates"): a batch is taken frame by frame, a bad frame in it
// ends the stream naming it with the ones before it stored, an agent that sends one frame a
// message still works, and a watcher gets what it asked for.
#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <limits>
#include <thread>

#include "emotion/v1/refusal.h"
#include "server_fixture.h"
#include "test_agent.h"
#include "test_watcher.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;

struct Patient {
  TestServer server;
  std::int64_t id = server.CreateAccount("pat", v1::ROLE_PLAYER);
  std::string token = server.Login("pat");
  v1::Session session = server.StartSession(token, v1::SESSION_MODE_LIVE);
  std::unique_ptr<v1::Sessions::Stub> stub = server.sessions();
};

v1::IngestMessage Batch(std::uint64_t first, std::uint64_t last) {
  v1::IngestMessage m;
  for (std::uint64_t seq = first; seq <= last; ++seq) {
    *m.mutable_frames()->add_frames() = IdentityFrame(seq, static_cast<double>(seq) / 100.0);
  }
  return m;
}

TEST_CASE("batching: the server says it takes batches and stores each frame of one, once") {
  Patient p;
  TestAgent agent(*p.stub, p.token, p.session.id());
  REQUIRE(agent.ready());
  CHECK(agent.ready_message().accepts_batches());
  REQUIRE(agent.SendMessage(Batch(1, 40)));
  // One frame a message, as an agent before batches sends them, goes on the same stream.
  for (std::uint64_t seq = 41; seq <= 45; ++seq) {
    REQUIRE(agent.Send(IdentityFrame(seq, static_cast<double>(seq) / 100.0)));
  }
  REQUIRE(agent.SendMessage(Batch(46, 60)));
  REQUIRE(agent.WaitForAck(60, 10s));
  std::vector<std::uint64_t> expected;
  for (std::uint64_t s = 1; s <= 60; ++s) expected.push_back(s);
  CHECK(p.server.StoredSequences(p.token, p.session.id()) == expected);
  CHECK(agent.Finish().ok());
}

TEST_CASE(
    "batching: a bad frame in a batch ends the stream naming it, the frames before it stored") {
  Patient p;
  TestAgent agent(*p.stub, p.token, p.session.id());
  REQUIRE(agent.ready());
  v1::IngestMessage m = Batch(1, 6);
  m.mutable_frames()->mutable_frames(4)->mutable_segments(3)->set_w(0.5f);  // sequence 5
  REQUIRE(agent.SendMessage(m));
  const grpc::Status end = agent.WaitForEnd(10s);
  CHECK(end.error_code() == grpc::StatusCode::INVALID_ARGUMENT);
  CHECK(end.error_message().find("frame 5: segment") != std::string::npos);
  CHECK(v1::RefusedFrame(end) == 5u);
  // The four before it are stored (once committed); a new stream resumes after them.
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (p.server.StoredSequences(p.token, p.session.id()).size() < 4 &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(5ms);
  }
  TestAgent again(*p.stub, p.token, p.session.id());
  REQUIRE(again.ready());
  CHECK(again.ready_message().durable_sequence() == 4);
  CHECK(p.server.StoredSequences(p.token, p.session.id()) ==
        std::vector<std::uint64_t>{1, 2, 3, 4});
}

TEST_CASE("batching: a frame going back in time in the middle of a batch is named as refused") {
  Patient p;
  TestAgent agent(*p.stub, p.token, p.session.id());
  REQUIRE(agent.ready());
  v1::IngestMessage m = Batch(1, 6);
  m.mutable_frames()->mutable_frames(3)->set_sensor_time_s(0.001);  // sequence 4, the coach's check
  REQUIRE(agent.SendMessage(m));
  const grpc::Status end = agent.WaitForEnd(10s);
  CHECK(end.error_code() == grpc::StatusCode::INVALID_ARGUMENT);
  CHECK(end.error_message().find("frame 4: sensor time") != std::string::npos);
  CHECK(v1::RefusedFrame(end) == 4u);
}

TEST_CASE("batching: a batch of more than 256 frames is refused, nothing of it stored") {
  Patient p;
  TestAgent agent(*p.stub, p.token, p.session.id());
  REQUIRE(agent.ready());
  REQUIRE(agent.SendMessage(Batch(1, 257)));
  const grpc::Status end = agent.WaitForEnd(10s);
  CHECK(end.error_code() == grpc::StatusCode::INVALID_ARGUMENT);
  CHECK(end.error_message().find("at most 256 frames") != std::string::npos);
  CHECK_FALSE(v1::RefusedFrame(end));  // the message's fault, no frame's
  CHECK(p.server.StoredSequences(p.token, p.session.id()).empty());
}

TEST_CASE("batching: a watcher's rate must be a number of events from 0 to 1000 a second") {
  Patient p;
  for (float rate : {-1.0f, 1e6f, std::numeric_limits<float>::quiet_NaN()}) {
    v1::WatchRequest req;
    req.set_session_id(p.session.id());
    req.set_max_event_rate_hz(rate);
    TestWatcher watcher(*p.stub, p.token, req);
    const grpc::Status end = watcher.WaitForEnd(10s);
    CHECK(end.error_code() == grpc::StatusCode::INVALID_ARGUMENT);
    CHECK(end.error_message().find("max_event_rate_hz") != std::string::npos);
  }
}

TEST_CASE(
    "batching: a display at 20 Hz gets the newest frame, a recorder every frame, at its rate") {
  Patient p;
  v1::WatchRequest display_req, recorder_req;
  display_req.set_session_id(p.session.id());
  display_req.set_max_event_rate_hz(20);
  recorder_req = display_req;
  recorder_req.set_every_frame(true);
  TestWatcher everything(*p.stub, p.token, p.session.id());
  TestWatcher display(*p.stub, p.token, display_req);
  TestWatcher recorder(*p.stub, p.token, recorder_req);
  for (TestWatcher* w : {&everything, &display, &recorder}) REQUIRE(w->WaitForEvents(1, 10s));
  TestAgent agent(*p.stub, p.token, p.session.id());
  REQUIRE(agent.ready());
  // A second of frames at 100 Hz, in batches of four every 40 ms.
  const auto start = std::chrono::steady_clock::now();
  for (std::uint64_t first = 1; first <= 100; first += 4) {
    REQUIRE(agent.SendMessage(Batch(first, first + 3)));
    std::this_thread::sleep_until(start + 10ms * static_cast<int>(first + 3));
  }
  auto reached_last = [](const std::vector<v1::WatchEvent>& events) {
    return !events.empty() && events.back().player().sequence() == 100;
  };
  for (TestWatcher* w : {&everything, &display, &recorder}) REQUIRE(w->WaitFor(reached_last, 10s));

  auto frame_events = [](const std::vector<v1::WatchEvent>& events) {
    std::vector<const v1::WatchEvent*> out;
    for (const auto& e : events) {
      if (e.has_player()) out.push_back(&e);
    }
    return out;
  };
  const auto everything_events = everything.events();
  const auto display_events = display.events();
  const auto recorder_events = recorder.events();
  const auto all = frame_events(everything_events);
  const auto shown = frame_events(display_events);
  const auto recorded = frame_events(recorder_events);
  // Without a rate: one event a frame, as before.
  CHECK(all.size() == 100);
  // At 20 Hz over a second: about 20 events (a few more at the edges), not 25 batches or 100.
  CHECK(shown.size() <= 24);
  CHECK(shown.size() >= 10);
  CHECK(recorded.size() <= 24);
  // The display: the newest frame of each, no earlier ones; nothing counted as dropped.
  for (const auto* e : shown) {
    CHECK(e->earlier_player_size() == 0);
    CHECK(e->frames_dropped() == 0);
  }
  // The recorder: every frame exactly once, in order.
  std::vector<std::uint64_t> seqs;
  for (const auto* e : recorded) {
    for (const auto& f : e->earlier_player()) seqs.push_back(f.sequence());
    seqs.push_back(e->player().sequence());
  }
  std::vector<std::uint64_t> expected;
  for (std::uint64_t s = 1; s <= 100; ++s) expected.push_back(s);
  CHECK(seqs == expected);
  CHECK(agent.Finish().ok());
}

TEST_CASE(
    "batching: a watcher beside the agent gets the coaching and none of the player's frames") {
  for (v1::SessionMode mode : {v1::SESSION_MODE_LIVE, v1::SESSION_MODE_CALIBRATE}) {
    TestServer server;
    server.CreateAccount("pat", v1::ROLE_PLAYER);
    const std::string token = server.Login("pat");
    const v1::Session session = server.StartSession(token, mode);
    auto stub = server.sessions();
    v1::WatchRequest beside_req;
    beside_req.set_session_id(session.id());
    beside_req.set_without_player(true);
    TestWatcher everything(*stub, token, session.id());
    TestWatcher beside(*stub, token, beside_req);
    for (TestWatcher* w : {&everything, &beside}) REQUIRE(w->WaitForEvents(1, 10s));
    TestAgent agent(*stub, token, session.id());
    REQUIRE(agent.ready());
    for (std::uint64_t first = 1; first <= 200; first += 4)
      REQUIRE(agent.SendMessage(Batch(first, first + 3)));
    // A sensor report after the frames: each watcher gets it after what the frames made.
    v1::IngestMessage report;
    report.mutable_sensors();
    REQUIRE(agent.SendMessage(report));
    auto has_report = [](const std::vector<v1::WatchEvent>& events) {
      return std::any_of(events.begin(), events.end(),
                         [](const v1::WatchEvent& e) { return e.has_sensors(); });
    };
    REQUIRE(everything.WaitFor(has_report, 10s));
    REQUIRE(beside.WaitFor(has_report, 10s));
    const auto events = beside.events();
    CHECK(agent.Finish().ok());
    // What moved the expert or the gate, in the order the full watcher saw it.
    std::vector<std::pair<std::uint64_t, bool>> coaching;
    for (const v1::WatchEvent& e : everything.events()) {
      if (e.has_expert() || e.has_gate())
        coaching.emplace_back(e.expert().sequence(), e.has_gate());
    }
    auto beside_coaching = [](const std::vector<v1::WatchEvent>& events) {
      std::vector<std::pair<std::uint64_t, bool>> out;
      for (const v1::WatchEvent& e : events) {
        if (e.has_expert() || e.has_gate()) out.emplace_back(e.expert().sequence(), e.has_gate());
      }
      return out;
    };
    // The same coaching, event for event, and never a player frame.
    CHECK(beside_coaching(events) == coaching);
    for (const v1::WatchEvent& e : events) {
      CHECK_FALSE(e.has_player());
      CHECK(e.earlier_player_size() == 0);
    }
    if (mode == v1::SESSION_MODE_LIVE) {
      CHECK_FALSE(coaching.empty());  // the expert set off and the gate reported
    } else {
      CHECK(coaching.empty());      // calibrate: nothing but the player, so no frame events at all
      REQUIRE(events.size() == 2);  // the session, the sensor report
      CHECK(events.front().has_session());
    }
  }
}

}  // namespace
}  // namespace emotion::testing

// The SlimeVR source against fake trackers on loopback UDP: handshakes (with a MAC, without one,
// with zeros), sensor info, rotations in and out of order, time-outs, bundles, battery and signal,
// and the pings the agent starts, answered or lost. The trackers' packets are built here from the
// protocol facts (slimevr.md), not with the agent's encoder.
#include "capture-agent/sources/slimevr/slimevr_source.h"

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <functional>
#include <memory>
#include <sstream>
#include <thread>

#include "capture-agent/agent.h"
#include "capture-agent/commands/devices_command.h"
#include "capture-agent/sources/slimevr/slimevr.h"
#include "emotion/take_file.h"
#include "fake_slimevr_tracker.h"
#include "recording_sink.h"
#include "temp_dir.h"
#include "wait_until.h"

namespace emotion::agent {
namespace {

using testing::Bytes;
using testing::FakeTracker;
using testing::Header;
using testing::Mac;
using testing::PingAnswerer;
using testing::PutF32;
using testing::PutI32;
using testing::RecordingSink;
SlimeVrOptions LoopbackOptions() {
  SlimeVrOptions o;
  o.address = "127.0.0.1";
  o.port = 0;
  o.timeout_ms = 300;
  o.heartbeat_ms = 50;
  o.ping_ms = 20;
  return o;
}

double YawOf(const RecordingSink::Set& s) { return TwistHeadingDeg(s.samples.at(0).orientation); }

TEST_CASE("SlimeVR: handshake reply and sensor info ack", "[slimevr]") {
  RecordingSink sink;
  SlimeVrSource source(LoopbackOptions());
  REQUIRE(source.Start(sink).ok());
  FakeTracker tracker(source.bound_port(), 1);
  REQUIRE(tracker.Handshake());
  tracker.Send(tracker.SensorInfoPacket(0));
  auto ack = tracker.ReceiveMatching([](const Bytes& b) { return b.size() == 6; });
  REQUIRE(ack);
  CHECK(*ack == Bytes{0, 0, 0, 15, 0, 1});
  CHECK(sink.WaitFor([&] {
    for (const auto& n : sink.notices_locked())
      if (n.find("connected") != std::string::npos) return true;
    return false;
  }));
  // Heartbeats follow: type 1, packet number 0.
  auto heartbeat =
      tracker.ReceiveMatching([](const Bytes& b) { return b.size() == 12 && b[3] == 1; });
  CHECK(heartbeat);
}

TEST_CASE("SlimeVR: ten sensors on five boards stream rotations", "[slimevr]") {
  RecordingSink sink;
  SlimeVrSource source(LoopbackOptions());
  REQUIRE(source.Start(sink).ok());
  std::vector<std::unique_ptr<FakeTracker>> boards;
  for (std::uint8_t i = 0; i < 5; ++i) {
    boards.push_back(std::make_unique<FakeTracker>(source.bound_port(), i));
    REQUIRE(boards.back()->Handshake());
  }
  for (int k = 0; k < 10; ++k) {
    for (auto& b : boards) {
      for (std::uint8_t sensor = 0; sensor < 2; ++sensor)
        b->Send(b->RotationPacket(sensor, k + sensor * 90, b->next_number()));
    }
  }
  REQUIRE(sink.WaitForSets(100));
  std::map<std::string, int> per_sensor;
  for (const auto& s : sink.sets()) {
    CHECK_FALSE(s.complete);
    ++per_sensor[s.samples[0].sensor];
  }
  CHECK(per_sensor.size() == 10);
  for (auto& [key, n] : per_sensor) CHECK(n == 10);
  CHECK(per_sensor.count(boards[3]->key(1)) == 1);
  CHECK(sink.dropped().empty());
}

TEST_CASE("SlimeVR: out-of-order and duplicate packet numbers are dropped", "[slimevr]") {
  RecordingSink sink;
  SlimeVrSource source(LoopbackOptions());
  REQUIRE(source.Start(sink).ok());
  FakeTracker t(source.bound_port(), 9);
  REQUIRE(t.Handshake());
  t.Send(t.RotationPacket(0, 10, 5));
  t.Send(t.RotationPacket(0, 20, 5));  // duplicate
  t.Send(t.RotationPacket(0, 30, 4));  // late
  t.Send(t.RotationPacket(0, 40, 7));
  t.Send(t.RotationPacket(0, 50, 0));  // number 0: the tracker restarted
  REQUIRE(sink.WaitForSets(3));
  REQUIRE(sink.WaitFor([&] { return sink.dropped_locked().size() >= 2; }));
  const auto sets = sink.sets();
  REQUIRE(sets.size() == 3);
  CHECK(YawOf(sets[0]) == Approx(10).margin(1e-3));
  CHECK(YawOf(sets[1]) == Approx(40).margin(1e-3));
  CHECK(YawOf(sets[2]) == Approx(50).margin(1e-3));
  CHECK(sink.dropped_for(t.key(0)) == 2);
}

TEST_CASE(
    "SlimeVR through the agent: samples have no source clock, so frames are timed by their receive "
    "time",
    "[slimevr][agent][time]") {
  using Clock = std::chrono::steady_clock;
  auto seconds = [](Clock::duration d) { return std::chrono::duration<double>(d).count(); };
  emotion::testing::TempDir dir;
  auto source = std::make_unique<SlimeVrSource>(LoopbackOptions());
  SlimeVrSource& slimevr = *source;
  AgentOptions options;
  options.spool_path = dir.file("spool.take");
  auto agent = Agent::Create(std::move(options), std::move(source), SensorMap{});
  REQUIRE(agent.ok());
  const auto before_start = Clock::now();
  REQUIRE((*agent)->Start().ok());
  const auto after_start = Clock::now();
  FakeTracker t(slimevr.bound_port(), 7);
  REQUIRE(t.Handshake());
  // One sensor: each rotation is a frame. Sent 0.3 s apart in wall time.
  const auto first_sent = Clock::now();
  t.Send(t.RotationPacket(0, 10, t.next_number()));
  REQUIRE(testing::WaitUntil([&] { return (*agent)->frames_recorded() == 1; }));
  const auto first_recorded = Clock::now();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the pause under test, not a wait
  const auto second_sent = Clock::now();
  t.Send(t.RotationPacket(0, 20, t.next_number()));
  REQUIRE(testing::WaitUntil([&] { return (*agent)->frames_recorded() == 2; }));
  const auto second_recorded = Clock::now();
  (*agent)->Stop();

  Result<Take> take = ReadTakeFile(dir.file("spool.take"));
  REQUIRE(take.ok());
  REQUIRE(take->frames.size() == 2);
  // From the agent's start to the first receive, and between the two receives.
  CHECK(take->frames[0].time_s >= seconds(first_sent - after_start));
  CHECK(take->frames[0].time_s <= seconds(first_recorded - before_start));
  const double between = take->frames[1].time_s - take->frames[0].time_s;
  CHECK(between >= seconds(second_sent - first_recorded));
  CHECK(between <= seconds(second_recorded - first_sent));
}

TEST_CASE("SlimeVR: samples carry no source time", "[slimevr][time]") {
  RecordingSink sink;
  SlimeVrSource source(LoopbackOptions());
  REQUIRE(source.Start(sink).ok());
  FakeTracker t(source.bound_port(), 8);
  REQUIRE(t.Handshake());
  t.Send(t.RotationPacket(0, 10, t.next_number()));
  REQUIRE(sink.WaitForSets(1));
  CHECK(std::isnan(sink.sets()[0].samples[0].source_time_s));
}

TEST_CASE("SlimeVR: a tracker that goes quiet is reported by name and again when back",
          "[slimevr]") {
  RecordingSink sink;
  SlimeVrSource source(LoopbackOptions());
  REQUIRE(source.Start(sink).ok());
  FakeTracker t(source.bound_port(), 7);
  REQUIRE(t.Handshake());
  t.Send(t.RotationPacket(0, 0, t.next_number()));
  REQUIRE(sink.WaitForSets(1));
  auto has = [&](const char* what) {
    for (const auto& n : sink.notices_locked()) {
      if (n.find(t.mac_text()) != std::string::npos && n.find(what) != std::string::npos)
        return true;
    }
    return false;
  };
  REQUIRE(sink.WaitFor([&] { return has("timed out (sensors 0)"); }));
  t.Send(t.RotationPacket(0, 5, t.next_number()));
  CHECK(sink.WaitFor([&] { return has("is back"); }));
}

TEST_CASE(
    "SlimeVR: a silent tracker shows as lost and comes back when it sends, renumbered or from a "
    "new port",
    "[slimevr]") {
  RecordingSink sink;
  SlimeVrSource source(LoopbackOptions());
  REQUIRE(source.Start(sink).ok());
  auto t = std::make_unique<FakeTracker>(source.bound_port(), 9);
  const std::string mac = t->mac_text();
  REQUIRE(t->Handshake());
  for (int k = 0; k < 5; ++k) t->Send(t->RotationPacket(0, k, t->next_number()));
  REQUIRE(sink.WaitForSets(5));
  CHECK(source.Trouble().empty());
  auto notices_with = [&](const std::string& what) {
    std::size_t n = 0;
    for (const auto& text : sink.notices_locked())
      n += text.find(mac) != std::string::npos && text.find(what) != std::string::npos;
    return n;
  };
  REQUIRE(sink.WaitFor([&] { return notices_with("lost until it sends again") == 1; }));
  CHECK(source.Trouble() == "tracker " + mac + " lost");

  // It comes back with its packet numbers started again (1 is below the last 5): taken.
  t->Send(t->RotationPacket(0, 30, 1));
  REQUIRE(sink.WaitFor([&] { return notices_with("is back") == 1; }));
  CHECK(source.Trouble().empty());
  REQUIRE(sink.WaitForSets(6));
  CHECK(YawOf(sink.sets()[5]) == Approx(30).margin(1e-3));

  // Quiet again, then it restarts: a new socket, so a new port, and a new handshake.
  REQUIRE(sink.WaitFor([&] { return notices_with("lost until it sends again") == 2; }));
  CHECK(source.Trouble() == "tracker " + mac + " lost");
  t = std::make_unique<FakeTracker>(source.bound_port(), 9);
  REQUIRE(t->Handshake());
  REQUIRE(sink.WaitFor([&] { return notices_with("is back, now from 127.0.0.1:") == 1; }));
  CHECK(source.Trouble().empty());
  t->Send(t->RotationPacket(0, 40, t->next_number()));
  REQUIRE(sink.WaitForSets(7));
  CHECK(sink.sets()[6].samples[0].sensor == t->key(0));
  CHECK(YawOf(sink.sets()[6]) == Approx(40).margin(1e-3));
  CHECK(notices_with("connected from") == 1);  // the first time only
}

TEST_CASE("SlimeVR: bundles and battery and signal and legacy rotation, and a ping not ours",
          "[slimevr]") {
  RecordingSink sink;
  SlimeVrSource source(LoopbackOptions());
  REQUIRE(source.Start(sink).ok());
  FakeTracker t(source.bound_port(), 3);
  REQUIRE(t.Handshake());
  // A bundle of two rotations: [u16 length][i32 type][payload], no inner packet numbers.
  Bytes bundle = Header(100, t.next_number());
  for (std::uint8_t sensor : {0, 1}) {
    Bytes inner;
    PutI32(inner, 17);
    inner.insert(inner.end(), {sensor, 1});
    for (float c : {0.f, 0.f, 0.f, 1.f}) PutF32(inner, c);
    inner.push_back(3);
    bundle.push_back(0);
    bundle.push_back(static_cast<std::uint8_t>(inner.size()));
    bundle.insert(bundle.end(), inner.begin(), inner.end());
  }
  t.Send(bundle);
  REQUIRE(sink.WaitForSets(2));
  CHECK(sink.sets()[1].samples[0].sensor == t.key(1));

  Bytes battery = Header(12, t.next_number());
  PutF32(battery, 3.9f);
  PutF32(battery, 0.75f);
  t.Send(battery);
  Bytes signal = Header(19, t.next_number());
  signal.insert(signal.end(), {255, static_cast<std::uint8_t>(-61)});
  t.Send(signal);
  REQUIRE(sink.WaitFor([&] {
    auto it = sink.health_locked().find(t.key(1));
    return it != sink.health_locked().end() && it->second.signal_dbm == -61;
  }));
  CHECK(sink.health()[t.key(0)].battery == Approx(0.75));

  Bytes legacy = Header(1, t.next_number());
  for (float c : {0.f, 0.f, 0.f, 1.f}) PutF32(legacy, c);
  t.Send(legacy);
  REQUIRE(sink.WaitForSets(3));

  // A ping the agent did not send is not echoed: it starts pings itself, and echoing an echo
  // would bounce between the two. Only the agent's own pings (type 10, number 0) come.
  Bytes ping = Header(10, t.next_number());
  PutI32(ping, 0x12345678);
  t.Send(ping);
  for (int i = 0; i < 3; ++i) {
    auto from_agent =
        t.ReceiveMatching([](const Bytes& b) { return b.size() == 16 && b[3] == 10; });
    REQUIRE(from_agent);
    CHECK(Bytes(from_agent->begin() + 4, from_agent->begin() + 12) == Bytes(8, 0));
    CHECK(Bytes(from_agent->begin() + 12, from_agent->end()) != Bytes{0x12, 0x34, 0x56, 0x78});
  }
}

TEST_CASE(
    "SlimeVR: trackers without a MAC are known by their address, not merged under one all-zero MAC",
    "[slimevr]") {
  RecordingSink sink;
  SlimeVrSource source(LoopbackOptions());
  REQUIRE(source.Start(sink).ok());
  FakeTracker none(source.bound_port(), 1,
                   Mac::kNone);  // old firmware: the handshake ends before the MAC
  FakeTracker zeros(source.bound_port(), 2, Mac::kZeros);  // or sends zeros
  FakeTracker with(source.bound_port(), 3);
  REQUIRE(none.Handshake());
  REQUIRE(zeros.Handshake());
  REQUIRE(with.Handshake());
  REQUIRE(none.Handshake());  // again, from the same address: the same tracker
  for (int k = 0; k < 3; ++k) {
    none.Send(none.RotationPacket(0, 10 + k, none.next_number()));
    zeros.Send(zeros.RotationPacket(0, 20 + k, zeros.next_number()));
    with.Send(with.RotationPacket(0, 30 + k, with.next_number()));
  }
  REQUIRE(sink.WaitForSets(9));
  std::map<std::string, double> last_yaw;
  for (const auto& set : sink.sets()) last_yaw[set.samples[0].sensor] = YawOf(set);
  CHECK(last_yaw.size() == 3);
  CHECK(none.key(0) == "slimevr:" + none.address() + "/0");
  CHECK(last_yaw[none.key(0)] == Approx(12).margin(1e-3));
  CHECK(last_yaw[zeros.key(0)] == Approx(22).margin(1e-3));
  CHECK(last_yaw[with.key(0)] == Approx(32).margin(1e-3));
  CHECK(with.key(0) == "slimevr:02:11:22:33:44:03/0");
  std::size_t connected = 0, no_mac = 0, other = 0;
  for (const auto& n : sink.notices()) {
    connected += n.find("connected from") != std::string::npos;
    no_mac += n.find("sends no MAC, so it is known by its address") != std::string::npos;
    // Nothing ignored as coming before a handshake, nothing moved from one tracker to another.
    other += n.find("before its handshake") != std::string::npos ||
             n.find("now sends from") != std::string::npos;
  }
  CHECK(connected == 3);
  CHECK(no_mac == 2);
  CHECK(other == 0);
}

TEST_CASE("SlimeVR: the agent pings each tracker and times the echoes", "[slimevr][ping]") {
  RecordingSink sink;
  SlimeVrSource source(LoopbackOptions());
  REQUIRE(source.Start(sink).ok());
  FakeTracker t(source.bound_port(), 5);
  REQUIRE(t.Handshake());
  t.Send(t.RotationPacket(0, 0, t.next_number()));  // sensor 0, whose health carries the link's
  REQUIRE(sink.WaitForSets(1));
  PingAnswerer answerer(t, [](int) { return true; });
  REQUIRE(sink.WaitFor([&] {
    auto it = sink.health_locked().find(t.key(0));
    return it != sink.health_locked().end() && it->second.latency_ms > 0;
  }));
  REQUIRE(testing::WaitUntil([&] {
    const auto trackers = source.trackers();
    return trackers.size() == 1 && trackers[0].pings_answered >= 5;
  }));
  const SensorHealth h = sink.health()[t.key(0)];
  CHECK(h.latency_ms > 0);
  CHECK(h.latency_ms < 200);  // loopback
  CHECK(h.packet_loss == 0);
  const auto trackers = source.trackers();
  CHECK(trackers[0].id == t.mac_text());
  CHECK(trackers[0].pings_lost == 0);
  CHECK(trackers[0].latency_ms > 0);
  CHECK(trackers[0].packet_loss == 0);
  // Echoes take no part in the ordering of the tracker's own packet numbers.
  t.Send(t.RotationPacket(0, 5, t.next_number()));
  REQUIRE(sink.WaitForSets(2));
  CHECK(sink.dropped().empty());
}

TEST_CASE("SlimeVR: pings not answered within the time-out count as lost", "[slimevr][ping]") {
  RecordingSink sink;
  SlimeVrSource source(LoopbackOptions());
  REQUIRE(source.Start(sink).ok());
  FakeTracker half(source.bound_port(), 6);
  FakeTracker deaf(source.bound_port(), 7);
  REQUIRE(half.Handshake());
  REQUIRE(deaf.Handshake());
  half.Send(half.RotationPacket(0, 0, half.next_number()));
  deaf.Send(deaf.RotationPacket(0, 0, deaf.next_number()));
  REQUIRE(sink.WaitForSets(2));
  PingAnswerer every_other(half, [](int n) { return n % 2 == 0; });
  PingAnswerer never(deaf, [](int) { return false; });
  // A whole window of pings settled for both (the lost after the 300 ms time-out).
  auto tracker = [&](const std::string& id) {
    for (const auto& t : source.trackers()) {
      if (t.id == id) return t;
    }
    return SlimeVrSource::Tracker{};
  };
  REQUIRE(testing::WaitUntil([&] {
    const auto h = tracker(half.mac_text()), d = tracker(deaf.mac_text());
    return h.pings_lost >= 2 * SlimeVrSource::kPingWindow &&
           d.pings_lost >= SlimeVrSource::kPingWindow;
  }));
  const auto h = tracker(half.mac_text()), d = tracker(deaf.mac_text());
  CHECK(h.packet_loss == Approx(0.5).margin(0.15));
  CHECK(h.latency_ms > 0);
  CHECK(d.packet_loss == 1);
  CHECK(d.latency_ms == 0);  // unknown: none answered
  CHECK(d.pings_answered == 0);
  const auto health = sink.health();
  CHECK(health.at(deaf.key(0)).packet_loss == 1);
  CHECK(health.at(deaf.key(0)).latency_ms == 0);
  CHECK(health.at(half.key(0)).packet_loss == Approx(0.5).margin(0.15));

  // `emotion-agent devices` shows both.
  std::ostringstream out;
  PrintTrackers(source.Describe(), source.trackers(), out);
  INFO(out.str());
  CHECK_THAT(out.str(), Catch::Contains(deaf.mac_text() + " from " + deaf.address()));
  CHECK_THAT(out.str(), Catch::Contains("latency ?  packet loss 100 % of the last 20 pings"));
  CHECK_THAT(
      out.str(),
      Catch::Matches(
          R"((.|\n)*latency [0-9.]+ ms round trip  packet loss [0-9]+ % of the last 20 pings(.|\n)*)"));
}

TEST_CASE("SlimeVR: garbage and NaN and non-unit rotations are dropped and never crash",
          "[slimevr]") {
  RecordingSink sink;
  SlimeVrSource source(LoopbackOptions());
  REQUIRE(source.Start(sink).ok());
  FakeTracker t(source.bound_port(), 4);
  REQUIRE(t.Handshake());
  t.Send(Bytes{1, 2, 3});  // shorter than a header
  Bytes bad_bundle = Header(100, t.next_number());
  bad_bundle.insert(bad_bundle.end(), {0xFF, 0xFF, 0, 0, 0, 17});  // item longer than the datagram
  t.Send(bad_bundle);
  Bytes nan = Header(17, t.next_number());
  nan.insert(nan.end(), {0, 1});
  for (float c : {NAN, 0.f, 0.f, 1.f}) PutF32(nan, c);
  t.Send(nan);
  Bytes half = Header(17, t.next_number());
  half.insert(half.end(), {0, 1});
  for (float c : {0.f, 0.f, 0.f, 0.5f}) PutF32(half, c);
  t.Send(half);
  t.Send(t.RotationPacket(0, 15, t.next_number()));
  REQUIRE(sink.WaitForSets(1));
  REQUIRE(sink.WaitFor([&] { return sink.dropped_locked().size() >= 4; }));
  CHECK(sink.dropped_for(t.key(0)) == 2);
  CHECK(YawOf(sink.sets()[0]) == Approx(15).margin(1e-3));
}

TEST_CASE("SlimeVR: the codec refuses what does not fit and keeps what older firmware sends",
          "[slimevr]") {
  // A handshake with only the board id still parses.
  Bytes old = Header(3, 0);
  PutI32(old, 4);
  auto p = slimevr::Parse(old);
  REQUIRE(p.ok());
  CHECK(std::holds_alternative<slimevr::Handshake>((*p)[0].body));
  CHECK_FALSE(slimevr::Parse(Bytes(3000, 0)).ok());
  Bytes nested = Header(100, 1);
  nested.insert(nested.end(), {0, 4, 0, 0, 0, 100});
  CHECK_FALSE(slimevr::Parse(nested).ok());
  CHECK(slimevr::HandshakeReply().size() == 64);
  CHECK(ParseSlimeVrOptions(":127.0.0.1:7000")->port == 7000);
  CHECK(ParseSlimeVrOptions(":6970")->address == "0.0.0.0");
  CHECK_FALSE(ParseSlimeVrOptions(":99999").ok());
  CHECK_FALSE(ParseSlimeVrOptions("?speed=2").ok());
}

}  // namespace
}  // namespace emotion::agent

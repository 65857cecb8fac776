// The SlimeVR source against fake trackers on loopback UDP. The trackers' packets are built here
// from the protocol facts (slimevr.md), not with the agent's encoder.
#include "slimevr_source.h"

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <memory>
#include <thread>

#include "agent.h"
#include "emotion/take_file.h"
#include "recording_sink.h"
#include "slimevr.h"
#include "temp_dir.h"
#include "wait_until.h"

namespace emotion::agent {
namespace {

using testing::RecordingSink;
using Bytes = std::vector<std::uint8_t>;

void PutI32(Bytes& b, std::int32_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  for (int s = 24; s >= 0; s -= 8) b.push_back(static_cast<std::uint8_t>(u >> s));
}
void PutU64(Bytes& b, std::uint64_t v) {
  for (int s = 56; s >= 0; s -= 8) b.push_back(static_cast<std::uint8_t>(v >> s));
}
void PutF32(Bytes& b, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  PutI32(b, static_cast<std::int32_t>(u));
}
Bytes Header(std::int32_t type, std::uint64_t number) {
  Bytes b;
  PutI32(b, type);
  PutU64(b, number);
  return b;
}

// One fake tracker board: its own UDP socket on loopback, a MAC, a packet counter.
class FakeTracker {
 public:
  FakeTracker(std::uint16_t server_port, std::uint8_t mac_last) : mac_{0x02, 0x11, 0x22, 0x33, 0x44, mac_last} {
    fd_ = socket(AF_INET, SOCK_DGRAM, 0);
    server_.sin_family = AF_INET;
    server_.sin_port = htons(server_port);
    server_.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  }
  ~FakeTracker() { close(fd_); }

  std::string mac_text() const {
    char buf[18];
    std::snprintf(buf, sizeof buf, "%02x:%02x:%02x:%02x:%02x:%02x", mac_[0], mac_[1], mac_[2], mac_[3], mac_[4], mac_[5]);
    return buf;
  }
  std::string key(int sensor) const { return "slimevr:" + mac_text() + "/" + std::to_string(sensor); }

  void Send(const Bytes& b) {
    sendto(fd_, b.data(), b.size(), 0, reinterpret_cast<const sockaddr*>(&server_), sizeof server_);
  }
  // Waits up to `ms` for a datagram from the server.
  std::optional<Bytes> Receive(int ms = 2000) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, ms) <= 0) return std::nullopt;
    Bytes b(2048);
    const ssize_t n = recv(fd_, b.data(), b.size(), 0);
    if (n < 0) return std::nullopt;
    b.resize(static_cast<std::size_t>(n));
    return b;
  }
  // Waits for a datagram satisfying `match`, skipping heartbeats and the like.
  std::optional<Bytes> ReceiveMatching(const std::function<bool(const Bytes&)>& match) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    while (std::chrono::steady_clock::now() < deadline) {
      auto b = Receive(100);
      if (b && match(*b)) return b;
    }
    return std::nullopt;
  }

  Bytes HandshakePacket() {
    Bytes b = Header(3, 0);
    for (int v : {4, 5, 2, 0, 0, 0, 22}) PutI32(b, v);  // board, imu, mcu, legacy x3, protocol
    const std::string fw = "0.5.3";
    b.push_back(static_cast<std::uint8_t>(fw.size()));
    b.insert(b.end(), fw.begin(), fw.end());
    b.insert(b.end(), mac_.begin(), mac_.end());
    return b;
  }
  bool Handshake() {
    Send(HandshakePacket());
    auto reply = ReceiveMatching([](const Bytes& b) { return b.size() == 64 && b[0] == 3; });
    return reply && std::memcmp(reply->data() + 1, "Hey OVR =D 5", 12) == 0;
  }
  Bytes SensorInfoPacket(std::uint8_t sensor) {
    Bytes b = Header(15, ++number_);
    b.insert(b.end(), {sensor, 1, 5});
    return b;
  }
  Bytes RotationPacket(std::uint8_t sensor, double yaw_deg, std::uint64_t number) {
    Bytes b = Header(17, number);
    b.push_back(sensor);
    b.push_back(1);
    const double h = yaw_deg * kRadPerDeg / 2;
    for (double c : {0.0, 0.0, std::sin(h), std::cos(h)}) PutF32(b, static_cast<float>(c));  // x y z w
    b.push_back(0);
    return b;
  }
  std::uint64_t next_number() { return ++number_; }

 private:
  std::array<std::uint8_t, 6> mac_;
  int fd_;
  sockaddr_in server_{};
  std::uint64_t number_ = 0;
};

SlimeVrOptions LoopbackOptions() {
  SlimeVrOptions o;
  o.address = "127.0.0.1";
  o.port = 0;
  o.timeout_ms = 300;
  o.heartbeat_ms = 50;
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
    for (const auto& n : sink.notices_locked()) if (n.find("connected") != std::string::npos) return true;
    return false;
  }));
  // Heartbeats follow: type 1, packet number 0.
  auto heartbeat = tracker.ReceiveMatching([](const Bytes& b) { return b.size() == 12 && b[3] == 1; });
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
      for (std::uint8_t sensor = 0; sensor < 2; ++sensor) b->Send(b->RotationPacket(sensor, k + sensor * 90, b->next_number()));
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
  t.Send(t.RotationPacket(0, 20, 5));   // duplicate
  t.Send(t.RotationPacket(0, 30, 4));   // late
  t.Send(t.RotationPacket(0, 40, 7));
  t.Send(t.RotationPacket(0, 50, 0));   // number 0: the tracker restarted
  REQUIRE(sink.WaitForSets(3));
  REQUIRE(sink.WaitFor([&] { return sink.dropped_locked().size() >= 2; }));
  const auto sets = sink.sets();
  REQUIRE(sets.size() == 3);
  CHECK(YawOf(sets[0]) == Approx(10).margin(1e-3));
  CHECK(YawOf(sets[1]) == Approx(40).margin(1e-3));
  CHECK(YawOf(sets[2]) == Approx(50).margin(1e-3));
  CHECK(sink.dropped_for(t.key(0)) == 2);
}

TEST_CASE("SlimeVR through the agent: samples have no source clock; frames are timed by their receive time",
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

TEST_CASE("SlimeVR: a tracker that goes quiet is reported by name and again when back", "[slimevr]") {
  RecordingSink sink;
  SlimeVrSource source(LoopbackOptions());
  REQUIRE(source.Start(sink).ok());
  FakeTracker t(source.bound_port(), 7);
  REQUIRE(t.Handshake());
  t.Send(t.RotationPacket(0, 0, t.next_number()));
  REQUIRE(sink.WaitForSets(1));
  auto has = [&](const char* what) {
    for (const auto& n : sink.notices_locked()) {
      if (n.find(t.mac_text()) != std::string::npos && n.find(what) != std::string::npos) return true;
    }
    return false;
  };
  REQUIRE(sink.WaitFor([&] { return has("timed out (sensors 0)"); }));
  t.Send(t.RotationPacket(0, 5, t.next_number()));
  CHECK(sink.WaitFor([&] { return has("is back"); }));
}

TEST_CASE("SlimeVR: a silent tracker shows as lost and comes back when it sends, renumbered or from a new port",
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
    for (const auto& text : sink.notices_locked()) n += text.find(mac) != std::string::npos && text.find(what) != std::string::npos;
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

TEST_CASE("SlimeVR: bundles and battery and signal and legacy rotation and ping", "[slimevr]") {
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

  Bytes ping = Header(10, t.next_number());
  PutI32(ping, 0x12345678);
  t.Send(ping);
  auto echo = t.ReceiveMatching([](const Bytes& b) { return b.size() == 16 && b[3] == 10; });
  REQUIRE(echo);
  CHECK(Bytes(echo->begin() + 12, echo->end()) == Bytes{0x12, 0x34, 0x56, 0x78});
}

TEST_CASE("SlimeVR: garbage and NaN and non-unit rotations are dropped and never crash", "[slimevr]") {
  RecordingSink sink;
  SlimeVrSource source(LoopbackOptions());
  REQUIRE(source.Start(sink).ok());
  FakeTracker t(source.bound_port(), 4);
  REQUIRE(t.Handshake());
  t.Send(Bytes{1, 2, 3});                          // shorter than a header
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

TEST_CASE("SlimeVR: the codec refuses what does not fit and keeps what older firmware sends", "[slimevr]") {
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

// SlimeVR trackers over Wi-Fi UDP: the agent acts as their server (handshake reply, sensor info
// acks, heartbeats, pings it starts and times), orders packets by number per tracker and reports a
// tracker that goes quiet as lost, and back when it sends again (also from a new address after a
// restart). A tracker is known by its MAC, or by its address when it sends none, as SlimeVR's own
// server does. docs/capture-agent.md, "SlimeVR".
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "capture-agent/sources/source.h"
#include "emotion/mutex.h"

namespace emotion::agent {

struct SlimeVrOptions {
  std::string address = "0.0.0.0";  // where to listen; trackers broadcast their handshake
  std::uint16_t port = 6969;        // 0: any free port (tests)
  int timeout_ms = 1000;  // a tracker silent this long is reported timed out; a ping unanswered
                          // this long is lost
  int heartbeat_ms = 500;
  int ping_ms = 500;  // a ping to every tracker this often, as SlimeVR's server does
};

// Parses what follows "slimevr": "", ":6969", ":127.0.0.1:0", with
// "?timeout_ms=500&heartbeat_ms=200&ping_ms=250".
Result<SlimeVrOptions> ParseSlimeVrOptions(const std::string& rest);

class SlimeVrSource final : public Source {
 public:
  explicit SlimeVrSource(SlimeVrOptions options);
  ~SlimeVrSource() override;

  std::string Describe() const override;
  Status Start(SampleSink& sink) override;
  void Stop() override;
  // "tracker aa:bb:cc:dd:ee:ff lost" while trackers are timed out.
  std::string Trouble() const override;

  // The UDP port listened on, after Start (useful with port 0).
  std::uint16_t bound_port() const { return bound_port_; }

  // What the source knows of one tracker board, for `emotion-agent devices`.
  struct Tracker {
    std::string id;  // its MAC, "aa:bb:cc:dd:ee:ff", or without one its address
    bool has_mac = false;
    std::string address;  // "192.168.1.20:6969" (IPv6 in brackets)
    std::string firmware;
    int protocol = 0;
    std::vector<std::uint8_t> sensors;
    bool lost = false;
    float battery = -1;
    int signal_dbm = 0;
    float latency_ms = 0;   // as SensorHealth
    float packet_loss = 0;  // as SensorHealth
    std::uint64_t pings_sent = 0, pings_answered = 0, pings_lost = 0;
  };
  // The trackers as of the latest heartbeat tick (at most heartbeat_ms old). Any thread.
  std::vector<Tracker> trackers() const;
  // Recent pings that latency and loss are taken over.
  static constexpr std::size_t kPingWindow = 20;

  struct Server;  // Boost.Asio state, kept out of this header

 private:
  SlimeVrOptions options_;
  std::unique_ptr<Server> server_;
  std::thread thread_;
  std::uint16_t bound_port_ = 0;
  mutable Mutex mu_;  // trouble_ and trackers_ are written from the source's thread
  std::string trouble_ ABSL_GUARDED_BY(mu_);
  std::vector<Tracker> trackers_ ABSL_GUARDED_BY(mu_);
};

}  // namespace emotion::agent

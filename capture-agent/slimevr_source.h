// SlimeVR trackers over Wi-Fi UDP: the agent acts as their server (handshake reply, sensor info
// acks, heartbeats, ping echo), orders packets by number per tracker and reports a tracker that
// goes quiet as lost, and back when it sends again (also from a new address after a restart).
// docs/capture-agent.md, "SlimeVR".
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "source.h"

namespace emotion::agent {

struct SlimeVrOptions {
  std::string address = "0.0.0.0";  // where to listen; trackers broadcast their handshake
  std::uint16_t port = 6969;         // 0: any free port (tests)
  int timeout_ms = 1000;             // a tracker silent this long is reported timed out
  int heartbeat_ms = 500;
};

// Parses what follows "slimevr": "", ":6969", ":127.0.0.1:0", with "?timeout_ms=500&heartbeat_ms=200".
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

  struct Server;  // Boost.Asio state, kept out of this header

 private:
  SlimeVrOptions options_;
  std::unique_ptr<Server> server_;
  std::thread thread_;
  std::uint16_t bound_port_ = 0;
  mutable std::mutex mu_;  // guards trouble_, written from the source's thread
  std::string trouble_;
};

}  // namespace emotion::agent

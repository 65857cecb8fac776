// What every program shows its operators: its metrics at /metrics in Prometheus' text format, on
// a listener of its own (--metrics-listen; docs/operations.md, "Metrics"). prometheus-cpp makes
// the exposition and serves it (its pull exposer, on civetweb's threads); this is the only place
// that starts one. No authentication and no TLS: keep the address on loopback or a private
// network that only the Prometheus server reaches.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "emotion/status.h"

namespace prometheus {
class Registry;
}  // namespace prometheus

namespace emotion::ops {

// A --metrics-listen value: "HOST:PORT", "[IPv6]:PORT", or a bare PORT, which means 127.0.0.1.
// The port is 0 to 65535 (0: a free one). Errors name the value.
Result<std::string> ListenAddress(const std::string& flag);

class Listener {
 public:
  // Serves `registry` at http://<address>/metrics until destroyed. `before_scrape`, when set, runs
  // at the start of every scrape on the listener's thread, to set the gauges a program reads from
  // its state rather than counting as it goes; it must not block for long.
  static Result<std::unique_ptr<Listener>> Start(const std::string& address,
                                                 std::shared_ptr<prometheus::Registry> registry,
                                                 std::function<void()> before_scrape = {});
  ~Listener();  // stops serving; a scrape under way finishes first
  Listener(const Listener&) = delete;
  Listener& operator=(const Listener&) = delete;

  int port() const { return port_; }

  struct Impl;

 private:
  explicit Listener(std::unique_ptr<Impl> impl, int port);
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
};

}  // namespace emotion::ops

// A SampleSink that keeps everything a source delivered, for tests to wait on with a deadline.
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "capture-agent/sources/source.h"

namespace emotion::agent::testing {

class RecordingSink : public SampleSink {
 public:
  struct Set {
    std::vector<SensorSample> samples;
    bool complete = false;
  };

  void OnSamples(std::span<const SensorSample> samples, bool complete) override {
    std::lock_guard lock(mu_);
    sets_.push_back({{samples.begin(), samples.end()}, complete});
    cv_.notify_all();
  }
  void OnDropped(const std::string& sensor, const std::string& why) override {
    std::lock_guard lock(mu_);
    dropped_.push_back(sensor + ": " + why);
    ++dropped_by_sensor_[sensor];
    cv_.notify_all();
  }
  void OnHealth(const SensorHealth& health) override {
    std::lock_guard lock(mu_);
    health_[health.sensor] = health;
    cv_.notify_all();
  }
  void OnNotice(const std::string& text) override {
    std::lock_guard lock(mu_);
    notices_.push_back(text);
    cv_.notify_all();
  }

  // Waits until `done` holds (called under the lock) or the deadline passes; returns `done`.
  bool WaitFor(const std::function<bool()>& done,
               std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, timeout, done);
  }
  bool WaitForSets(std::size_t n) {
    return WaitFor([&] { return sets_.size() >= n; });
  }

  // Accessors copy under the lock.
  std::vector<Set> sets() {
    std::lock_guard lock(mu_);
    return sets_;
  }
  std::vector<std::string> dropped() {
    std::lock_guard lock(mu_);
    return dropped_;
  }
  std::vector<std::string> notices() {
    std::lock_guard lock(mu_);
    return notices_;
  }
  std::map<std::string, SensorHealth> health() {
    std::lock_guard lock(mu_);
    return health_;
  }
  std::size_t dropped_for(const std::string& sensor) {
    std::lock_guard lock(mu_);
    auto it = dropped_by_sensor_.find(sensor);
    return it == dropped_by_sensor_.end() ? 0 : it->second;
  }

  // For WaitFor predicates, which run under the lock.
  const std::vector<Set>& sets_locked() const { return sets_; }
  const std::vector<std::string>& dropped_locked() const { return dropped_; }
  const std::vector<std::string>& notices_locked() const { return notices_; }
  const std::map<std::string, SensorHealth>& health_locked() const { return health_; }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Set> sets_;
  std::vector<std::string> dropped_;
  std::map<std::string, std::size_t> dropped_by_sensor_;
  std::map<std::string, SensorHealth> health_;
  std::vector<std::string> notices_;
};

}  // namespace emotion::agent::testing

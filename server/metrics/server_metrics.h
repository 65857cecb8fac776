// What emotion-server counts for its operators (docs/operations.md, "Metrics"): every family,
// its labels (bounded sets: never a patient, an account or a session), and the calls that move
// them. The parts call these where things happen; what is live now (sessions, watchers, the
// writer's queue, leases) is read at each scrape instead and given to Set. Every method is
// thread-safe and costs an atomic add or two. The only room of the server that knows
// prometheus-cpp.
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <memory>

#include "server/model/model.h"

namespace prometheus {
class Registry;
}  // namespace prometheus

namespace emotion::server {

class ServerMetrics {
 public:
  ServerMetrics();
  ~ServerMetrics();
  ServerMetrics(const ServerMetrics&) = delete;
  ServerMetrics& operator=(const ServerMetrics&) = delete;

  std::shared_ptr<prometheus::Registry> registry() const;

  // Frames: taken from agents (checked and in order), made durable by the writer's commits, and
  // not sent to a watcher that fell behind.
  void FramesReceived(std::size_t frames);
  void FramesStored(std::size_t frames);
  void WatchFramesDropped(std::size_t frames);
  // One commit of the writer: how long it took, and whether it failed (a storage error).
  void Commit(std::chrono::duration<double> took, bool ok);

  // Leases (docs/server.md, "Replicas"): one renewal round, sessions lost to another replica or
  // to storage, and sessions this replica took over from one whose lease ran out.
  void LeaseRenewal(bool ok);
  void LeasesLost(std::size_t sessions);
  void Takeover();

  enum class SignIn { kOk, kRefused, kThrottled, kFailed };
  void SignInOutcome(SignIn outcome);
  enum class Quota { kSessionsPerDay, kStoredFrames };
  void QuotaRefused(Quota quota);
  // One session's feedback, from its last frame to stored.
  void Feedback(std::chrono::duration<double> took);

  // What is live now, read at each scrape (ops::Listener's before_scrape) and set here.
  struct Now {
    std::array<std::size_t, 4> sessions_by_mode{};  // SessionMode 1..4, in that order
    std::size_t agents = 0;                         // sessions with an agent streaming
    std::size_t watchers = 0;
    std::size_t leases_held = 0;
    std::size_t writer_queue_frames = 0;  // received, not yet stored
  };
  void Set(const Now& now);

  struct Impl;

 private:
  std::shared_ptr<prometheus::Registry> registry_;  // first: the families in impl_ point into it
  std::unique_ptr<Impl> impl_;
};

}  // namespace emotion::server

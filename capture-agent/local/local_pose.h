// The local pose stream (docs/capture-agent.md, "Local pose stream"): the rendering client on the
// player's PC draws the player's avatar from the agent's newest frames, not from the server's
// watch stream, so the avatar's latency does not depend on how far away the server is.
//
// PoseTap holds the newest frame the agent recorded; LocalPoseServer serves it over gRPC
// (emotion.v1.CaptureAgent, agent.proto) on loopback, to callers that prove they hold the agent's
// log-in (emotion/client/local_pose.h: a proof over a nonce of each end, keyed with a key derived
// from the token, never the token itself), for as long as the agent keeps that log-in.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "capture-agent/upload/spool.h"
#include "emotion/mutex.h"

namespace emotion::agent {

// The newest recorded frame, for any number of readers. Publish never waits for them.
class PoseTap {
 public:
  void Publish(std::uint64_t sequence, const Frame& frame) ABSL_LOCKS_EXCLUDED(mu_);
  // The newest frame once it is later than `after`; nullopt at `deadline` or once closed.
  std::optional<SequencedFrame> WaitNewer(std::uint64_t after,
                                          std::chrono::steady_clock::time_point deadline)
      ABSL_LOCKS_EXCLUDED(mu_);
  // Waits until `deadline`; false at once when closed.
  bool SleepUntil(std::chrono::steady_clock::time_point deadline) ABSL_LOCKS_EXCLUDED(mu_);
  // Wakes every reader for good (the agent stops).
  void Close() ABSL_LOCKS_EXCLUDED(mu_);
  bool closed() const ABSL_LOCKS_EXCLUDED(mu_);

 private:
  mutable Mutex mu_;
  CondVar changed_;
  std::optional<SequencedFrame> newest_ ABSL_GUARDED_BY(mu_);
  bool closed_ ABSL_GUARDED_BY(mu_) = false;
};

struct LocalPoseOptions {
  // HOST:PORT where HOST is 127.0.0.1, ::1 (as [::1]) or localhost; port 0 picks a free one.
  // emotion-agent's default is client::kDefaultLocalPoseAddress (emotion/client/local_pose.h).
  std::string listen;
  // The agent's log-in token now (the token file: nullopt after a logout). Callers prove they
  // hold it; a stream ends within a second once it is gone or another.
  std::function<std::optional<std::string>()> token;
  // The session the agent uploads to now (0: none yet), sent with each frame.
  std::function<std::int64_t()> session_id;
  // Streams at once; one more is refused with RESOURCE_EXHAUSTED.
  int max_streams = 4;
};

class LocalPoseServer {
 public:
  // Listens on `options.listen` and serves `tap`, which must outlive the server. Fails on an
  // address that is not loopback and when the port cannot be bound (naming it).
  static Result<std::unique_ptr<LocalPoseServer>> Start(LocalPoseOptions options, PoseTap& tap);
  ~LocalPoseServer();  // ends every stream (within a frame's time) and stops listening
  int port() const;

  class Impl;

 private:
  explicit LocalPoseServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace emotion::agent

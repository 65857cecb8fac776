// The upload to the session server: logs in with the player's token, finds the player's current
// session, opens the ingest stream, resumes after the server's durable sequence and sends every
// spooled frame in order; reconnects with backoff when anything fails. Runs on its own threads;
// the recorder never waits for it. docs/capture-agent.md, "Spool and resume".
#pragma once

#include <grpcpp/support/status.h>

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "capture-agent/pose/pose_assembler.h"
#include "capture-agent/sources/source.h"
#include "capture-agent/upload/spool.h"
#include "emotion/drift.h"

namespace grpc {
class ClientContext;
}

namespace emotion::agent {

// docs/benchmarks.md, "Batched streams": what this costs in latency and saves the server.
inline constexpr std::chrono::milliseconds kDefaultBatchInterval{40};

struct UploaderOptions {
  std::string server;  // host:port
  std::string token;
  std::string agent_id;
  SegmentSet worn = SegmentSet::All();  // told the server in the hello (docs/conventions.md §11)
  std::string ca_pem;  // not empty: TLS, trusting this CA (PEM), as emotion-agent --ca gives it
  // The log-in file the token came from (emotion/client/token_file.h). Not empty: after
  // the server refuses the token, the upload waits for a new one there (`emotionctl login`)
  // and goes on with it. Empty: a refused log-in stops the upload for good.
  std::string token_file;
  std::chrono::milliseconds token_file_poll{1000};
  std::chrono::milliseconds min_backoff{200};
  std::chrono::milliseconds max_backoff{5000};
  std::chrono::milliseconds no_session_poll{2000};  // while the player has no session
  // Frames go to the server together, in one message, every batch interval: what the spool holds
  // then (a spool that is behind goes at once, in full messages of v1::kMaxBatchFrames). 0: each
  // frame in a message of its own as it comes, as to a server that does not take batches (before
  // 0.2).
  std::chrono::milliseconds batch_interval{kDefaultBatchInterval};
};

// After the server refused the log-in the upload stops (recording goes on): for good in
// kRefused, until the token file holds a new token in kAwaitingLogIn.
enum class LinkState { kConnecting, kNoSession, kStreaming, kBackingOff, kRefused, kAwaitingLogIn };
const char* LinkStateName(LinkState s);

// The frame an INVALID_ARGUMENT from the ingest stream refused for good: the status's FrameRefused
// detail (emotion/v1/refusal.h), which a 0.5 server sends. A server before 0.5 sends none; its
// messages about a frame begin "frame N: ..." or "frame sequence N ..." and nothing else names
// one, so for those the sequence comes from the message (RefusedFrameSequence).
std::optional<std::uint64_t> RefusedFrameOf(const grpc::Status& status);
std::optional<std::uint64_t> RefusedFrameSequence(const std::string& message);

struct CalibrationCommand {
  bool heading_only = false;
  double countdown_s = 0;
};

class Uploader {
 public:
  struct Callbacks {
    std::function<void(const CoachEvent&)> coach;                // milestone events
    std::function<void(const CalibrationCommand&)> calibration;  // requests from the client
    std::function<void(const std::string&)> notice;
    // The stream is ready; the server's newest frame has this sensor time, which new frames
    // must not go back before (it matters only when the spool was replaced).
    std::function<void(double last_sensor_time_s)> attached;
    // The sensor report to send with the stream once a second (may be empty).
    std::function<std::vector<SensorStatus>()> sensors;
    // A drift correction from a passed milestone hold: turns about world Z per segment, in
    // canonical order, each checked finite and within v1::kMaxHeadingTurnDeg (emotion/v1/codec.h);
    // the server bounds every one so, and the agent refuses more.
    std::function<void(const HeadingCorrection&)> drift;
  };

  Uploader(UploaderOptions options, Spool& spool, Callbacks callbacks);
  ~Uploader();
  void Start();
  void Stop();

  LinkState state() const { return state_; }
  std::int64_t session_id() const { return session_id_; }
  std::uint64_t sent() const { return sent_; }  // highest sequence written to the stream
  // Ingest messages with frames written, this run: with batching far fewer than frames.
  std::uint64_t frame_messages() const { return frame_messages_; }
  // Frames the server refused as invalid and that were skipped, this run.
  std::uint64_t refused_frames() const { return refused_frames_; }

  struct Impl;
  static constexpr std::uint64_t kRefusalsSaid = 20;

 private:
  struct Connection;  // Run's loop: find the session, stream, decide what the call's end means
  struct Call;        // one ingest call: the hello, the reader of replies, the sender
  void Run();
  // After the server refused frame `sequence` for good: skips it in the spool. False when it
  // could not be skipped (then the stream is retried with backoff like any other failure).
  bool SkipRefused(std::uint64_t sequence, const std::string& why);
  // Says a thing once, not on every retry of the same failure.
  void Notice(const std::string& text);
  void Wait(std::chrono::milliseconds d);  // until `d` has passed or Stop
  // Sets the call that Stop cancels (nullptr: none); false, setting nothing, once stopping.
  bool SetActive(grpc::ClientContext* ctx);

  UploaderOptions options_;
  Spool& spool_;
  Callbacks callbacks_;
  std::unique_ptr<Impl> impl_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<LinkState> state_{LinkState::kConnecting};
  std::atomic<std::int64_t> session_id_{0};
  std::atomic<std::uint64_t> sent_{0};
  std::atomic<std::uint64_t> frame_messages_{0};
  std::atomic<std::uint64_t> refused_frames_{0};
};

}  // namespace emotion::agent

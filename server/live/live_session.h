// One session while it runs: the coach's gated playback (live mode) driven by the player's
// frames, and what the take has recorded so far: its info (with the gate's records) and only the
// newest frames. The frames themselves are the store's once durable, so a session's memory does
// not grow with its length (docs/server.md, "Memory"); the feedback at the end reads them back.
// Plain domain code: no gRPC, no SQLite; the SessionHub feeds it frames and sends what each step
// produced to the agent and the watchers. Not thread-safe; the hub holds a lock around every call.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "emotion/drift.h"
#include "emotion/feedback.h"
#include "emotion/playback.h"
#include "emotion/routine.h"
#include "server/model/api_status.h"
#include "server/model/model.h"
#include "server/store/store.h"

namespace emotion::server {

// A routine as stored (its file and its expert take), parsed. Stored bytes that fail to parse are
// an internal error: they were checked when they went in.
struct ParsedRoutine {
  Routine routine;
  std::shared_ptr<const Take> expert;  // shared by every session of the routine
};
ApiResult<ParsedRoutine> ParseStoredRoutine(const RoutineRecord& record);

// The feedback on a finished live take, as stored: rated with the take's gate records
// (FeedbackOptionsFor), which go with it. FAILED_PRECONDITION when the take gives none.
ApiResult<FeedbackRecord> ComputeFinalFeedback(const Take& expert, const Take& player);

// What one accepted frame produced.
struct LiveStep {
  bool duplicate = false;         // already received before this stream: ignored
  std::size_t expert_frame = 0;   // live mode: where the expert is
  bool has_expert = false;        // the expert moved since the last step
  bool gate_due = false;          // a gate update is due (changed, or kGateInterval passed)
  std::optional<GateState> gate;  // live mode, while the expert waits
  bool gate_changed = false;      // milestone or all_within differs from the last gate sent
  std::vector<CoachEvent> events;
  bool finished = false;               // this frame finished the routine
  std::uint32_t milestone_marker = 0;  // stored with the frame: a milestone completed on it
  // A passed hold re-estimated the sensors' heading drift (docs/coach.md, "Drift"): the agent
  // applies this from its next frame on. Only when some segment's turn is worth sending.
  std::optional<HeadingCorrection> heading_correction;
  std::uint32_t correction_milestone = 0;
};

class LiveSession {
 public:
  // Gate updates that change nothing but the numbers go to watchers at most this often; a
  // change of milestone or of all_within always goes at once.
  static constexpr double kGateInterval = 0.05;

  static ApiResult<std::unique_ptr<LiveSession>> Create(const SessionRecord& record,
                                                        const Routine& routine,
                                                        std::shared_ptr<const Take> expert);
  // Frames already durable (a session loaded again), in order and in as many calls as the
  // caller likes, before the first Accept: replayed through the coach so the playback continues
  // where it stopped.
  ApiStatus Replay(std::span<const StoredFrame> stored);

  // Sequences are stored as SQLite's signed 64-bit integers: larger ones are refused, not stored
  // as negative numbers (which would sort before every frame and compact them away).
  static constexpr std::uint64_t kMaxSequence = 0x7FFF'FFFF'FFFF'FFFFull;
  // Turns smaller than this in every segment are not sent to the agent.
  static constexpr double kLeastCorrectionDeg = 0.05;
  // The newest frames kept, for the drift estimate over a hold (docs/coach.md §7): those of the
  // last kRecentSeconds, and never more than kMaxRecentFrames (a second at 2 kHz), about 0.7 MB.
  static constexpr double kRecentSeconds = 10.0;
  static constexpr std::size_t kMaxRecentFrames = 2000;

  // A new agent stream starts: sequences must increase again from here on, and any at or below
  // the last one received are duplicates.
  void BeginStream();
  // Checks the frame's sequence and time against what came before (INVALID_ARGUMENT for a
  // decreasing or zero sequence within the stream, or a time before the previous frame's), then
  // runs it through the coach and records it.
  ApiResult<LiveStep> Accept(std::uint64_t sequence, Frame frame);

  // The segments the player wears (docs/conventions.md §11), before the first frame: the gate
  // weighs only those the expert wore too. FAILED_PRECONDITION after a frame, or when a milestone
  // of the routine weighs none of them (nothing changes then).
  ApiStatus SetWorn(SegmentSet worn);

  const SessionRecord& record() const { return record_; }
  SessionRecord& record() { return record_; }
  const Take& expert() const { return *expert_; }
  const std::shared_ptr<const Take>& shared_expert() const { return expert_; }
  // The player's take's info; in live mode its gate holds a record of every milestone completed
  // (also after the session was loaded again: the stored frames are replayed).
  const TakeInfo& info() const { return info_; }
  // The take's frames: the record's count, which a session loaded again brings from the store
  // (its replayed frames are in it) and Accept raises by each new frame. Then the newest frame
  // as it is stored (its milestone marker set), and how many the session holds now (at most
  // kMaxRecentFrames).
  std::uint64_t frame_count() const { return record_.frame_count; }
  const Frame& last_frame() const { return recent_.back(); }
  std::size_t frames_held() const { return recent_.size(); }
  std::uint64_t last_sequence() const { return last_sequence_; }
  double last_time_s() const { return last_time_s_; }
  bool finished() const { return finished_; }
  std::uint32_t completed() const { return completed_; }

 private:
  LiveSession() = default;
  ApiResult<LiveStep> Step(std::uint64_t sequence, Frame frame);
  // The drift correction from the hold that `completed` ended (on `frame`, not yet recorded).
  std::optional<HeadingCorrection> EstimateDrift(const CoachEvent& completed, const Frame& frame);
  // What the gate did at the milestone `completed` ended, on the playback step that ended it.
  GateRecord GateRecordOf(const CoachEvent& completed, const PlaybackStep& step) const;

  SessionRecord record_;
  // Heap-held, so the playback's references stay valid when this object moves.
  std::unique_ptr<Routine> routine_;
  std::shared_ptr<const Take> expert_;
  std::optional<GatedPlayback> playback_;
  TakeInfo info_;
  std::deque<Frame> recent_;  // the newest frames (kRecentSeconds)
  std::vector<std::size_t> expert_milestone_frames_;
  std::optional<HeadingDriftEstimator> drift_;  // from the first frame on
  std::uint64_t last_sequence_ = 0;             // highest received, over all streams
  std::uint64_t stream_sequence_ = 0;  // highest seen on the current stream (duplicates too)
  double last_time_s_ = 0;
  bool any_frame_ = false;
  bool finished_ = false;
  std::uint32_t completed_ = 0;
  std::optional<std::pair<std::uint32_t, bool>> last_gate_;  // milestone, all_within
  std::optional<std::size_t> last_expert_frame_;
  double last_gate_time_s_ = -1e9;
};

}  // namespace emotion::server

// What flows through a live session, as domain values: the frames an agent sends in, and what the
// session sends out to its agent and its watchers. The hub (session_hub.h) takes and makes only
// these; the service edge (server/rpc/stream_codec.h) turns them into emotion.v1 messages and back,
// so the wire's shape (one frame a message or a batch, one event a frame or one at the watcher's
// rate) is decided in one place.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "emotion/drift.h"
#include "emotion/gate.h"
#include "emotion/playback.h"
#include "emotion/sensor_status.h"
#include "emotion/take.h"
#include "server/model/model.h"

namespace emotion::server {

// A frame from the agent, checked (emotion/v1/codec.h, FrameFromProto): ten unit quaternions and a
// finite sensor time. Its order in the session is LiveSession::Accept's business.
struct IncomingFrame {
  std::uint64_t sequence = 0;
  Frame frame;
};

// The sensors' links as the agent reports them, checked (v1::SensorReportFromProto).
using SensorReport = std::vector<SensorStatus>;

// ---- To the watchers ----

// What one accepted frame produced: the player's frame as stored, the expert's where it moved,
// and the gate's state while the expert waits (when an update was due).
struct FrameUpdate {
  std::uint64_t player_sequence = 0;
  Frame player;
  std::optional<std::size_t> expert_index;  // into the expert take
  Frame expert;                             // when expert_index is set
  std::optional<GateState> gate;
  // The milestone or all_within differs from the gate sent before: never dropped or coalesced
  // away (a watcher's queue treats the update as essential).
  bool gate_changed = false;
};

struct FeedbackReady {
  std::string json;  // docs/coach.md
};

// One event of a session, built once and shared, unchanged, by every watcher's queue.
struct SessionEvent {
  double session_time_s = 0;
  std::variant<SessionRecord, FrameUpdate, CoachEvent, SensorReport, FeedbackReady> body;

  const FrameUpdate* frame() const { return std::get_if<FrameUpdate>(&body); }
};
using SessionEventPtr = std::shared_ptr<const SessionEvent>;

// ---- To the agent ----

// The answer to the agent's hello: where to resume.
struct IngestReadyInfo {
  std::uint64_t durable_sequence = 0;
  double last_sensor_time_s = 0;
  SessionRecord session;
};

struct DriftCorrection {
  HeadingCorrection turns;      // degrees about world Z, canonical segment order
  std::uint32_t milestone = 0;  // the hold they were measured in
};

// A client's request that the agent calibrate, checked (kind known, countdown 0..60 s).
struct CalibrationOrder {
  std::int64_t session_id = 0;
  bool heading_only = false;  // a heading reset; else a full reset
  float countdown_s = 0;
};

using AgentReply = std::variant<IngestReadyInfo, CoachEvent, DriftCorrection, CalibrationOrder>;

}  // namespace emotion::server

// The live streams' messages at the service edge: what comes in from an agent or a watcher is
// checked and turned into domain values (session_events.h) here, and what the hub sends out is
// encoded here, batched or not. The hub never sees an emotion.v1 stream message.
#pragma once

#include <cstddef>
#include <vector>

#include "emotion/v1/sessions.pb.h"
#include "emotion/v1/stream_limits.h"
#include "server/live/channels.h"
#include "server/live/session_events.h"
#include "server/model/api_status.h"

namespace emotion::server {

using v1::kMaxBatchFrames;  // the most frames one ingest message may carry

// The frames of an ingest message (one frame, or a batch), checked one by one. On an error the
// frames before the bad one are in `out`: they are taken, as if each had come alone, and the
// stream then ends with the error, which names the bad frame's sequence; `*refused` is set to it
// when the error is that frame's own (not the message's, as a batch too large).
ApiStatus DecodeFrames(const v1::IngestMessage& message, std::vector<IncomingFrame>* out,
                       std::uint64_t* refused = nullptr);

ApiResult<CalibrationOrder> DecodeCalibration(const v1::CalibrationRequest& request);

// A rate from 0 to 1000 events a second.
ApiResult<WatchPreferences> DecodeWatchPreferences(const v1::WatchRequest& request);

// What the agent's stream writes next.
void Encode(const AgentMessage& message, v1::IngestReply* out);

// One watch message from what the queue gave: `out` is cleared first (its memory is kept for the
// next message). The newest frame update of a run gives the player's frame, and the newest that
// has them the expert's frame and the gate; with every_frame the earlier player frames too;
// with without_player no player frame at all.
void Encode(const WatchOut& batch, const WatchPreferences& preferences, v1::WatchEvent* out);

// One event on its own (a playback's, or a finished session's).
void Encode(const SessionEvent& event, v1::WatchEvent* out);

}  // namespace emotion::server

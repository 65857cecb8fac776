#include "server/rpc/stream_codec.h"

#include <cmath>
#include <string>

#include "emotion/v1/codec.h"
#include "server/rpc/proto_convert.h"

namespace emotion::server {

namespace {

constexpr double kMaxWatchRateHz = 1000;

ApiStatus DecodeOne(const v1::PoseFrame& proto, std::vector<IncomingFrame>* out,
                    std::uint64_t* refused) {
  auto frame = v1::FrameFromProto(proto);
  if (!frame.ok()) {
    if (refused) *refused = proto.sequence();
    return frame.status();
  }
  out->push_back({proto.sequence(), std::move(*frame)});
  return ApiStatus::Ok();
}

template <typename... F>
struct Overloaded : F... {
  using F::operator()...;
};
template <typename... F>
Overloaded(F...) -> Overloaded<F...>;

void EncodeBody(const SessionEvent& event, v1::WatchEvent* out) {
  out->set_session_time_s(event.session_time_s);
  std::visit(Overloaded{
                 [&](const SessionRecord& r) { ToProto(r, out->mutable_session()); },
                 [&](const FrameUpdate& f) {
                   v1::ToProto(f.player_sequence, f.player, out->mutable_player());
                   if (f.expert_index)
                     v1::ToProto(*f.expert_index + 1, f.expert, out->mutable_expert());
                   if (f.gate) v1::ToProto(*f.gate, out->mutable_gate());
                 },
                 [&](const CoachEvent& e) { v1::ToProto(e, out->mutable_milestone()); },
                 [&](const SensorReport& s) { v1::ToProto(s, out->mutable_sensors()); },
                 [&](const FeedbackReady& f) { out->set_feedback_json(f.json); },
             },
             event.body);
}

}  // namespace

ApiStatus DecodeFrames(const v1::IngestMessage& message, std::vector<IncomingFrame>* out,
                       std::uint64_t* refused) {
  out->clear();
  if (message.has_frame()) return DecodeOne(message.frame(), out, refused);
  const auto& frames = message.frames().frames();
  if (static_cast<std::size_t>(frames.size()) > kMaxBatchFrames) {
    return ApiStatus::InvalidArgument("a frame batch holds at most " +
                                      std::to_string(kMaxBatchFrames) + " frames; this one has " +
                                      std::to_string(frames.size()));
  }
  out->reserve(static_cast<std::size_t>(frames.size()));
  for (const v1::PoseFrame& f : frames) {
    if (ApiStatus s = DecodeOne(f, out, refused); !s.ok()) return s;
  }
  return ApiStatus::Ok();
}

ApiResult<CalibrationOrder> DecodeCalibration(const v1::CalibrationRequest& req) {
  if (req.kind() != v1::CALIBRATION_KIND_FULL_RESET &&
      req.kind() != v1::CALIBRATION_KIND_HEADING_RESET) {
    return ApiStatus::InvalidArgument("kind must be full reset or heading reset");
  }
  if (!std::isfinite(req.countdown_s()) || req.countdown_s() < 0 || req.countdown_s() > 60) {
    return ApiStatus::InvalidArgument("countdown_s must be between 0 and 60 seconds");
  }
  return CalibrationOrder{req.session_id(), req.kind() == v1::CALIBRATION_KIND_HEADING_RESET,
                          req.countdown_s()};
}

ApiResult<WatchPreferences> DecodeWatchPreferences(const v1::WatchRequest& request) {
  const double rate = request.max_event_rate_hz();
  if (!std::isfinite(rate) || rate < 0 || rate > kMaxWatchRateHz) {
    return ApiStatus::InvalidArgument("max_event_rate_hz " + std::to_string(rate) +
                                      " is not from 0 (every frame) to 1000");
  }
  return WatchPreferences{rate, request.every_frame(), request.without_player()};
}

void Encode(const AgentMessage& message, v1::IngestReply* out) {
  out->Clear();
  if (const auto* ack = std::get_if<DurableAck>(&message)) {
    out->mutable_ack()->set_durable_sequence(ack->durable_sequence);
    return;
  }
  std::visit(Overloaded{
                 [&](const IngestReadyInfo& r) {
                   v1::IngestReady* ready = out->mutable_ready();
                   ready->set_durable_sequence(r.durable_sequence);
                   ready->set_last_sensor_time_s(r.last_sensor_time_s);
                   ready->set_accepts_batches(true);
                   ToProto(r.session, ready->mutable_session());
                 },
                 [&](const CoachEvent& e) { v1::ToProto(e, out->mutable_milestone()); },
                 [&](const DriftCorrection& d) {
                   v1::ToProto(d.turns, d.milestone, out->mutable_heading_correction());
                 },
                 [&](const CalibrationOrder& c) {
                   v1::CalibrationRequest* r = out->mutable_calibration();
                   r->set_session_id(c.session_id);
                   r->set_kind(c.heading_only ? v1::CALIBRATION_KIND_HEADING_RESET
                                              : v1::CALIBRATION_KIND_FULL_RESET);
                   r->set_countdown_s(c.countdown_s);
                 },
             },
             std::get<AgentReply>(message));
}

void Encode(const SessionEvent& event, v1::WatchEvent* out) {
  out->Clear();
  EncodeBody(event, out);
}

void Encode(const WatchOut& batch, const WatchPreferences& preferences, v1::WatchEvent* out) {
  out->Clear();
  out->set_frames_dropped(batch.frames_dropped);
  if (batch.body) {
    EncodeBody(*batch.body, out);
    return;
  }
  if (batch.frames.empty()) return;
  const SessionEvent& newest = *batch.frames.back();
  const FrameUpdate& last = *newest.frame();
  out->set_session_time_s(newest.session_time_s);
  if (!preferences.without_player)
    v1::ToProto(last.player_sequence, last.player, out->mutable_player());
  bool expert = false;
  bool gate = false;
  for (auto it = batch.frames.rbegin(); it != batch.frames.rend() && !(expert && gate); ++it) {
    const FrameUpdate& f = *(*it)->frame();
    if (!expert && f.expert_index) {
      v1::ToProto(*f.expert_index + 1, f.expert, out->mutable_expert());
      expert = true;
    }
    if (!gate && f.gate) {
      v1::ToProto(*f.gate, out->mutable_gate());
      gate = true;
    }
  }
  if (preferences.every_frame && !preferences.without_player) {
    for (std::size_t i = 0; i + 1 < batch.frames.size(); ++i) {
      const FrameUpdate& f = *batch.frames[i]->frame();
      v1::ToProto(f.player_sequence, f.player, out->add_earlier_player());
    }
  }
}

}  // namespace emotion::server

#include "remote/recording.h"

#include "emotion/client/connection.h"
#include "remote/session_calls.h"

namespace emotion::render {
namespace {

class GrpcRecorder final : public ExpertRecorder {
 public:
  explicit GrpcRecorder(client::Connection connection) : connection_(std::move(connection)) {}

  Result<std::int64_t> Start(const std::string& routine_id) override {
    v1::StartSessionRequest req;
    req.set_routine_id(routine_id);
    req.set_kind(v1::SESSION_KIND_EXPERT_RECORDING);
    return StartSessionCall(connection_, req, "the recording did not start");
  }

  Status Stop(std::int64_t session_id) override {
    return EndSessionCall(connection_, session_id, "the recording did not stop");
  }

 private:
  client::Connection connection_;
};

}  // namespace

Result<std::unique_ptr<ExpertRecorder>> ExpertRecorder::Connect(const RemoteOptions& options) {
  Result<client::Connection> connection = ConnectFor(options);
  if (!connection.ok()) return connection.status();
  if (connection->token.empty())
    return Status::FailedPrecondition("not logged in: emotionctl login first");
  return std::unique_ptr<ExpertRecorder>(new GrpcRecorder(std::move(*connection)));
}

std::optional<std::int64_t> StepRecording(RecordingState& state, ExpertRecorder& recorder,
                                          const std::string& routine_id, double countdown_s,
                                          double now, std::optional<bool> press) {
  if (press == true && state.phase == RecordPhase::kIdle) {
    state.phase = RecordPhase::kCountdown;
    state.starts_at = now + countdown_s;
    state.result.clear();
  }
  if (press == false && state.phase == RecordPhase::kCountdown) {
    state.phase = RecordPhase::kIdle;  // stopped before it began: nothing was recorded
    state.result = "recording cancelled";
    return std::nullopt;
  }
  if (press == false && state.phase == RecordPhase::kRecording) {
    const Status s = recorder.Stop(state.session_id);
    state.phase = RecordPhase::kIdle;
    state.result = s.ok() ? "recorded as session " + std::to_string(state.session_id) +
                                ": emotionctl session export " + std::to_string(state.session_id) +
                                " --format take -o expert.take, then routine author"
                          : s.message();
    return std::nullopt;
  }
  if (state.phase == RecordPhase::kCountdown && now >= state.starts_at) {
    Result<std::int64_t> id = recorder.Start(routine_id);
    if (!id.ok()) {
      state.phase = RecordPhase::kIdle;
      state.result = id.status().message();
      return std::nullopt;
    }
    state.phase = RecordPhase::kRecording;
    state.session_id = *id;
    state.result = "recording session " + std::to_string(*id) + " of " + routine_id;
    return *id;
  }
  return std::nullopt;
}

}  // namespace emotion::render

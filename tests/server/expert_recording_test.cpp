// Expert recordings through the real server (docs/server.md, "Expert recordings"): a therapist
// records a take wearing the sensors, as a patient's agent would stream one; it is stored like
// every take, listed for its author, exported, and hidden from everyone else but admins.
#include <catch2/catch.hpp>

#include "emotion/routine.h"
#include "emotion/take_file.h"
#include "server_fixture.h"
#include "test_agent.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;
using grpc::StatusCode;

grpc::Status StartRecording(TestServer& server, const std::string& token, v1::Session* out,
                            v1::SessionMode mode = v1::SESSION_MODE_UNSPECIFIED,
                            std::int64_t patient_id = 0) {
  v1::StartSessionRequest req;
  req.set_routine_id("sun-salutation");
  req.set_kind(v1::SESSION_KIND_EXPERT_RECORDING);
  req.set_mode(mode);
  req.set_patient_id(patient_id);
  auto ctx = Ctx(token);
  return server.sessions()->StartSession(ctx.get(), req, out);
}

TEST_CASE("expert recording: a therapist records a take with the agent, and it is theirs") {
  TestServer server;
  const std::int64_t therapist = server.CreateAccount("ther", v1::ROLE_THERAPIST);
  const std::int64_t patient = server.CreateAccount("pat", v1::ROLE_PLAYER);
  server.CreateAccount("other", v1::ROLE_THERAPIST);
  server.Assign(therapist, patient);
  const std::string token = server.Login("ther");

  v1::Session recording;
  const grpc::Status started = StartRecording(server, token, &recording);
  INFO(started.error_message());
  REQUIRE(started.ok());
  CHECK(recording.kind() == v1::SESSION_KIND_EXPERT_RECORDING);
  CHECK(recording.mode() == v1::SESSION_MODE_CALIBRATE);
  CHECK(recording.patient_id() == therapist);

  // The therapist's agent finds it as a patient's finds theirs, and streams the expert take.
  auto sessions = server.sessions();
  v1::GetCurrentSessionRequest current_req;
  v1::Session current;
  auto ctx = Ctx(token);
  REQUIRE(sessions->GetCurrentSession(ctx.get(), current_req, &current).ok());
  CHECK(current.id() == recording.id());
  const Take expert = MakeExpertTake(*BuiltinRoutine("sun-salutation"));
  {
    TestAgent agent(*sessions, token, recording.id());
    REQUIRE(agent.ready());
    for (std::size_t i = 0; i < 500; ++i) {
      v1::PoseFrame frame;
      frame.set_sequence(i + 1);
      frame.set_sensor_time_s(expert.frames[i].time_s);
      for (const Quat& q : expert.frames[i].pose) {
        v1::Quaternion* out = frame.add_segments();
        out->set_w(static_cast<float>(q.w));
        out->set_x(static_cast<float>(q.x));
        out->set_y(static_cast<float>(q.y));
        out->set_z(static_cast<float>(q.z));
      }
      REQUIRE(agent.Send(frame));
    }
    REQUIRE(agent.WaitForAck(500, 10s));
    // No gate: nothing about milestones comes back.
    CHECK(agent.milestones().empty());
    REQUIRE(agent.Finish().ok());
  }
  v1::EndSessionRequest end;
  end.set_session_id(recording.id());
  v1::Session ended;
  ctx = Ctx(token);
  REQUIRE(sessions->EndSession(ctx.get(), end, &ended).ok());
  CHECK(ended.state() == v1::SESSION_STATE_ENDED);
  CHECK(ended.frame_count() == 500);

  // Listed for its author; exported as a take of the routine by an expert.
  auto history = server.history();
  v1::ListSessionsRequest list;
  v1::ListSessionsResponse listed;
  ctx = Ctx(token);
  REQUIRE(history->ListSessions(ctx.get(), list, &listed).ok());
  REQUIRE(listed.sessions_size() == 1);
  CHECK(listed.sessions(0).kind() == v1::SESSION_KIND_EXPERT_RECORDING);
  v1::ExportTakeRequest req;
  req.set_session_id(recording.id());
  req.set_format("take");
  v1::ExportTakeResponse exported;
  ctx = Ctx(token);
  REQUIRE(history->ExportTake(ctx.get(), req, &exported).ok());
  auto take = DecodeTake(exported.content());
  REQUIRE(take.ok());
  CHECK(take->frames.size() == 500);
  CHECK(take->info.routine == "sun-salutation");
  CHECK(take->info.player == "expert-" + std::to_string(therapist));
  CHECK(take->info.recorded_at == UtcIso8601(recording.started_unix()));
  // Exported again an hour later: the same bytes (the take says when it was recorded, not when
  // it was exported).
  server.clock().now += 3600;
  v1::ExportTakeResponse again;
  ctx = Ctx(token);
  REQUIRE(history->ExportTake(ctx.get(), req, &again).ok());
  CHECK(again.content() == exported.content());

  // Another therapist does not see it; an admin does; the patient's list does not hold it.
  v1::GetSessionRequest get;
  get.set_session_id(recording.id());
  v1::Session seen;
  ctx = Ctx(server.Login("other"));
  CHECK(history->GetSession(ctx.get(), get, &seen).error_code() == StatusCode::NOT_FOUND);
  ctx = Ctx(server.admin_token());
  CHECK(history->GetSession(ctx.get(), get, &seen).ok());
  list.set_patient_id(patient);
  ctx = Ctx(token);
  REQUIRE(history->ListSessions(ctx.get(), list, &listed).ok());
  CHECK(listed.sessions_size() == 0);
}

TEST_CASE("expert recording: players, other people's recordings and other modes are refused") {
  TestServer server;
  const std::int64_t patient = server.CreateAccount("pat", v1::ROLE_PLAYER);
  const std::int64_t therapist = server.CreateAccount("ther", v1::ROLE_THERAPIST);
  server.Assign(therapist, patient);
  v1::Session session;
  grpc::Status s = StartRecording(server, server.Login("pat"), &session);
  CHECK(s.error_code() == StatusCode::PERMISSION_DENIED);
  CHECK(s.error_message() == "a player records no expert takes; a therapist or an admin does");
  const std::string token = server.Login("ther");
  s = StartRecording(server, token, &session, v1::SESSION_MODE_CALIBRATE, patient);
  CHECK(s.error_code() == StatusCode::PERMISSION_DENIED);
  CHECK(s.error_message() == "an expert recording is of the caller: leave patient_id 0");
  s = StartRecording(server, token, &session, v1::SESSION_MODE_LIVE);
  CHECK(s.error_code() == StatusCode::INVALID_ARGUMENT);
  CHECK(s.error_message() ==
        "an expert recording runs in calibrate mode: the expert is the one recorded");
  v1::StartSessionRequest bad;
  bad.set_routine_id("sun-salutation");
  bad.set_kind(static_cast<v1::SessionKind>(7));
  auto ctx = Ctx(token);
  CHECK(server.sessions()->StartSession(ctx.get(), bad, &session).error_code() ==
        StatusCode::INVALID_ARGUMENT);
  // An admin records too.
  CHECK(StartRecording(server, server.admin_token(), &session).ok());
}

}  // namespace
}  // namespace emotion::testing

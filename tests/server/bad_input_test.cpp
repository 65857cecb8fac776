// Every bad input of the issue is refused with INVALID_ARGUMENT and a message saying what was
// wrong (or the specific code where one applies), and the server carries on. A frame refused for
// good is named in the status's detail too (emotion/v1/refusal.h), for the agent to skip.
#include <catch2/catch.hpp>
#include <cmath>
#include <functional>
#include <limits>

#include "emotion/v1/refusal.h"
#include "server_fixture.h"
#include "test_agent.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;
using grpc::StatusCode;

struct Patient {
  TestServer server;
  std::int64_t id = 0;
  std::string token;
  Patient() {
    id = server.CreateAccount("pat", v1::ROLE_PLAYER);
    token = server.Login("pat");
  }
  std::int64_t NewSession() {
    v1::StartSessionRequest req;
    req.set_routine_id("sun-salutation");
    req.set_mode(v1::SESSION_MODE_LIVE);
    v1::Session s;
    auto ctx = Ctx(token);
    REQUIRE(server.sessions()->StartSession(ctx.get(), req, &s).ok());
    return s.id();
  }
};

struct BadFrame {
  const char* what;
  std::function<void(v1::PoseFrame&)> spoil;
  const char* message;  // must appear in the error
};

TEST_CASE("bad input: frames the ingest stream refuses") {
  Patient p;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<BadFrame> cases = {
      {"NaN quaternion", [&](v1::PoseFrame& f) { f.mutable_segments(3)->set_x(nan); }, "forearm_l"},
      {"infinite quaternion", [&](v1::PoseFrame& f) { f.mutable_segments(0)->set_w(inf); },
       "pelvis"},
      {"zero quaternion", [](v1::PoseFrame& f) { f.mutable_segments(1)->set_w(0); }, "chest"},
      {"non-unit quaternion", [](v1::PoseFrame& f) { f.mutable_segments(9)->set_w(0.9f); },
       "shank_r"},
      {"nine segments", [](v1::PoseFrame& f) { f.mutable_segments()->RemoveLast(); }, "exactly 10"},
      {"eleven segments", [](v1::PoseFrame& f) { f.add_segments()->set_w(1); }, "exactly 10"},
      {"decreasing time", [](v1::PoseFrame& f) { f.set_sensor_time_s(0.5); }, "before"},
      {"NaN time", [&](v1::PoseFrame& f) { f.set_sensor_time_s(std::nan("")); }, "sensor time"},
      {"negative time", [](v1::PoseFrame& f) { f.set_sensor_time_s(-1); }, "sensor time"},
      {"time past the limit", [](v1::PoseFrame& f) { f.set_sensor_time_s(2e6); },
       "from 0 to 1000000"},
      {"decreasing sequence", [](v1::PoseFrame& f) { f.set_sequence(1); }, "must increase"},
      {"sequence zero", [](v1::PoseFrame& f) { f.set_sequence(0); }, "sequence 0"},
  };
  // What the detail names: the bad frame's own sequence (3, or 1 for the one going back); a
  // sequence 0 names no frame, so there is no detail.
  const auto refused = [](const BadFrame& c) -> std::optional<std::uint64_t> {
    const std::string what = c.what;
    if (what == "sequence zero") return std::nullopt;
    return what == "decreasing sequence" ? 1 : 3;
  };
  for (const BadFrame& c : cases) {
    INFO(c.what);
    const std::int64_t session = p.NewSession();
    auto stub = p.server.sessions();
    TestAgent agent(*stub, p.token, session);
    REQUIRE(agent.ready());
    REQUIRE(agent.Send(IdentityFrame(1, 1.0)));
    REQUIRE(agent.Send(IdentityFrame(2, 1.01)));
    REQUIRE(agent.WaitForAck(2, 10s));
    v1::PoseFrame bad = IdentityFrame(3, 1.02);
    c.spoil(bad);
    agent.Send(bad);
    const grpc::Status s = agent.WaitForEnd(10s);
    CHECK(s.error_code() == StatusCode::INVALID_ARGUMENT);
    INFO(s.error_message());
    CHECK(s.error_message().find(c.message) != std::string::npos);
    CHECK(v1::RefusedFrame(s) == refused(c));
    // The good frames before it are kept, and the session can be resumed after them.
    TestAgent again(*stub, p.token, session);
    REQUIRE(again.ready());
    CHECK(again.ready_message().durable_sequence() == 2);
    CHECK(again.ready_message().session().state() == v1::SESSION_STATE_ACTIVE);
  }
}

TEST_CASE("bad input: sensor reports the ingest stream refuses") {
  Patient p;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  struct BadReport {
    const char* what;
    std::function<void(v1::SensorStatusReport&)> spoil;
    const char* message;
  };
  const std::vector<BadReport> cases = {
      {"65 sensors",
       [](v1::SensorStatusReport& r) {
         for (int i = 0; i < 64; ++i) r.add_sensors()->set_segment("pelvis");
       },
       "at most 64 sensors"},
      {"a long sensor id",
       [](v1::SensorStatusReport& r) { r.mutable_sensors(0)->set_sensor(std::string(65, 'x')); },
       "entry 1: segment and sensor are at most 64 bytes"},
      {"a long segment name",
       [](v1::SensorStatusReport& r) { r.add_sensors()->set_segment(std::string(1 << 20, 'y')); },
       "entry 2: segment and sensor are at most 64 bytes"},
      {"NaN rate", [&](v1::SensorStatusReport& r) { r.mutable_sensors(0)->set_rate_hz(nan); },
       "rate_hz"},
      {"battery over full", [](v1::SensorStatusReport& r) { r.mutable_sensors(0)->set_battery(2); },
       "battery"},
      {"no segment's name", [](v1::SensorStatusReport& r) { r.add_sensors()->set_segment("tail"); },
       "entry 2: \"tail\" is no segment's name"},
  };
  for (const BadReport& c : cases) {
    INFO(c.what);
    const std::int64_t session = p.NewSession();
    auto stub = p.server.sessions();
    TestAgent agent(*stub, p.token, session);
    REQUIRE(agent.ready());
    v1::IngestMessage m;
    v1::SensorStatus* good = m.mutable_sensors()->add_sensors();
    good->set_segment("pelvis");
    good->set_sensor("00:11:22:33:44:55");
    good->set_rate_hz(100);
    good->set_battery(0.8f);
    REQUIRE(agent.SendMessage(m));  // a good report is taken
    REQUIRE(agent.Send(IdentityFrame(1, 1.0)));
    REQUIRE(agent.WaitForAck(1, 10s));
    c.spoil(*m.mutable_sensors());
    agent.SendMessage(m);
    const grpc::Status s = agent.WaitForEnd(10s);
    CHECK(s.error_code() == StatusCode::INVALID_ARGUMENT);
    INFO(s.error_message());
    CHECK(s.error_message().find(c.message) != std::string::npos);
  }
}

TEST_CASE("bad input: the ingest stream must start with hello and only once") {
  Patient p;
  const std::int64_t session = p.NewSession();
  auto stub = p.server.sessions();
  {
    auto ctx = Ctx(p.token);
    auto stream = stub->Ingest(ctx.get());
    v1::IngestMessage m;
    *m.mutable_frame() = IdentityFrame(1, 0);
    stream->Write(m);
    stream->WritesDone();
    v1::IngestReply r;
    while (stream->Read(&r)) {
    }
    const grpc::Status s = stream->Finish();
    CHECK(s.error_code() == StatusCode::INVALID_ARGUMENT);
    CHECK(s.error_message().find("hello") != std::string::npos);
  }
  TestAgent agent(*stub, p.token, session);
  REQUIRE(agent.ready());
  v1::IngestMessage hello;
  hello.mutable_hello()->set_session_id(session);
  agent.SendMessage(hello);
  CHECK(agent.WaitForEnd(10s).error_code() == StatusCode::INVALID_ARGUMENT);

  // A session id that does not exist.
  TestAgent nobody(*stub, p.token, 9999);
  CHECK_FALSE(nobody.ready());
  CHECK(nobody.Finish().error_code() == StatusCode::NOT_FOUND);
}

TEST_CASE("bad input: empty or oversized names and passwords and ids and messages") {
  Patient p;
  auto accounts = p.server.accounts();
  auto reg = [&](const std::string& name, const std::string& password) {
    v1::RegisterRequest req;
    req.set_name(name);
    req.set_password(password);
    req.set_role(v1::ROLE_PLAYER);
    v1::Account a;
    auto ctx = Ctx(p.server.admin_token());
    return accounts->Register(ctx.get(), req, &a);
  };
  grpc::Status s = reg("", kPassword);
  CHECK(s.error_code() == StatusCode::INVALID_ARGUMENT);
  CHECK(s.error_message() == "name is empty");
  CHECK(reg(std::string(65, 'a'), kPassword).error_code() == StatusCode::INVALID_ARGUMENT);
  CHECK(reg("with space", kPassword).error_code() == StatusCode::INVALID_ARGUMENT);
  CHECK(reg("shortpw", "short").error_code() == StatusCode::INVALID_ARGUMENT);
  CHECK(reg("longpw", std::string(257, 'x')).error_code() == StatusCode::INVALID_ARGUMENT);
  CHECK(reg("pat", kPassword).error_code() == StatusCode::ALREADY_EXISTS);
  {
    // A NUL byte is valid UTF-8 to protobuf, but no text the server keeps may hold one (the same
    // answer on both engines: PostgreSQL text cannot).
    v1::RegisterRequest req;
    req.set_name("nul");
    req.set_password(kPassword);
    req.set_role(v1::ROLE_PLAYER);
    req.set_display_name(std::string("Pa\0t", 4));
    v1::Account a;
    auto admin = Ctx(p.server.admin_token());
    s = accounts->Register(admin.get(), req, &a);
    CHECK(s.error_code() == StatusCode::INVALID_ARGUMENT);
    CHECK(s.error_message() == "display name holds a NUL byte");
  }

  v1::LoginRequest login;
  v1::LoginResponse resp;
  auto ctx = Ctx("");
  CHECK(accounts->Login(ctx.get(), login, &resp).error_code() == StatusCode::INVALID_ARGUMENT);

  auto sessions = p.server.sessions();
  v1::StartSessionRequest start;
  start.set_mode(v1::SESSION_MODE_LIVE);
  v1::Session session;
  ctx = Ctx(p.token);
  s = sessions->StartSession(ctx.get(), start, &session);
  CHECK(s.error_code() == StatusCode::INVALID_ARGUMENT);
  CHECK(s.error_message() == "routine_id is empty");
  start.set_routine_id("no-such-routine");
  ctx = Ctx(p.token);
  CHECK(sessions->StartSession(ctx.get(), start, &session).error_code() == StatusCode::NOT_FOUND);
  start.set_routine_id(std::string("sun\0salutation", 14));
  ctx = Ctx(p.token);
  s = sessions->StartSession(ctx.get(), start, &session);
  CHECK(s.error_code() == StatusCode::INVALID_ARGUMENT);
  CHECK(s.error_message() == "routine id holds a NUL byte");
  start.set_routine_id("sun-salutation");
  start.set_mode(v1::SESSION_MODE_UNSPECIFIED);
  ctx = Ctx(p.token);
  CHECK(sessions->StartSession(ctx.get(), start, &session).error_code() ==
        StatusCode::INVALID_ARGUMENT);

  auto history = p.server.history();
  v1::GetSessionRequest get;
  get.set_session_id(12345);
  ctx = Ctx(p.server.admin_token());
  CHECK(history->GetSession(ctx.get(), get, &session).error_code() == StatusCode::NOT_FOUND);

  auto routines = p.server.routines();
  v1::UploadRoutineRequest upload;
  v1::Routine routine;
  ctx = Ctx(p.server.admin_token());
  s = routines->UploadRoutine(ctx.get(), upload, &routine);
  CHECK(s.error_code() == StatusCode::INVALID_ARGUMENT);
  upload.set_routine_file("routine broken\nmilestone\n");
  ctx = Ctx(p.server.admin_token());
  s = routines->UploadRoutine(ctx.get(), upload, &routine);
  CHECK(s.error_code() == StatusCode::INVALID_ARGUMENT);
  CHECK(s.error_message().find("routine_file") != std::string::npos);
  // Bigger than a routine may be, but within the message limit: our check.
  upload.set_routine_file(std::string(2 << 20, '#'));
  ctx = Ctx(p.server.admin_token());
  s = routines->UploadRoutine(ctx.get(), upload, &routine);
  CHECK(s.error_code() == StatusCode::INVALID_ARGUMENT);
  CHECK(s.error_message().find("larger than") != std::string::npos);
  // A routine file of a few hundred bytes whose expert take would be far beyond what an uploaded
  // take may be: refused before anything is made.
  upload.set_routine_file(
      "routine long-one\nrate_hz 100\nmove_s 60\nhold_s 60\n"
      "milestone a\n  elbow_l flexion 10\nmilestone b\n  elbow_l flexion 20\n"
      "milestone c\n  elbow_l flexion 30\n");
  ctx = Ctx(p.server.admin_token());
  s = routines->UploadRoutine(ctx.get(), upload, &routine);
  CHECK(s.error_code() == StatusCode::INVALID_ARGUMENT);
  INFO(s.error_message());
  CHECK(s.error_message().find("the expert take this routine makes would be") != std::string::npos);
  // Bigger than any message may be: gRPC's limit.
  upload.set_routine_file(std::string(17 << 20, '#'));
  ctx = Ctx(p.server.admin_token());
  CHECK(routines->UploadRoutine(ctx.get(), upload, &routine).error_code() ==
        StatusCode::RESOURCE_EXHAUSTED);

  // The server is still there.
  v1::Account me;
  ctx = Ctx(p.token);
  CHECK(accounts->WhoAmI(ctx.get(), v1::WhoAmIRequest(), &me).ok());
}

}  // namespace
}  // namespace emotion::testing

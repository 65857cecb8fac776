// Several replicas on one database (docs/server.md, "Replicas"), in this process: a live session
// runs on the replica that holds its lease; a stream that reaches another one is sent to it; a
// replica that stops gives its sessions up at once; one that lost a lease stores no more of that
// session's frames; a session ended through one replica ends on its owner. On both engines (the
// server-pg run). Replicas that die, in processes of their own:
// tests/capture-agent/replicas_server_test.cpp.
#include <catch2/catch.hpp>
#include <chrono>
#include <thread>

#include "emotion/client/replica.h"
#include "server/storage/database.h"
#include "server/store/store.h"
#include "server_fixture.h"
#include "test_agent.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;

void Replica(server::ServerOptions& o) { o.advertise = "127.0.0.1:0"; }

// A second replica on the first one's database; on the first one's clock when asked.
std::unique_ptr<server::Server> SecondReplica(TestServer& first, bool same_clock = false) {
  server::ServerOptions options;
  options.listen = "127.0.0.1:0";
  options.advertise = "127.0.0.1:0";
  options.db_path = first.db_path();
  options.accounts.password_limits = server::PasswordLimits::Minimum();
  if (same_clock) options.clock = [&first] { return first.clock().now.load(); };
  auto started = server::Server::Start(options);
  REQUIRE(started.status().message() == "");
  return std::move(*started);
}

std::shared_ptr<grpc::Channel> ChannelTo(const server::Server& s) {
  return grpc::CreateChannel("127.0.0.1:" + std::to_string(s.port()),
                             grpc::InsecureChannelCredentials());
}

struct Ended {
  grpc::Status status;
  std::string replica;  // what the trailing metadata names
};

// Opens an ingest stream with hello and reads until the server ends it.
Ended IngestRefused(v1::Sessions::Stub& stub, const std::string& token, std::int64_t session) {
  auto ctx = Ctx(token, 10);
  auto stream = stub.Ingest(ctx.get());
  v1::IngestMessage hello;
  hello.mutable_hello()->set_session_id(session);
  v1::IngestReply reply;
  const bool ready = stream->Write(hello) && stream->Read(&reply) && reply.has_ready();
  CHECK_FALSE(ready);
  stream->WritesDone();
  while (stream->Read(&reply)) {
  }
  Ended out;
  out.status = stream->Finish();
  out.replica = client::ReplicaOf(*ctx, out.status);
  return out;
}

Ended WatchRefused(v1::Sessions::Stub& stub, const std::string& token, std::int64_t session) {
  auto ctx = Ctx(token, 10);
  v1::WatchRequest req;
  req.set_session_id(session);
  auto reader = stub.Watch(ctx.get(), req);
  v1::WatchEvent event;
  int events = 0;
  while (reader->Read(&event)) ++events;
  CHECK(events == 0);
  Ended out;
  out.status = reader->Finish();
  out.replica = client::ReplicaOf(*ctx, out.status);
  return out;
}

void SendFrames(TestAgent& agent, std::uint64_t first, std::uint64_t last) {
  for (std::uint64_t seq = first; seq <= last; ++seq) {
    REQUIRE(agent.Send(IdentityFrame(seq, 0.01 * static_cast<double>(seq))));
  }
}

// Two replicas, A (the fixture) and B, and a patient.
struct Group {
  TestServer a{Replica};
  std::unique_ptr<server::Server> b = SecondReplica(a);
  std::int64_t patient = a.CreateAccount("pat", v1::ROLE_PLAYER);
  std::string token = a.Login("pat");
  std::string a_address = "127.0.0.1:" + std::to_string(a.port());
  std::unique_ptr<v1::Sessions::Stub> at_a = a.sessions();
  std::unique_ptr<v1::Sessions::Stub> at_b = v1::Sessions::NewStub(ChannelTo(*b));

  // A new session of `mode` whose agent streams to A, which takes it; frames 1..frames acked.
  std::unique_ptr<TestAgent> StreamingToA(v1::SessionMode mode, std::uint64_t frames,
                                          v1::Session* session) {
    *session = a.StartSession(token, mode);
    auto agent = std::make_unique<TestAgent>(*at_a, token, session->id());
    REQUIRE(agent->ready());
    SendFrames(*agent, 1, frames);
    REQUIRE(agent->WaitForAck(frames, 10s));
    return agent;
  }
};

TEST_CASE("replicas: a stream for a session another replica runs ends UNAVAILABLE naming it") {
  Group g;
  v1::Session session;
  auto streaming = g.StreamingToA(v1::SESSION_MODE_LIVE, 20, &session);
  TestAgent& agent = *streaming;

  const Ended ingest = IngestRefused(*g.at_b, g.token, session.id());
  CHECK(ingest.status.error_code() == grpc::StatusCode::UNAVAILABLE);
  CHECK(ingest.status.error_message().find("runs on replica " + g.a_address) != std::string::npos);
  CHECK(ingest.replica == g.a_address);
  const Ended watch = WatchRefused(*g.at_b, g.token, session.id());
  CHECK(watch.status.error_code() == grpc::StatusCode::UNAVAILABLE);
  CHECK(watch.replica == g.a_address);
  CHECK(g.b->live_sessions() == 0);

  // Any replica answers the unary calls, from the database.
  auto ctx = Ctx(g.token);
  v1::GetSessionRequest req;
  req.set_session_id(session.id());
  v1::Session seen;
  REQUIRE(v1::History::NewStub(ChannelTo(*g.b))->GetSession(ctx.get(), req, &seen).ok());
  CHECK(seen.durable_sequence() == 20);
  // The owner's agent was not disturbed.
  SendFrames(agent, 21, 30);
  REQUIRE(agent.WaitForAck(30, 10s));
  REQUIRE(agent.Finish().ok());
}

TEST_CASE(
    "replicas: a replica that stops gives its sessions up at once, and another resumes them") {
  Group g;
  v1::Session session;
  {
    auto agent = g.StreamingToA(v1::SESSION_MODE_LIVE, 50, &session);
    g.a.server().Shutdown();  // SIGTERM: the stream ends, the lease goes back
    CHECK(agent->WaitForEnd(10s).error_code() == grpc::StatusCode::UNAVAILABLE);
  }
  TestAgent resumed(*g.at_b, g.token, session.id());
  REQUIRE(resumed.ready());
  CHECK(resumed.ready_message().durable_sequence() == 50);
  SendFrames(resumed, 51, 80);
  REQUIRE(resumed.WaitForAck(80, 10s));
  REQUIRE(resumed.Finish().ok());
  std::vector<std::uint64_t> expected(80);
  for (std::uint64_t i = 0; i < 80; ++i) expected[i] = i + 1;
  auto ctx = Ctx(g.token);
  v1::GetTakeRequest req;
  req.set_session_id(session.id());
  req.set_max_frames(1000);
  v1::GetTakeResponse take;
  REQUIRE(v1::History::NewStub(ChannelTo(*g.b))->GetTake(ctx.get(), req, &take).ok());
  std::vector<std::uint64_t> stored;
  for (const auto& f : take.frames()) stored.push_back(f.frame().sequence());
  CHECK(stored == expected);
}

TEST_CASE("replicas: a replica whose lease another took stores none of that session's frames") {
  Group g;
  v1::Session session;
  auto streaming = g.StreamingToA(v1::SESSION_MODE_LIVE, 10, &session);
  TestAgent& agent = *streaming;
  // As if A had stalled past its lease and another replica had taken the session.
  auto db = storage::Database::Open(g.a.db_path(), {});
  REQUIRE(db.ok());
  REQUIRE((*db)
              ->Execute("UPDATE sessions SET owner = '127.0.0.1:1#other', "
                        "lease_expires_ms = 9000000000000 WHERE id = " +
                        std::to_string(session.id()))
              .ok());
  for (std::uint64_t seq = 11; seq <= 40; ++seq) {
    if (!agent.Send(IdentityFrame(seq, 0.01 * static_cast<double>(seq)))) break;
  }
  const grpc::Status end = agent.WaitForEnd(10s);
  CHECK(end.error_code() == grpc::StatusCode::UNAVAILABLE);
  CHECK(end.error_message().find("moved to another replica") != std::string::npos);
  CHECK(agent.acked() == 10);
  CHECK(g.a.GetSession(g.token, session.id()).durable_sequence() == 10);
  CHECK(g.a.StoredSequences(g.token, session.id()).size() == 10);
  // And A now sends agents to the holder.
  const Ended again = IngestRefused(*g.at_a, g.token, session.id());
  CHECK(again.replica == "127.0.0.1:1");
}

TEST_CASE("replicas: a session ended through another replica ends on its owner") {
  Group g;
  v1::Session session;
  auto streaming = g.StreamingToA(v1::SESSION_MODE_LIVE, 10, &session);
  TestAgent& agent = *streaming;
  auto ctx = Ctx(g.token);
  v1::EndSessionRequest req;
  req.set_session_id(session.id());
  v1::Session ended;
  REQUIRE(g.at_b->EndSession(ctx.get(), req, &ended).ok());
  CHECK(ended.state() == v1::SESSION_STATE_ENDED);
  // The owner finds out at its next lease renewal (every second).
  const grpc::Status end = agent.WaitForEnd(10s);
  CHECK(end.error_code() == grpc::StatusCode::FAILED_PRECONDITION);
  CHECK(end.error_message().find("was ended") != std::string::npos);
}

TEST_CASE(
    "replicas: a calibration request through another replica reaches the agent on the owner") {
  Group g;
  v1::Session session;
  auto streaming = g.StreamingToA(v1::SESSION_MODE_CALIBRATE, 5, &session);
  TestAgent& agent = *streaming;
  auto ctx = Ctx(g.token);
  v1::CalibrationRequest req;
  req.set_session_id(session.id());
  req.set_kind(v1::CALIBRATION_KIND_FULL_RESET);
  req.set_countdown_s(1);
  v1::CalibrationResponse resp;
  const grpc::Status st = g.at_b->RequestCalibration(ctx.get(), req, &resp);
  INFO(st.error_message());
  REQUIRE(st.ok());
  CHECK(resp.delivered());
  CHECK(agent.WaitForCalibration(10s));
  // A call that says it was forwarded already is not forwarded again (two replicas that each
  // took the other for the holder would pass it back and forth).
  auto forwarded = Ctx(g.token);
  forwarded->AddMetadata("emotion-forwarded", "1");
  v1::CalibrationResponse not_sent;
  REQUIRE(g.at_b->RequestCalibration(forwarded.get(), req, &not_sent).ok());
  CHECK_FALSE(not_sent.delivered());
  // Only a caller who may ask is forwarded: another player is refused at B, as by one server
  // (the session is not theirs to see).
  g.a.CreateAccount("other", v1::ROLE_PLAYER);
  auto not_theirs = Ctx(g.a.Login("other"));
  CHECK(g.at_b->RequestCalibration(not_theirs.get(), req, &resp).error_code() ==
        grpc::StatusCode::NOT_FOUND);
}

TEST_CASE("replicas: failed log-ins through one replica slow log-ins through another") {
  TestServer a(Replica);
  auto b = SecondReplica(a, /*same_clock=*/true);  // the delay is in the database, by A's time
  a.CreateAccount("pat", v1::ROLE_PLAYER);
  auto log_in = [](v1::Accounts::Stub& stub, const std::string& password) {
    v1::LoginRequest req;
    req.set_name("pat");
    req.set_password(password);
    v1::LoginResponse resp;
    auto ctx = Ctx("");
    return stub.Login(ctx.get(), req, &resp);
  };
  auto accounts_a = a.accounts();
  auto accounts_b = v1::Accounts::NewStub(ChannelTo(*b));
  for (int i = 0; i < 3; ++i) {
    CHECK(log_in(*accounts_a, "wrong password").error_code() == grpc::StatusCode::UNAUTHENTICATED);
  }
  const grpc::Status held = log_in(*accounts_b, kPassword);
  CHECK(held.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED);
  a.clock().now += 1;
  CHECK(log_in(*accounts_b, kPassword).ok());
}

TEST_CASE(
    "replicas: feedback is stored only by the lease holder, and never over an ended session") {
  Group g;
  v1::Session session;
  auto agent = g.StreamingToA(v1::SESSION_MODE_LIVE, 5, &session);
  server::Store::Options so;
  so.path = g.a.db_path();
  so.accounts.password_limits = server::PasswordLimits::Minimum();
  auto store = server::Store::Open(so);
  REQUIRE(store.ok());
  server::FeedbackRecord feedback;
  feedback.json = "{}";
  // A replica that lost the lease (another took the session over) stores nothing.
  const server::ApiStatus stale =
      (*store)->sessions().FinishSession(session.id(), feedback, "127.0.0.1:1#gone");
  CHECK(stale.code() == server::ApiCode::kFailedPrecondition);
  CHECK((*store)->feedback().GetFeedback(session.id()).status().code() ==
        server::ApiCode::kNotFound);
  // Ended meanwhile: it stays ended, without feedback.
  auto ctx = Ctx(g.token);
  v1::EndSessionRequest req;
  req.set_session_id(session.id());
  v1::Session ended;
  REQUIRE(g.at_b->EndSession(ctx.get(), req, &ended).ok());
  CHECK((*store)->sessions().FinishSession(session.id(), feedback).code() ==
        server::ApiCode::kFailedPrecondition);
  auto record = (*store)->sessions().GetSession(session.id());
  REQUIRE(record.ok());
  CHECK(record->state == server::SessionState::kEnded);
  CHECK((*store)->feedback().GetFeedback(session.id()).status().code() ==
        server::ApiCode::kNotFound);
}

TEST_CASE("replicas: --advertise must be HOST:PORT") {
  for (const std::string& bad :
       std::vector<std::string>{"nohost", ":5", "host:", "host:port", "host:70000", "a#b:1",
                                "a b:1", std::string(300, 'h') + ":1"}) {
    server::ServerOptions options;
    options.listen = "127.0.0.1:0";
    options.advertise = bad;
    options.db_path = "/nonexistent/never-opened.db";
    auto started = server::Server::Start(options);
    INFO(bad);
    REQUIRE_FALSE(started.ok());
    CHECK(started.status().code() == server::ApiCode::kInvalidArgument);
    CHECK(started.status().message().find("--advertise") != std::string::npos);
  }
}

}  // namespace
}  // namespace emotion::testing

// Open streams end when what allowed them ends (issue 13): a log-out, an expired token, a password
// change (the account's other log-ins end), a therapist unassigned. Each within a second, with
// UNAUTHENTICATED or PERMISSION_DENIED, while the streams that are still allowed go on.
#include <catch2/catch.hpp>
#include <chrono>
#include <thread>

#include "server_fixture.h"
#include "test_agent.h"
#include "test_watcher.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

struct Clinic {
  explicit Clinic(const std::function<void(server::ServerOptions&)>& tweak = {}) : server(tweak) {
    patient = server.CreateAccount("pat", v1::ROLE_PLAYER);
    therapist = server.CreateAccount("ther", v1::ROLE_THERAPIST);
    server.Assign(therapist, patient);
    agent_token = server.Login("pat");
    therapist_token = server.Login("ther");
    session = server.StartSession(agent_token, v1::SESSION_MODE_LIVE).id();
  }
  TestServer server;
  std::int64_t patient = 0, therapist = 0;
  std::string agent_token, therapist_token;
  std::int64_t session = 0;
};

// A stream's end: its status, and how long after `since` it came.
struct Ended {
  grpc::Status status;
  double after_s = 0;
};

Ended WatcherEnd(TestWatcher& w, Clock::time_point since) {
  const grpc::Status s = w.WaitForEnd(5s);
  return {s, std::chrono::duration<double>(Clock::now() - since).count()};
}

Ended AgentEnd(TestAgent& a, Clock::time_point since) {
  const grpc::Status s = a.WaitForEnd(5s);
  return {s, std::chrono::duration<double>(Clock::now() - since).count()};
}

// The stream still runs: it gets the events of frames sent now.
bool StillWatching(TestWatcher& w, TestAgent& agent, std::uint64_t seq) {
  const std::size_t before = w.events().size();
  agent.Send(IdentityFrame(seq, 0.01 * static_cast<double>(seq)));
  return w.WaitForEvents(before + 1, 5s);
}

void Logout(TestServer& server, const std::string& token) {
  v1::LogoutRequest req;
  v1::LogoutResponse resp;
  auto ctx = Ctx(token);
  REQUIRE(server.accounts()->Logout(ctx.get(), req, &resp).ok());
}

}  // namespace

TEST_CASE("revocation: a log-out ends the streams it opened within a second") {
  Clinic c;
  auto sessions = c.server.sessions();
  const std::string client_token =
      c.server.Login("pat");  // the player's client, logged in on its own
  TestAgent agent(*sessions, c.agent_token, c.session);
  REQUIRE(agent.ready());
  TestWatcher own(*sessions, c.agent_token, c.session);
  TestWatcher client(*sessions, client_token, c.session);
  TestWatcher therapist(*sessions, c.therapist_token, c.session);
  REQUIRE(StillWatching(therapist, agent, 1));

  const auto at = Clock::now();
  Logout(c.server, c.agent_token);
  const Ended a = AgentEnd(agent, at);
  const Ended w = WatcherEnd(own, at);
  CHECK(a.status.error_code() == grpc::StatusCode::UNAUTHENTICATED);
  CHECK(a.status.error_message().find("logged out") != std::string::npos);
  CHECK(a.after_s < 1.0);
  CHECK(w.status.error_code() == grpc::StatusCode::UNAUTHENTICATED);
  CHECK(w.after_s < 1.0);
  // Another log-in of the same player, and the therapist, watch on.
  TestAgent again(*sessions, client_token, c.session);
  REQUIRE(again.ready());
  CHECK(StillWatching(client, again, again.ready_message().durable_sequence() + 1));
  CHECK(StillWatching(therapist, again, again.ready_message().durable_sequence() + 2));
  // The session was left resumable, not ended.
  CHECK(c.server.GetSession(client_token, c.session).state() != v1::SESSION_STATE_ENDED);
}

TEST_CASE(
    "revocation: a log-out as the agent's hello attaches ends that stream, and the session takes "
    "an agent again") {
  // The guard checks every millisecond, so its revocations meet hellos being attached: the guard's
  // thread and the one reading the hello share what the stream attached to (TSan runs this; it
  // found the two threads reading and writing it unguarded).
  Clinic c([](server::ServerOptions& o) { o.revocation_interval = 1ms; });
  auto sessions = c.server.sessions();
  int ended_logged_out = 0;
  for (int i = 0; i < 20; ++i) {
    const std::string token = c.server.Login("pat");
    std::thread out([&] { Logout(c.server, token); });
    TestAgent agent(*sessions, token, c.session);
    out.join();
    // Refused at once (the log-out came first) or ended after its ready: logged out either way.
    const Ended e = AgentEnd(agent, Clock::now());
    CAPTURE(i, e.status.error_message());
    CHECK(e.status.error_code() == grpc::StatusCode::UNAUTHENTICATED);
    ended_logged_out += e.status.error_code() == grpc::StatusCode::UNAUTHENTICATED;
  }
  CHECK(ended_logged_out == 20);
  // Nothing of those streams holds the session: a new log-in's agent attaches and streams.
  const std::string token = c.server.Login("pat");
  TestAgent again(*sessions, token, c.session);
  REQUIRE(again.ready());
  TestWatcher therapist(*sessions, c.therapist_token, c.session);
  CHECK(StillWatching(therapist, again, again.ready_message().durable_sequence() + 1));
}

TEST_CASE("revocation: a token that expires ends its streams within a second") {
  Clinic c([](server::ServerOptions& o) { o.accounts.token_ttl_s = 600; });
  auto sessions = c.server.sessions();
  TestAgent agent(*sessions, c.agent_token, c.session);
  REQUIRE(agent.ready());
  TestWatcher therapist(*sessions, c.therapist_token, c.session);
  REQUIRE(StillWatching(therapist, agent, 1));
  c.server.clock().now += 599;  // not yet
  CHECK(StillWatching(therapist, agent, 2));
  const auto at = Clock::now();
  c.server.clock().now += 2;
  const Ended a = AgentEnd(agent, at);
  const Ended w = WatcherEnd(therapist, at);
  CHECK(a.status.error_code() == grpc::StatusCode::UNAUTHENTICATED);
  CHECK(a.after_s < 1.0);
  CHECK(w.status.error_code() == grpc::StatusCode::UNAUTHENTICATED);
  CHECK(w.after_s < 1.0);
}

TEST_CASE("revocation: a password change ends the streams of the account's other log-ins") {
  Clinic c;
  auto sessions = c.server.sessions();
  const std::string client_token = c.server.Login("pat");
  TestAgent agent(*sessions, c.agent_token, c.session);
  REQUIRE(agent.ready());
  TestWatcher client(*sessions, client_token, c.session);
  REQUIRE(StillWatching(client, agent, 1));

  // The player changes the password from the client: the agent's log-in ends.
  v1::ChangePasswordRequest req;
  req.set_old_password(kPassword);
  req.set_new_password("a brand new secret");
  v1::ChangePasswordResponse resp;
  auto ctx = Ctx(client_token);
  const auto at = Clock::now();
  REQUIRE(c.server.accounts()->ChangePassword(ctx.get(), req, &resp).ok());
  const Ended a = AgentEnd(agent, at);
  CHECK(a.status.error_code() == grpc::StatusCode::UNAUTHENTICATED);
  CHECK(a.after_s < 1.0);
  // The client's own log-in, which changed it, goes on.
  TestAgent again(*sessions, client_token, c.session);
  REQUIRE(again.ready());
  CHECK(StillWatching(client, again, again.ready_message().durable_sequence() + 1));
}

TEST_CASE("revocation: an unassigned therapist's watch ends, live or playback, within a second") {
  Clinic c;
  auto sessions = c.server.sessions();
  auto assignment = [&](bool assign) {
    v1::AssignPatientRequest req;
    req.set_therapist_id(c.therapist);
    req.set_patient_id(c.patient);
    v1::AssignPatientResponse resp;
    auto ctx = Ctx(c.server.admin_token());
    const grpc::Status s = assign ? c.server.accounts()->AssignPatient(ctx.get(), req, &resp)
                                  : c.server.accounts()->UnassignPatient(ctx.get(), req, &resp);
    REQUIRE(s.ok());
  };
  {
    TestAgent agent(*sessions, c.agent_token, c.session);
    REQUIRE(agent.ready());
    TestWatcher live(*sessions, c.therapist_token, c.session);
    REQUIRE(StillWatching(live, agent, 1));
    TestWatcher own(*sessions, c.agent_token, c.session);
    const auto at = Clock::now();
    assignment(false);
    const Ended w = WatcherEnd(live, at);
    CHECK(w.status.error_code() == grpc::StatusCode::PERMISSION_DENIED);
    CHECK(w.status.error_message().find("no longer this patient's therapist") != std::string::npos);
    CHECK(w.after_s < 1.0);
    // The patient's own streams are not the therapist's business.
    CHECK(StillWatching(own, agent, 2));
  }
  // An expert playback of the patient's (it ends the live session), watched by the therapist.
  assignment(true);
  const std::int64_t playback =
      c.server.StartSession(c.agent_token, v1::SESSION_MODE_EXPERT_PLAYBACK).id();
  TestWatcher watching(*sessions, c.therapist_token, playback);
  REQUIRE(watching.WaitForEvents(3, 10s));
  const auto at = Clock::now();
  assignment(false);
  const Ended p = WatcherEnd(watching, at);
  CHECK(p.status.error_code() == grpc::StatusCode::PERMISSION_DENIED);
  CHECK(p.after_s < 1.0);
}

}  // namespace emotion::testing

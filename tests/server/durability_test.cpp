// Durability with the real program: kill -9 in the middle of ingest loses no acknowledged frame
// and the agent resumes without duplicates; SIGTERM commits what was received and leaves the
// session interrupted and resumable.
#include <signal.h>
#include <sys/wait.h>

#include <catch2/catch.hpp>

#include "server/server.h"
#include "server_fixture.h"
#include "server_process.h"
#include "test_agent.h"
#include "test_watcher.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;

struct Clients {
  std::shared_ptr<grpc::Channel> channel;
  explicit Clients(std::shared_ptr<grpc::Channel> c) : channel(std::move(c)) {}
  std::string Login(const std::string& name) {
    v1::LoginRequest req;
    req.set_name(name);
    req.set_password(kPassword);
    v1::LoginResponse resp;
    auto ctx = Ctx("");
    const grpc::Status s = v1::Accounts::NewStub(channel)->Login(ctx.get(), req, &resp);
    INFO(s.error_message());
    REQUIRE(s.ok());
    return resp.token();
  }
  void Register(const std::string& admin, const std::string& name) {
    v1::RegisterRequest req;
    req.set_name(name);
    req.set_password(kPassword);
    req.set_role(v1::ROLE_PLAYER);
    v1::Account a;
    auto ctx = Ctx(admin);
    REQUIRE(v1::Accounts::NewStub(channel)->Register(ctx.get(), req, &a).ok());
  }
  std::int64_t Start(const std::string& token) {
    v1::StartSessionRequest req;
    req.set_routine_id("sun-salutation");
    req.set_mode(v1::SESSION_MODE_CALIBRATE);
    v1::Session s;
    auto ctx = Ctx(token);
    REQUIRE(v1::Sessions::NewStub(channel)->StartSession(ctx.get(), req, &s).ok());
    return s.id();
  }
  std::vector<std::uint64_t> StoredSequences(const std::string& token, std::int64_t session) {
    std::vector<std::uint64_t> out;
    v1::GetTakeRequest req;
    req.set_session_id(session);
    req.set_max_frames(10000);
    for (;;) {
      v1::GetTakeResponse resp;
      auto ctx = Ctx(token);
      const grpc::Status s = v1::History::NewStub(channel)->GetTake(ctx.get(), req, &resp);
      INFO(s.error_message());
      REQUIRE(s.ok());
      for (const auto& f : resp.frames()) out.push_back(f.frame().sequence());
      if (resp.next_after_sequence() == 0) return out;
      req.set_after_sequence(resp.next_after_sequence());
    }
  }
  v1::Session Get(const std::string& token, std::int64_t session) {
    v1::GetSessionRequest req;
    req.set_session_id(session);
    v1::Session s;
    auto ctx = Ctx(token);
    REQUIRE(v1::History::NewStub(channel)->GetSession(ctx.get(), req, &s).ok());
    return s;
  }
};

void ExpectOneToN(const std::vector<std::uint64_t>& sequences, std::uint64_t n) {
  REQUIRE(sequences.size() == n);
  for (std::uint64_t i = 0; i < n; ++i) REQUIRE(sequences[i] == i + 1);
}

TEST_CASE("durability: kill -9 during ingest keeps every acked frame and the agent resumes") {
  TempDir dir;
  const TestDatabase database(dir);
  const std::string db = database.target();
  REQUIRE(server::CreateAdmin(db, kAdminName, kPassword, server::PasswordLimits::Minimum()).ok());
  constexpr std::uint64_t kTotal = 3000;
  std::uint64_t acked_before_kill = 0;
  std::string token;
  std::int64_t session = 0;
  {
    ServerProcess child(db, dir.path().string());
    Clients clients(child.channel());
    clients.Register(clients.Login(kAdminName), "pat");
    token = clients.Login("pat");
    session = clients.Start(token);
    auto stub = v1::Sessions::NewStub(clients.channel);
    TestAgent agent(*stub, token, session);
    REQUIRE(agent.ready());
    for (std::uint64_t seq = 1; seq <= kTotal; ++seq) {
      if (!agent.Send(IdentityFrame(seq, 0.01 * static_cast<double>(seq)))) break;
      if (seq == 1500) {
        REQUIRE(agent.WaitForAck(1000, 10s));
        child.Kill(SIGKILL);
        break;
      }
    }
    const int status = child.Wait();
    CHECK(WIFSIGNALED(status));
    (void)agent.WaitForEnd(10s);
    acked_before_kill = agent.acked();
  }
  REQUIRE(acked_before_kill >= 1000);

  ServerProcess child(db, dir.path().string());
  Clients clients(child.channel());
  // The token survived the restart; the session is interrupted and has every acked frame.
  const v1::Session interrupted = clients.Get(token, session);
  CHECK(interrupted.state() == v1::SESSION_STATE_INTERRUPTED);
  const std::uint64_t durable = interrupted.durable_sequence();
  CHECK(durable >= acked_before_kill);
  ExpectOneToN(clients.StoredSequences(token, session), durable);

  // Resume: the agent sends again from a little before what the server has (duplicates).
  auto stub = v1::Sessions::NewStub(clients.channel);
  TestAgent agent(*stub, token, session);
  REQUIRE(agent.ready());
  CHECK(agent.ready_message().durable_sequence() == durable);
  CHECK(agent.ready_message().last_sensor_time_s() == Approx(0.01 * static_cast<double>(durable)));
  for (std::uint64_t seq = durable > 20 ? durable - 20 : 1; seq <= kTotal; ++seq) {
    REQUIRE(agent.Send(IdentityFrame(seq, 0.01 * static_cast<double>(seq))));
  }
  REQUIRE(agent.WaitForAck(kTotal, 20s));
  REQUIRE(agent.Finish().ok());
  ExpectOneToN(clients.StoredSequences(token, session), kTotal);
}

TEST_CASE("durability: SIGTERM commits the frames received and leaves the session resumable") {
  TempDir dir;
  const TestDatabase database(dir);
  const std::string db = database.target();
  REQUIRE(server::CreateAdmin(db, kAdminName, kPassword, server::PasswordLimits::Minimum()).ok());
  constexpr std::uint64_t kSent = 400;
  std::string token;
  std::int64_t session = 0;
  {
    // Commits at most every 5 s (after the first frame), so the frames below are still
    // uncommitted at the signal.
    ServerProcess child(db, dir.path().string(), 0, {"--commit-interval-ms", "5000"});
    Clients clients(child.channel());
    clients.Register(clients.Login(kAdminName), "pat");
    token = clients.Login("pat");
    session = clients.Start(token);
    auto stub = v1::Sessions::NewStub(clients.channel);
    TestWatcher watcher(*stub, token, session);
    REQUIRE(watcher.WaitForEvents(1, 10s));
    TestAgent agent(*stub, token, session);
    REQUIRE(agent.ready());
    for (std::uint64_t seq = 1; seq <= kSent; ++seq) {
      REQUIRE(agent.Send(IdentityFrame(seq, 0.01 * static_cast<double>(seq))));
    }
    // The watcher sees frames as the server receives them, before they are committed.
    REQUIRE(watcher.WaitFor(
        [&](const auto& events) {
          return std::any_of(events.begin(), events.end(), [&](const v1::WatchEvent& e) {
            return e.has_player() && e.player().sequence() == kSent;
          });
        },
        10s));
    CHECK(agent.acked() < kSent);
    child.Kill(SIGTERM);
    const int status = child.Wait();
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 0);
    CHECK_FALSE(agent.WaitForEnd(10s).ok());
    // Watchers are told before they are cut off.
    const auto events = watcher.events();
    CHECK(std::any_of(events.begin(), events.end(), [](const v1::WatchEvent& e) {
      return e.has_session() && e.session().state() == v1::SESSION_STATE_INTERRUPTED;
    }));
  }
  ServerProcess child(db, dir.path().string());
  Clients clients(child.channel());
  const v1::Session stopped = clients.Get(token, session);
  CHECK(stopped.state() == v1::SESSION_STATE_INTERRUPTED);
  CHECK(stopped.durable_sequence() == kSent);
  ExpectOneToN(clients.StoredSequences(token, session), kSent);
  auto stub = v1::Sessions::NewStub(clients.channel);
  TestAgent agent(*stub, token, session);
  REQUIRE(agent.ready());
  CHECK(agent.ready_message().durable_sequence() == kSent);
  REQUIRE(agent.Send(IdentityFrame(kSent + 1, 0.01 * static_cast<double>(kSent + 1))));
  REQUIRE(agent.WaitForAck(kSent + 1, 10s));
}

}  // namespace
}  // namespace emotion::testing

// A session row that another transaction holds (a replica stalled mid-commit, an operator's open
// transaction) on PostgreSQL, where rows are locked (docs/server.md, "Replicas"): loading that
// session answers UNAVAILABLE within about a second instead of waiting for the row, the replica's
// other sessions keep their leases through it, and a replica starts without waiting for it.
#include <catch2/catch.hpp>
#include <chrono>
#include <thread>

#include "server/storage/database.h"
#include "server/store/lease_store.h"
#include "server_fixture.h"
#include "test_agent.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

void Replica(server::ServerOptions& o) { o.advertise = "127.0.0.1:0"; }

double SecondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

TEST_CASE(
    "leases: a row another transaction holds stalls neither the renewals nor a starting replica",
    "[postgres]") {
  TestServer a{Replica};
  a.CreateAccount("ann", v1::ROLE_PLAYER);
  a.CreateAccount("bob", v1::ROLE_PLAYER);
  const std::string ann = a.Login("ann");
  const std::string bob = a.Login("bob");
  auto at_a = a.sessions();
  // Bob's session streams to A; Ann's is started and not yet run anywhere.
  const v1::Session streaming = a.StartSession(bob, v1::SESSION_MODE_LIVE);
  TestAgent agent(*at_a, bob, streaming.id());
  REQUIRE(agent.ready());
  std::uint64_t seq = 0;
  auto send = [&](int frames) {
    for (int i = 0; i < frames; ++i) {
      ++seq;
      REQUIRE(agent.Send(IdentityFrame(seq, 0.01 * static_cast<double>(seq))));
    }
  };
  send(10);
  REQUIRE(agent.WaitForAck(seq, 10s));
  const v1::Session stuck = a.StartSession(ann, v1::SESSION_MODE_LIVE);

  // An open transaction holds Ann's session row.
  auto locker = storage::Database::Open(a.db_path(), storage::Database::Options{});
  REQUIRE(locker.ok());
  auto txn = storage::Transaction::Begin(**locker);
  REQUIRE(txn.ok());
  auto lock = (*locker)->Prepare("SELECT id FROM sessions WHERE id = ?1 FOR UPDATE");
  REQUIRE(lock.ok());
  lock->Bind(1, stuck.id());
  REQUIRE(lock->Step().ok());

  // Watching Ann's session loads it, which takes its lease: refused after about a second.
  const auto asked = Clock::now();
  {
    auto ctx = Ctx(ann, 30);
    v1::WatchRequest req;
    req.set_session_id(stuck.id());
    auto reader = at_a->Watch(ctx.get(), req);
    v1::WatchEvent event;
    while (reader->Read(&event)) {
    }
    const grpc::Status s = reader->Finish();
    INFO(s.error_message());
    CHECK(s.error_code() == grpc::StatusCode::UNAVAILABLE);
    CHECK_THAT(s.error_message(), Catch::Contains("another transaction"));
  }
  const double refused_after = SecondsSince(asked);
  CHECK(refused_after >= 0.8 * std::chrono::duration<double>(server::kTakeLockWait).count());
  CHECK(refused_after < 4.0);

  // Meanwhile, and for longer than a lease lasts, Bob's session keeps streaming on A: its lease
  // was renewed every second and nothing dropped it. Watches of Ann's keep being refused.
  const auto streaming_from = Clock::now();
  while (SecondsSince(streaming_from) < 7.0) {
    send(10);
    REQUIRE(agent.WaitForAck(seq, 5s));
    std::this_thread::sleep_for(200ms);
  }
  CHECK(agent.ready());

  // A replica that starts meanwhile does not wait for the row (it interrupts the sessions no
  // replica holds when it opens the database; Ann's is left for later).
  const auto starting = Clock::now();
  server::ServerOptions options;
  options.listen = "127.0.0.1:0";
  options.advertise = "127.0.0.1:0";
  options.db_path = a.db_path();
  options.accounts.password_limits = server::PasswordLimits::Minimum();
  auto b = server::Server::Start(options);
  REQUIRE(b.status().message() == "");
  CHECK(SecondsSince(starting) < 4.0);

  // Let go: Ann's session loads, and the agent of Bob's session never noticed.
  txn->reset();
  {
    auto ctx = Ctx(ann, 10);
    v1::WatchRequest req;
    req.set_session_id(stuck.id());
    auto reader = at_a->Watch(ctx.get(), req);
    v1::WatchEvent event;
    CHECK(reader->Read(&event));
    ctx->TryCancel();
    while (reader->Read(&event)) {
    }
  }
  send(5);
  CHECK(agent.WaitForAck(seq, 10s));
  (*b)->Shutdown();
}

}  // namespace
}  // namespace emotion::testing

// Accounts against the real server: log-in throttling (also of guesses in parallel and of wrong
// old passwords), password change, self-registration, the therapist's patients, and log-ins with
// the real (interactive) Argon2id limits.
#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <functional>
#include <future>
#include <thread>
#include <vector>

#include "server/rpc/access.h"
#include "server/storage/database.h"
#include "server/store/store.h"
#include "server_fixture.h"
#include "store_rig.h"

namespace emotion::testing {
namespace {

using grpc::StatusCode;

grpc::Status LogIn(TestServer& server, const std::string& name, const std::string& password,
                   v1::LoginResponse* resp = nullptr) {
  v1::LoginRequest req;
  req.set_name(name);
  req.set_password(password);
  v1::LoginResponse local;
  auto ctx = Ctx("");
  return server.accounts()->Login(ctx.get(), req, resp ? resp : &local);
}

TEST_CASE("accounts: repeated failed log-ins are slowed down with a growing delay") {
  TestServer server;
  server.CreateAccount("pat", v1::ROLE_PLAYER);
  for (int i = 0; i < 3; ++i) {
    CHECK(LogIn(server, "pat", "wrong password").error_code() == StatusCode::UNAUTHENTICATED);
  }
  // Now even the right password must wait one second...
  grpc::Status s = LogIn(server, "pat", kPassword);
  CHECK(s.error_code() == StatusCode::RESOURCE_EXHAUSTED);
  CHECK(s.error_message().find("try again in 1 s") != std::string::npos);
  server.clock().now += 1;
  CHECK(LogIn(server, "pat", "wrong again").error_code() == StatusCode::UNAUTHENTICATED);
  // ... and after the next failure two.
  server.clock().now += 1;
  CHECK(LogIn(server, "pat", kPassword).error_code() == StatusCode::RESOURCE_EXHAUSTED);
  server.clock().now += 1;
  CHECK(LogIn(server, "pat", kPassword).ok());
  // Success clears the count; names that do not exist are throttled the same way.
  CHECK(LogIn(server, "pat", "wrong").error_code() == StatusCode::UNAUTHENTICATED);
  CHECK(LogIn(server, "pat", kPassword).ok());
  for (int i = 0; i < 3; ++i) {
    CHECK(LogIn(server, "ghost", kPassword).error_code() == StatusCode::UNAUTHENTICATED);
  }
  CHECK(LogIn(server, "ghost", kPassword).error_code() == StatusCode::RESOURCE_EXHAUSTED);
}

TEST_CASE(
    "accounts: wrong guesses sent in parallel are checked one at a time, so the delay holds") {
  // The real Argon2id limits: each check takes long enough for the guesses to overlap.
  TestServer server([](server::ServerOptions& o) {
    o.accounts.password_limits = server::PasswordLimits::Interactive();
  });
  server.CreateAccount("pat", v1::ROLE_PLAYER);
  for (int i = 0; i < 3; ++i) {
    REQUIRE(LogIn(server, "pat", "wrong password").error_code() == StatusCode::UNAUTHENTICATED);
  }
  server.clock().now += 10;  // the delay after three failures has passed: one more guess is due
  std::vector<std::future<grpc::Status>> guesses;
  for (int i = 0; i < 8; ++i) {
    guesses.push_back(std::async(std::launch::async, [&server, i] {
      return LogIn(server, "pat", "guess " + std::to_string(i));
    }));
  }
  int checked = 0, refused = 0;
  for (auto& g : guesses) {
    const grpc::Status s = g.get();
    INFO(s.error_message());
    checked += s.error_code() == StatusCode::UNAUTHENTICATED;
    refused += s.error_code() == StatusCode::RESOURCE_EXHAUSTED;
  }
  CHECK(checked == 1);
  CHECK(refused == 7);
}

TEST_CASE("accounts: a wrong old password counts as a failed log-in") {
  TestServer server;
  server.CreateAccount("pat", v1::ROLE_PLAYER);
  const std::string token = server.Login("pat");
  v1::ChangePasswordRequest req;
  req.set_new_password("a brand new secret");
  v1::ChangePasswordResponse resp;
  for (int i = 0; i < 3; ++i) {
    req.set_old_password("guess " + std::to_string(i));
    auto ctx = Ctx(token);
    CHECK(server.accounts()->ChangePassword(ctx.get(), req, &resp).error_code() ==
          StatusCode::PERMISSION_DENIED);
  }
  req.set_old_password(kPassword);
  auto ctx = Ctx(token);
  const grpc::Status s = server.accounts()->ChangePassword(ctx.get(), req, &resp);
  CHECK(s.error_code() == StatusCode::RESOURCE_EXHAUSTED);
  CHECK(s.error_message().find("try again in 1 s") != std::string::npos);
  CHECK(LogIn(server, "pat", kPassword).error_code() == StatusCode::RESOURCE_EXHAUSTED);
  server.clock().now += 1;
  ctx = Ctx(token);
  CHECK(server.accounts()->ChangePassword(ctx.get(), req, &resp).ok());
}

TEST_CASE("accounts: changing the password ends the other log-ins") {
  TestServer server;
  server.CreateAccount("pat", v1::ROLE_PLAYER);
  const std::string first = server.Login("pat");
  const std::string second = server.Login("pat");
  v1::ChangePasswordRequest req;
  req.set_old_password("not it at all");
  req.set_new_password("a brand new secret");
  v1::ChangePasswordResponse resp;
  auto ctx = Ctx(first);
  CHECK(server.accounts()->ChangePassword(ctx.get(), req, &resp).error_code() ==
        StatusCode::PERMISSION_DENIED);
  req.set_old_password(kPassword);
  ctx = Ctx(first);
  REQUIRE(server.accounts()->ChangePassword(ctx.get(), req, &resp).ok());
  v1::Account me;
  ctx = Ctx(first);
  CHECK(server.accounts()->WhoAmI(ctx.get(), v1::WhoAmIRequest(), &me).ok());
  ctx = Ctx(second);
  CHECK(server.accounts()->WhoAmI(ctx.get(), v1::WhoAmIRequest(), &me).error_code() ==
        StatusCode::UNAUTHENTICATED);
  CHECK(LogIn(server, "pat", kPassword).error_code() == StatusCode::UNAUTHENTICATED);
  CHECK(LogIn(server, "pat", "a brand new secret").ok());
}

TEST_CASE("accounts: self-registration is off unless the server allows it") {
  v1::RegisterRequest req;
  req.set_name("newbie");
  req.set_password(kPassword);
  v1::Account account;
  {
    TestServer server;
    auto ctx = Ctx("");
    CHECK(server.accounts()->Register(ctx.get(), req, &account).error_code() ==
          StatusCode::UNAUTHENTICATED);
  }
  TestServer server([](server::ServerOptions& o) { o.service.allow_self_registration = true; });
  auto ctx = Ctx("");
  REQUIRE(server.accounts()->Register(ctx.get(), req, &account).ok());
  CHECK(account.role() == v1::ROLE_PLAYER);
  req.set_name("wannabe");
  req.set_role(v1::ROLE_ADMIN);
  ctx = Ctx("");
  CHECK(server.accounts()->Register(ctx.get(), req, &account).error_code() ==
        StatusCode::PERMISSION_DENIED);
}

TEST_CASE("accounts: a therapist's new player is assigned and listed") {
  TestServer server;
  const std::int64_t therapist = server.CreateAccount("ther", v1::ROLE_THERAPIST);
  const std::string token = server.Login("ther");
  const std::int64_t mine = server.CreateAccount("mine", v1::ROLE_PLAYER, token);
  server.CreateAccount("theirs", v1::ROLE_PLAYER);
  v1::ListAccountsResponse list;
  auto ctx = Ctx(token);
  REQUIRE(server.accounts()->ListAccounts(ctx.get(), v1::ListAccountsRequest(), &list).ok());
  REQUIRE(list.accounts_size() == 1);
  CHECK(list.accounts(0).id() == mine);
  // A therapist creates players only.
  v1::RegisterRequest req;
  req.set_name("colleague");
  req.set_password(kPassword);
  req.set_role(v1::ROLE_THERAPIST);
  v1::Account account;
  ctx = Ctx(token);
  CHECK(server.accounts()->Register(ctx.get(), req, &account).error_code() ==
        StatusCode::PERMISSION_DENIED);
  // The admin looks names up.
  v1::ListAccountsRequest by_name;
  by_name.set_name("ther");
  ctx = Ctx(server.admin_token());
  REQUIRE(server.accounts()->ListAccounts(ctx.get(), by_name, &list).ok());
  REQUIRE(list.accounts_size() == 1);
  CHECK(list.accounts(0).id() == therapist);
}

TEST_CASE("accounts: unassigning a patient takes the therapist's access away, and only that") {
  TestServer server;
  const std::int64_t therapist = server.CreateAccount("ther", v1::ROLE_THERAPIST);
  const std::int64_t patient = server.CreateAccount("pat", v1::ROLE_PLAYER);
  const std::int64_t other = server.CreateAccount("other", v1::ROLE_PLAYER);
  server.Assign(therapist, patient);
  server.Assign(therapist, other);
  const std::string token = server.Login("ther");
  auto sessions_of = [&](std::int64_t id) {
    v1::ListSessionsRequest req;
    req.set_patient_id(id);
    v1::ListSessionsResponse resp;
    auto ctx = Ctx(token);
    return server.history()->ListSessions(ctx.get(), req, &resp).error_code();
  };
  REQUIRE(sessions_of(patient) == StatusCode::OK);

  v1::AssignPatientRequest req;
  req.set_therapist_id(therapist);
  req.set_patient_id(patient);
  v1::AssignPatientResponse resp;
  auto ctx = Ctx(server.admin_token());
  REQUIRE(server.accounts()->UnassignPatient(ctx.get(), req, &resp).ok());
  CHECK(sessions_of(patient) == StatusCode::PERMISSION_DENIED);
  CHECK(sessions_of(other) == StatusCode::OK);
  v1::ListAccountsResponse list;
  ctx = Ctx(token);
  REQUIRE(server.accounts()->ListAccounts(ctx.get(), v1::ListAccountsRequest(), &list).ok());
  REQUIRE(list.accounts_size() == 1);
  CHECK(list.accounts(0).id() == other);
  // Like assigning, unassigning is idempotent: again is fine and changes nothing.
  ctx = Ctx(server.admin_token());
  CHECK(server.accounts()->UnassignPatient(ctx.get(), req, &resp).ok());
  CHECK(sessions_of(patient) == StatusCode::PERMISSION_DENIED);
  CHECK(sessions_of(other) == StatusCode::OK);
}

TEST_CASE("accounts: log-in with the default Argon2id limits") {
  TestServer server([](server::ServerOptions& o) {
    o.accounts.password_limits = server::PasswordLimits::Interactive();
  });
  server.CreateAccount("pat", v1::ROLE_PLAYER);
  v1::LoginResponse resp;
  REQUIRE(LogIn(server, "pat", kPassword, &resp).ok());
  CHECK(resp.token().size() == 43);  // 32 bytes, base64url without padding
  CHECK(resp.expires_unix() == server.clock().now + 12 * 3600);
  CHECK(LogIn(server, "pat", "wrong").error_code() == StatusCode::UNAUTHENTICATED);
}

}  // namespace
}  // namespace emotion::testing

namespace emotion::testing {
namespace {

v1::Account SelfRegister(TestServer& server, const std::string& name, const std::string& password,
                         grpc::Status* status) {
  v1::RegisterRequest req;
  req.set_name(name);
  req.set_password(password);
  v1::Account account;
  auto ctx = Ctx("");
  *status = server.accounts()->Register(ctx.get(), req, &account);
  return account;
}

}  // namespace

TEST_CASE("accounts: a self-registration answers the same for a free name and a taken one") {
  TestServer server([](server::ServerOptions& o) { o.service.allow_self_registration = true; });
  grpc::Status first, second;
  const v1::Account created = SelfRegister(server, "newbie", "first password", &first);
  const v1::Account taken = SelfRegister(server, "newbie", "second password", &second);
  REQUIRE(first.ok());
  REQUIRE(second.ok());
  CHECK(created.SerializeAsString() == taken.SerializeAsString());
  CHECK(created.id() == 0);  // no id to compare
  // Only the first registration made the account.
  CHECK(LogIn(server, "newbie", "first password").ok());
  CHECK(LogIn(server, "newbie", "second password").error_code() == StatusCode::UNAUTHENTICATED);
  // Bad input is still named.
  grpc::Status bad;
  SelfRegister(server, "with space", "whatever password", &bad);
  CHECK(bad.error_code() == StatusCode::INVALID_ARGUMENT);
}

// A store on the test's own database with the real (interactive) Argon2id limits: each check
// takes 64 MiB and tens of milliseconds, as on a clinic's server.
struct InteractiveStore : StoreRig {
  InteractiveStore() : StoreRig("a.db", server::PasswordLimits::Interactive()) {}
  server::AccountStore& accounts() { return store->accounts(); }
};

double SecondsOf(const std::function<void()>& f) {
  const auto start = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Threads logging in from `source` until `stop`, counting the answers: with made-up names, or
// (`known_prefix` given) each thread as its account `known_prefix` + its number, with the right
// password.
struct Flood {
  Flood(server::AccountStore& accounts, const std::string& source, int threads,
        const std::string& known_prefix = "") {
    for (int t = 0; t < threads; ++t) {
      workers.emplace_back([&, source, known_prefix, t] {
        for (int i = 0; !stop; ++i) {
          const auto s =
              known_prefix.empty()
                  ? accounts.LogIn("nobody-" + std::to_string(t) + "-" + std::to_string(i),
                                   "guess guess", source)
                  : accounts.LogIn(known_prefix + std::to_string(t), kPassword, source);
          if (s.status().message().find("from this address") != std::string::npos) {
            ++refused_for_source;
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
          }
          ++answers;
        }
      });
    }
    while (answers < 2 * threads) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ~Flood() {
    stop = true;
    for (std::thread& t : workers) t.join();
  }
  std::atomic<bool> stop{false};
  std::atomic<int> answers{0}, refused_for_source{0};
  std::vector<std::thread> workers;
};

TEST_CASE("accounts: the source of a call is its peer's address without the port") {
  CHECK(server::PeerSource("ipv4:10.0.0.7:5312") == "10.0.0.7");
  CHECK(server::PeerSource("ipv6:[::1]:50051") == "::1");
  CHECK(server::PeerSource("ipv6:[::ffff:127.0.0.1]:80") == "::ffff:127.0.0.1");
  CHECK(server::PeerSource("unix:/run/emotion.sock") == "unix:/run/emotion.sock");
  // Two connections from one address are one source.
  CHECK(server::PeerSource("ipv4:192.0.2.1:1000") == server::PeerSource("ipv4:192.0.2.1:2000"));
}

TEST_CASE("accounts: a flood of log-ins from one address does not keep other addresses out") {
  InteractiveStore s;
  REQUIRE(s.accounts().CreateAccount("pat", kPassword, server::Role::kPlayer, "").ok());
  Flood flood(s.accounts(), "203.0.113.9", 24);
  for (int i = 0; i < 5; ++i) {
    server::ApiStatus status;
    const double took =
        SecondsOf([&] { status = s.accounts().LogIn("pat", kPassword, "198.51.100.4").status(); });
    CAPTURE(i, status.message(), took);
    CHECK(status.ok());
    CHECK(took < 2.0);
  }
  // The flooding address has its share of the checks, and is told so past it.
  CHECK(flood.refused_for_source > 0);
}

TEST_CASE("accounts: under load a name without an account takes as long as one with an account") {
  InteractiveStore s;
  for (int i = 0; i < 6; ++i) {
    for (const char* prefix : {"pat", "busy", "also-busy"}) {
      REQUIRE(s.accounts()
                  .CreateAccount(prefix + std::to_string(i), kPassword, server::Role::kPlayer, "")
                  .ok());
    }
  }
  // Two addresses signing in to real accounts keep every check slot busy, so a log-in waits for
  // its turn: the wait must not differ between names that exist and names that do not (as it
  // did when only known names took the slots).
  Flood one(s.accounts(), "203.0.113.9", 6, "busy"),
      two(s.accounts(), "203.0.113.10", 6, "also-busy");
  std::vector<double> known, unknown;
  for (int i = 0; i < 6; ++i) {
    known.push_back(SecondsOf([&] {
      CHECK(s.accounts().LogIn("pat" + std::to_string(i), kPassword, "198.51.100.4").ok());
    }));
    unknown.push_back(SecondsOf([&] {
      const auto status =
          s.accounts().LogIn("ghost" + std::to_string(i), kPassword, "198.51.100.4").status();
      CHECK(status.code() == server::ApiCode::kUnauthenticated);
    }));
  }
  std::sort(known.begin(), known.end());
  std::sort(unknown.begin(), unknown.end());
  const double known_median = (known[2] + known[3]) / 2,
               unknown_median = (unknown[2] + unknown[3]) / 2;
  CAPTURE(known, unknown);
  CHECK(unknown_median > 0.6 * known_median);
  CHECK(unknown_median < 1.6 * known_median);
  // Not compared one by one: a known name also stores its log-in (a few milliseconds more), so
  // on a loaded machine six of each may all fall apart by that much without telling more than
  // the medians do.
}

TEST_CASE("accounts: failed log-ins of names without an account are remembered within a bound") {
  TempDir dir;
  server::Store::Options o;
  TestDatabase database(dir, "a.db");
  o.path = database.target();
  o.accounts.password_limits = server::PasswordLimits::Minimum();
  std::int64_t now = 1'800'000'000;
  o.clock = [&] { return now; };
  auto store = server::Store::Open(o);
  REQUIRE(store.ok());
  REQUIRE((*store)->accounts().CreateAccount("pat", kPassword, server::Role::kPlayer, "").ok());
  CHECK((*store)->accounts().LogIn("pat", "wrong one").status().code() ==
        server::ApiCode::kUnauthenticated);
  for (int i = 0; i < 12000; ++i) {
    ++now;  // each a second apart, so that the newest are the last ones
    const auto s =
        (*store)->accounts().LogIn("made-up-" + std::to_string(i), "guess guess").status();
    REQUIRE(s.code() == server::ApiCode::kUnauthenticated);
  }
  auto db = storage::Database::Open(o.path, {});
  REQUIRE(db.ok());
  auto count = (*db)->Prepare("SELECT count(*) FROM login_attempts");
  REQUIRE(count.ok());
  REQUIRE(*count->Step() == storage::Statement::StepResult::kRow);
  const std::int64_t rows = count->ColumnInt(0);
  CHECK(rows <= 11001);  // the limit, a prune's worth more, and the real account's
  CHECK(rows >= 10001);
  auto known = (*db)->Prepare("SELECT failures FROM login_attempts WHERE name = 'pat'");
  REQUIRE(known.ok());
  CHECK(*known->Step() == storage::Statement::StepResult::kRow);  // never pruned
  auto newest = (*db)->Prepare("SELECT 1 FROM login_attempts WHERE name = 'made-up-11999'");
  REQUIRE(newest.ok());
  CHECK(*newest->Step() == storage::Statement::StepResult::kRow);
}

}  // namespace emotion::testing

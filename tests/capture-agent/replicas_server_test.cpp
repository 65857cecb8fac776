// Three emotion-server replicas on one database (PostgreSQL in the run against it, which ctest
// starts; an SQLite file when run by hand), each a process of its own on a loopback port
// (docs/server.md, "Replicas"). The player's agent knows all three and lands on the first; the
// therapist watches through the second. The replica that runs the session is killed with
// SIGKILL half way: its lease expires, the agent's resume lands on another replica, which takes
// the session over from its durable frames, and the session finishes with its feedback. Every
// frame acked before the kill is stored, and each frame once.
#include <signal.h>
#include <sys/stat.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <set>
#include <thread>

#include "capture-agent/sources/sim/sim_source.h"
#include "emotion/client/replica.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "fresh_server.h"
#include "server_fixture.h"
#include "temp_dir.h"
#include "test_database.h"

namespace emotion::agent {
namespace {

namespace v1 = emotion::v1;
using namespace testing;
using namespace std::chrono_literals;

v1::Session SessionSeen(const std::string& address, const Player& p) {
  auto history = v1::History::NewStub(Channel(address));
  grpc::ClientContext ctx;
  Authorize(ctx, p.token);
  ctx.set_deadline(std::chrono::system_clock::now() + 5s);
  v1::GetSessionRequest req;
  req.set_session_id(p.session_id);
  v1::Session s;
  if (!history->GetSession(&ctx, req, &s).ok()) return v1::Session();
  return s;
}

// A therapist's watcher that starts at `home` and follows the replicas' redirects, as the clients
// do (emotion/client/replica.h), until the session is over.
class FollowingWatcher {
 public:
  FollowingWatcher(std::string home, std::string token, std::int64_t session)
      : home_(std::move(home)),
        token_(std::move(token)),
        session_(session),
        thread_([this] { Run(); }) {}
  ~FollowingWatcher() {
    stop_ = true;
    {
      std::lock_guard lock(mu_);
      if (ctx_) ctx_->TryCancel();
    }
    thread_.join();
  }
  std::set<std::uint32_t> completed() const {
    std::lock_guard lock(mu_);
    return completed_;
  }
  std::set<std::string> replicas() const {  // the replicas it was sent to
    std::lock_guard lock(mu_);
    return replicas_;
  }
  bool finished() const { return finished_; }

 private:
  void Run() {
    client::StreamRoute route(home_);
    while (!stop_ && !finished_) {
      auto stub = v1::Sessions::NewStub(Channel(route.target()));
      grpc::ClientContext ctx;
      Authorize(ctx, token_);
      {
        std::lock_guard lock(mu_);
        if (stop_) return;
        ctx_ = &ctx;
      }
      v1::WatchRequest req;
      req.set_session_id(session_);
      req.set_max_event_rate_hz(20);
      auto reader = stub->Watch(&ctx, req);
      v1::WatchEvent e;
      while (reader->Read(&e)) {
        route.Settled();
        std::lock_guard lock(mu_);
        if (e.has_milestone() && e.milestone().kind() == v1::MilestoneEvent::KIND_COMPLETED) {
          completed_.insert(e.milestone().number());
        }
        if (e.has_session() && e.session().state() == v1::SESSION_STATE_FINISHED) finished_ = true;
        if (e.has_feedback_json()) finished_ = true;
      }
      const grpc::Status st = reader->Finish();
      {
        std::lock_guard lock(mu_);
        ctx_ = nullptr;
      }
      if (route.Follow(ctx, st)) {
        std::lock_guard lock(mu_);
        replicas_.insert(route.target());
        continue;
      }
      std::this_thread::sleep_for(200ms);
    }
  }

  const std::string home_, token_;
  const std::int64_t session_;
  mutable std::mutex mu_;
  grpc::ClientContext* ctx_ = nullptr;
  std::set<std::uint32_t> completed_;
  std::set<std::string> replicas_;
  std::atomic<bool> stop_{false}, finished_{false};
  std::thread thread_;
};

std::int64_t NewTherapistFor(const std::string& address, std::int64_t patient) {
  auto accounts = v1::Accounts::NewStub(Channel(address));
  const std::string admin = LoginAs(*accounts, "admin", "admin-password-1");
  v1::Account therapist;
  {
    grpc::ClientContext ctx;
    Authorize(ctx, admin);
    v1::RegisterRequest req;
    req.set_name("therapist1");
    req.set_password("therapist1-password-1");
    req.set_role(v1::ROLE_THERAPIST);
    req.set_display_name("Therapist");
    REQUIRE(accounts->Register(&ctx, req, &therapist).ok());
  }
  grpc::ClientContext ctx;
  Authorize(ctx, admin);
  v1::AssignPatientRequest req;
  req.set_therapist_id(therapist.id());
  req.set_patient_id(patient);
  v1::AssignPatientResponse resp;
  REQUIRE(accounts->AssignPatient(&ctx, req, &resp).ok());
  return therapist.id();
}

TEST_CASE(
    "Replicas: kill -9 of the replica that runs a session: the agent resumes through another, "
    "nothing acked is lost, the session finishes",
    "[replicas][server]") {
  emotion::testing::TempDir dir;
  emotion::testing::TestDatabase db(dir);
  ServerProcess::CreateAdmin(db.target(), "admin", "admin-password-1");
  std::vector<std::unique_ptr<ServerProcess>> replicas;
  for (const char* name : {"a", "b", "c"}) {
    const std::string folder = dir.file(name);
    REQUIRE(mkdir(folder.c_str(), 0700) == 0);
    replicas.push_back(std::make_unique<ServerProcess>(
        db.target(), folder, 0, std::vector<std::string>{"--advertise", "127.0.0.1:0"}));
  }
  ServerProcess& a = *replicas[0];
  ServerProcess& b = *replicas[1];
  // The agent's server: the three, tried in order (gRPC's own list of addresses).
  const std::string all = "ipv4:" + a.address() + "," + b.address() + "," + replicas[2]->address();

  Player player = MakePlayerWithSession(a.address());
  const std::int64_t patient = SessionSeen(a.address(), player).patient_id();
  REQUIRE(patient != 0);
  NewTherapistFor(b.address(), patient);
  auto accounts = v1::Accounts::NewStub(Channel(b.address()));
  const std::string therapist = LoginAs(*accounts, "therapist1", "therapist1-password-1");

  SimOptions sim;
  sim.noise_deg = 0.2;  // every frame different, so a misplaced frame would show
  sim.speed = 4;        // the routine's 80 s in 20
  sim.reaction_s = 0.2;
  std::mutex mu;
  std::vector<std::string> notices;
  auto agent = MakeAgent(dir.file("spool.take"), all, player.token, &notices, &mu, sim);
  REQUIRE(agent->Start().ok());
  auto all_notices = [&] {
    std::lock_guard lock(mu);
    std::string out;
    for (const auto& n : notices) out += n + "\n";
    return out;
  };
  // The agent lands on A, which takes the session; the watcher, at B, is sent there.
  REQUIRE(Eventually([&] { return agent->spool().state().acked > 0; }, 30s));
  FollowingWatcher watcher(b.address(), therapist, player.session_id);

  // Half way (milestone 5 of 12 held), the replica that runs the session dies.
  const bool half_way =
      Eventually([&] { return SessionSeen(b.address(), player).milestones_completed() >= 5; }, 90s);
  INFO(all_notices());
  REQUIRE(half_way);
  REQUIRE(watcher.replicas() == std::set<std::string>{a.address()});  // B sent it to A
  const std::uint64_t acked_before = agent->spool().state().acked;
  const std::set<std::uint32_t> seen_before = watcher.completed();
  a.Stop(SIGKILL);

  const bool finished = Eventually(
      [&] { return SessionSeen(b.address(), player).state() == v1::SESSION_STATE_FINISHED; }, 120s);
  INFO(all_notices());
  REQUIRE(finished);
  agent->Stop();

  // The feedback, from any replica.
  {
    auto history = v1::History::NewStub(Channel(replicas[2]->address()));
    grpc::ClientContext ctx;
    Authorize(ctx, player.token);
    v1::GetSessionRequest req;
    req.set_session_id(player.session_id);
    v1::FeedbackResponse feedback;
    const grpc::Status st = history->GetFeedback(&ctx, req, &feedback);
    INFO(st.error_message());
    CHECK(st.ok());
  }
  // Every acked frame is stored, each once, as the spool has it; the stored ones are 1..N.
  const std::vector<v1::TakeFrame> stored = StoredTake(b.address(), player);
  CHECK(stored.size() >= acked_before);
  CheckEqualToSpoolStart(stored, dir.file("spool.take"));
  // The watcher saw milestones before the kill, on A, and more after it from the new owner
  // (B itself, or C it was sent to), and the end.
  CHECK_FALSE(seen_before.empty());
  CHECK(Eventually([&] { return watcher.finished(); }, 20s));
  CHECK(watcher.completed().size() > seen_before.size());
  CHECK(watcher.completed().contains(12));
}

}  // namespace
}  // namespace emotion::agent

// Quotas and limits against hostile or careless callers (issue 13): watchers per session and
// streams per account, playback takes shared and loaded off gRPC's threads, sequences the storage
// cannot hold, frames sent into a playback.
#include <catch2/catch.hpp>
#include <thread>

#include "server/live/playback_takes.h"
#include "server/live/routine_cache.h"
#include "server_fixture.h"
#include "test_agent.h"
#include "test_watcher.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;

struct Patient {
  explicit Patient(const std::function<void(server::ServerOptions&)>& tweak = {}) : server(tweak) {
    id = server.CreateAccount("pat", v1::ROLE_PLAYER);
    therapist = server.CreateAccount("ther", v1::ROLE_THERAPIST);
    server.Assign(therapist, id);
    token = server.Login("pat");
    therapist_token = server.Login("ther");
  }
  TestServer server;
  std::int64_t id = 0, therapist = 0;
  std::string token, therapist_token;
};

// A watcher refused at once: the stream ends with this status before any event.
grpc::StatusCode RefusedWith(TestWatcher& w) { return w.WaitForEnd(10s).error_code(); }

}  // namespace

TEST_CASE("limits: a session has at most so many watchers, live or playback") {
  Patient p([](server::ServerOptions& o) { o.hub.max_watchers_per_session = 3; });
  auto sessions = p.server.sessions();
  const std::int64_t live = p.server.StartSession(p.token, v1::SESSION_MODE_LIVE).id();
  std::vector<std::unique_ptr<TestWatcher>> watching;
  for (int i = 0; i < 3; ++i) {
    watching.push_back(std::make_unique<TestWatcher>(*sessions, p.therapist_token, live));
    REQUIRE(watching.back()->WaitForEvents(1, 10s));
  }
  TestWatcher fourth(*sessions, p.therapist_token, live);
  CHECK(RefusedWith(fourth) == grpc::StatusCode::RESOURCE_EXHAUSTED);
  // One leaves: there is room again.
  watching.back()->Cancel();
  watching.back()->WaitForEnd(10s);
  watching.pop_back();
  bool let_in = false;
  for (int attempt = 0; attempt < 50 && !let_in; ++attempt) {  // the hub hears of it shortly
    TestWatcher again(*sessions, p.therapist_token, live);
    let_in = again.WaitForEvents(1, 10s) && again.events()[0].has_session();
    if (!let_in) std::this_thread::sleep_for(20ms);
  }
  CHECK(let_in);
  watching.clear();

  const std::int64_t playback =
      p.server.StartSession(p.token, v1::SESSION_MODE_EXPERT_PLAYBACK).id();
  for (int i = 0; i < 3; ++i) {
    watching.push_back(std::make_unique<TestWatcher>(*sessions, p.therapist_token, playback));
    REQUIRE(watching.back()->WaitForEvents(2, 10s));
  }
  TestWatcher too_many(*sessions, p.therapist_token, playback);
  CHECK(RefusedWith(too_many) == grpc::StatusCode::RESOURCE_EXHAUSTED);
}

TEST_CASE("limits: one account's views of a session leave room for the others', live or playback") {
  Patient p;  // the defaults: 8 watchers a session, 3 of them one account's
  auto sessions = p.server.sessions();
  for (const v1::SessionMode mode : {v1::SESSION_MODE_LIVE, v1::SESSION_MODE_EXPERT_PLAYBACK}) {
    CAPTURE(mode);
    const std::int64_t session = p.server.StartSession(p.token, mode).id();
    std::vector<std::unique_ptr<TestWatcher>> own;
    for (int i = 0; i < 3; ++i) {
      own.push_back(std::make_unique<TestWatcher>(*sessions, p.token, session));
      REQUIRE(own.back()->WaitForEvents(1, 10s));
    }
    // The player's fourth view is refused, and says why.
    TestWatcher fourth(*sessions, p.token, session);
    const grpc::Status refused = fourth.WaitForEnd(10s);
    CHECK(refused.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED);
    CHECK(refused.error_message().find("the most one account may") != std::string::npos);
    // The therapist and the administrator still get in.
    TestWatcher therapist(*sessions, p.therapist_token, session);
    TestWatcher admin(*sessions, p.server.admin_token(), session);
    CHECK(therapist.WaitForEvents(1, 10s));
    CHECK(admin.WaitForEvents(1, 10s));
    CHECK(therapist.events()[0].has_session());
    CHECK(admin.events()[0].has_session());
    if (mode == v1::SESSION_MODE_LIVE) {
      v1::EndSessionRequest end;
      end.set_session_id(session);
      v1::Session ended;
      REQUIRE(sessions->EndSession(Ctx(p.token).get(), end, &ended).ok());
    }
  }
}

TEST_CASE("limits: an account holds at most so many streams open at once") {
  Patient p([](server::ServerOptions& o) { o.max_streams_per_account = 2; });
  auto sessions = p.server.sessions();
  const std::int64_t live = p.server.StartSession(p.token, v1::SESSION_MODE_LIVE).id();
  TestWatcher one(*sessions, p.therapist_token, live);
  TestWatcher two(*sessions, p.therapist_token, live);
  REQUIRE(one.WaitForEvents(1, 10s));
  REQUIRE(two.WaitForEvents(1, 10s));
  TestWatcher three(*sessions, p.therapist_token, live);
  const grpc::Status refused = three.WaitForEnd(10s);
  CHECK(refused.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED);
  CHECK(refused.error_message().find("streams open") != std::string::npos);
  // Another account is not held back by it: the patient's agent and a watcher.
  TestAgent agent(*sessions, p.token, live);
  CHECK(agent.ready());
  TestWatcher own(*sessions, p.token, live);
  CHECK(own.WaitForEvents(1, 10s));
}

TEST_CASE(
    "limits: every watcher of a playback plays one shared take, loaded off the caller's thread") {
  TempDir dir;
  server::Store::Options o;
  TestDatabase database(dir, "t.db");
  o.path = database.target();
  o.accounts.password_limits = server::PasswordLimits::Minimum();
  auto store = server::Store::Open(o);
  REQUIRE(store.ok());
  server::RoutineCache routines(**store);
  server::PlaybackTakes takes(**store, routines);
  server::SessionRecord expert;
  expert.id = 7;
  expert.mode = server::SessionMode::kExpertPlayback;
  expert.routine_id = "sun-salutation";
  std::vector<std::shared_ptr<const server::PlayedTake>> got(2);
  std::vector<std::thread::id> on(2);
  std::mutex mu;
  std::condition_variable cv;
  int done = 0;
  for (int i = 0; i < 2; ++i) {
    takes.Load(expert, [&, i](server::ApiResult<std::shared_ptr<const server::PlayedTake>> played) {
      std::lock_guard lock(mu);
      REQUIRE(played.ok());
      got[i] = *played;
      on[i] = std::this_thread::get_id();
      ++done;
      cv.notify_all();
    });
  }
  std::unique_lock lock(mu);
  REQUIRE(cv.wait_for(lock, 10s, [&] { return done == 2; }));
  // The very take the routine cache holds: not a copy per watcher.
  auto cached = routines.Get("sun-salutation");
  REQUIRE(cached.ok());
  CHECK(got[0]->take.get() == (*cached)->expert.get());
  CHECK(got[1]->take.get() == got[0]->take.get());
  CHECK(on[0] != std::this_thread::get_id());
  CHECK(got[0]->SequenceOf(0) == 1);
}

TEST_CASE(
    "limits: a sequence the storage cannot hold is refused, and so are frames for a playback") {
  Patient p;
  auto sessions = p.server.sessions();
  const std::int64_t live = p.server.StartSession(p.token, v1::SESSION_MODE_LIVE).id();
  {
    TestAgent agent(*sessions, p.token, live);
    REQUIRE(agent.ready());
    REQUIRE(agent.Send(IdentityFrame(1, 0.01)));
    REQUIRE(agent.Send(IdentityFrame(std::uint64_t{1} << 63, 0.02)));
    const grpc::Status end = agent.WaitForEnd(10s);
    CHECK(end.error_code() == grpc::StatusCode::INVALID_ARGUMENT);
    CHECK(end.error_message().find("above the largest the storage holds") != std::string::npos);
  }
  for (int i = 0; i < 500 && p.server.GetSession(p.token, live).durable_sequence() < 1; ++i) {
    std::this_thread::sleep_for(10ms);  // the frame before it is stored at the next commit
  }
  CHECK(p.server.StoredSequences(p.token, live) == std::vector<std::uint64_t>{1});

  const std::int64_t playback =
      p.server.StartSession(p.token, v1::SESSION_MODE_EXPERT_PLAYBACK).id();
  TestAgent into_playback(*sessions, p.token, playback);
  CHECK_FALSE(into_playback.ready());
  const grpc::Status refused = into_playback.WaitForEnd(10s);
  CHECK(refused.error_code() == grpc::StatusCode::FAILED_PRECONDITION);
  CHECK(refused.error_message().find("is a playback") != std::string::npos);
  CHECK(p.server.GetSession(p.token, playback).frame_count() == 0);
}

namespace {

// StartSession as `token` for its own patient, returning the status.
grpc::Status TryStart(const TestServer& server, const std::string& token, v1::SessionMode mode) {
  auto sessions = server.sessions();
  grpc::ClientContext ctx;
  ctx.AddMetadata("authorization", "Bearer " + token);
  v1::StartSessionRequest req;
  req.set_routine_id("sun-salutation");
  req.set_mode(mode);
  v1::Session out;
  return sessions->StartSession(&ctx, req, &out);
}

}  // namespace

TEST_CASE("limits: a patient starts so many sessions a day, and stores so many frames") {
  SECTION("sessions in 24 hours") {
    Patient p([](server::ServerOptions& o) { o.service.max_sessions_per_patient_per_day = 3; });
    for (int i = 0; i < 3; ++i) REQUIRE(TryStart(p.server, p.token, v1::SESSION_MODE_LIVE).ok());
    grpc::Status refused = TryStart(p.server, p.token, v1::SESSION_MODE_EXPERT_PLAYBACK);
    CHECK(refused.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED);
    CHECK(refused.error_message().find("3 sessions in the last 24 hours") != std::string::npos);
    // A therapist starting it for the patient counts the same.
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", "Bearer " + p.therapist_token);
    v1::StartSessionRequest req;
    req.set_routine_id("sun-salutation");
    req.set_mode(v1::SESSION_MODE_LIVE);
    req.set_patient_id(p.id);
    v1::Session out;
    CHECK(p.server.sessions()->StartSession(&ctx, req, &out).error_code() ==
          grpc::StatusCode::RESOURCE_EXHAUSTED);
    // The window moves on: a day later, the patient may start again.
    p.server.clock().now += 24 * 3600 + 1;
    const std::string fresh = p.server.Login("pat");
    CHECK(TryStart(p.server, fresh, v1::SESSION_MODE_LIVE).ok());
  }
  SECTION("frames stored over all sessions") {
    Patient p([](server::ServerOptions& o) { o.service.max_stored_frames_per_patient = 20; });
    const std::int64_t live = p.server.StartSession(p.token, v1::SESSION_MODE_LIVE).id();
    {
      TestAgent agent(*p.server.sessions(), p.token, live);
      REQUIRE(agent.ready());
      for (std::uint64_t seq = 1; seq <= 20; ++seq) {
        REQUIRE(agent.Send(IdentityFrame(seq, 0.01 * static_cast<double>(seq))));
      }
      REQUIRE(agent.WaitForAck(20, 10s));
      CHECK(agent.Finish().ok());
    }
    for (const v1::SessionMode mode : {v1::SESSION_MODE_LIVE, v1::SESSION_MODE_CALIBRATE}) {
      const grpc::Status refused = TryStart(p.server, p.token, mode);
      CHECK(refused.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED);
      CHECK(refused.error_message().find("20 frames stored, the quota is 20") != std::string::npos);
    }
    // Watching what is stored stays allowed.
    CHECK(TryStart(p.server, p.token, v1::SESSION_MODE_EXPERT_PLAYBACK).ok());
    // And another patient is not held back by this one.
    p.server.CreateAccount("other", v1::ROLE_PLAYER);
    CHECK(TryStart(p.server, p.server.Login("other"), v1::SESSION_MODE_LIVE).ok());
  }
}

}  // namespace emotion::testing

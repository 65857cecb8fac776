// A live session when storage or the server does not cooperate: the routine's end must always
// lead to stored feedback, however late, a stop must never hang on it, and frames that cannot be
// stored are refused rather than piled up in memory.
#include <catch2/catch.hpp>
#include <future>

#include "emotion/routine.h"
#include "emotion/synthetic.h"
#include "emotion/take_file.h"
#include "server/storage/database.h"
#include "server_fixture.h"
#include "test_agent.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;

Take SyntheticPlayer() {
  auto routine = BuiltinRoutine("sun-salutation");
  REQUIRE(routine.ok());
  SyntheticPlayerOptions options;
  options.tempo_all = 1.2;
  options.noise_deg = 1.0;
  return MakeSyntheticPlayer(MakeExpertTake(*routine), options);
}

v1::Session GetSession(TestServer& server, const std::string& token, std::int64_t id) {
  return server.GetSession(token, id);
}

bool WaitForState(TestServer& server, const std::string& token, std::int64_t id,
                  v1::SessionState state) {
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (std::chrono::steady_clock::now() < deadline) {
    if (GetSession(server, token, id).state() == state) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

grpc::Status GetFeedback(TestServer& server, const std::string& token, std::int64_t id) {
  v1::GetSessionRequest req;
  req.set_session_id(id);
  v1::FeedbackResponse out;
  auto ctx = Ctx(token);
  return server.history()->GetFeedback(ctx.get(), req, &out);
}

// The gate records of the session's take as History.ExportTake gives it.
std::vector<GateRecord> ExportedGateRecords(TestServer& server, const std::string& token,
                                            std::int64_t id) {
  v1::ExportTakeRequest req;
  req.set_session_id(id);
  req.set_format("take");
  v1::ExportTakeResponse out;
  auto ctx = Ctx(token);
  REQUIRE(server.history()->ExportTake(ctx.get(), req, &out).ok());
  auto take = DecodeTake(out.content());
  REQUIRE(take.ok());
  return take->info.gate;
}

std::unique_ptr<storage::Database> OpenDb(TestServer& server) {
  auto db = storage::Database::Open(server.db_path(), {});
  REQUIRE(db.ok());
  return std::move(*db);
}

// A server of its own (`tweak`: as TestServer's) and a live session of its one player.
struct Started {
  explicit Started(const std::function<void(server::ServerOptions&)>& tweak = {}) : server(tweak) {
    server.CreateAccount("pat", v1::ROLE_PLAYER);
    token = server.Login("pat");
    session = server.StartSession(token, v1::SESSION_MODE_LIVE);
  }
  TestServer server;
  std::string token;
  v1::Session session;
};

// A second connection to the server's database on which every chunk of frames is refused, as
// by a full disk, until `UPDATE broken SET on_ = 0`.
std::unique_ptr<storage::Database> BreakStorage(TestServer& server) {
  auto db = OpenDb(server);
  REQUIRE(db->Execute(RefuseChunksSql(db->engine())).ok());
  return db;
}

TEST_CASE(
    "finish: a finished take whose feedback was lost in a crash is finished when loaded again") {
  Started s;
  auto& [server, token, started] = s;
  const std::string id = std::to_string(started.id());
  std::uint64_t durable = 0;
  {
    auto sessions = server.sessions();
    TestAgent agent(*sessions, token, started.id());
    REQUIRE(agent.ready());
    FollowCoach(agent, SyntheticPlayer());
    REQUIRE(WaitForState(server, token, started.id(), v1::SESSION_STATE_FINISHED));
    durable = GetSession(server, token, started.id()).durable_sequence();
    REQUIRE(agent.WaitForAck(durable, 10s));
    REQUIRE(agent.Finish().ok());
  }
  const std::vector<GateRecord> gate = ExportedGateRecords(server, token, started.id());
  REQUIRE(gate.size() == 12);
  // What kill -9 between the last frame's commit and the feedback leaves: every frame stored,
  // no feedback (nor the gate records that go with it), the session marked interrupted by the
  // next start.
  {
    auto db = OpenDb(server);
    REQUIRE(db->Execute("DELETE FROM session_gates WHERE session_id = " + id).ok());
    REQUIRE(db->Execute("DELETE FROM feedback WHERE session_id = " + id).ok());
    REQUIRE(db->Execute("UPDATE sessions SET state = 2 WHERE id = " + id).ok());
  }
  server.Restart();
  REQUIRE(GetSession(server, token, started.id()).state() == v1::SESSION_STATE_INTERRUPTED);
  CHECK(GetFeedback(server, token, started.id()).error_code() == grpc::StatusCode::NOT_FOUND);

  // The agent comes back, as it does after a restart: loading the session finds the routine done,
  // so the agent is told to start a new one, and the session is finished, with feedback.
  auto sessions = server.sessions();
  TestAgent agent(*sessions, token, started.id());
  CHECK_FALSE(agent.ready());
  const grpc::Status refused = agent.Finish();
  CHECK(refused.error_code() == grpc::StatusCode::FAILED_PRECONDITION);
  CHECK(refused.error_message().find("has finished its routine") != std::string::npos);
  REQUIRE(WaitForState(server, token, started.id(), v1::SESSION_STATE_FINISHED));
  const v1::Session finished = GetSession(server, token, started.id());
  CHECK(finished.durable_sequence() == durable);
  CHECK(finished.score() > 0);
  CHECK(GetFeedback(server, token, started.id()).ok());
  // Replaying the stored frames found what the gate did at every milestone again.
  CHECK(ExportedGateRecords(server, token, started.id()) == gate);
}

TEST_CASE("finish: a stop while storage fails does not hang, and the session stays resumable") {
  Started s;
  auto& [server, token, started] = s;
  // Nothing is acked from now on, yet the coach runs on the frames received and the routine
  // finishes, and the finisher waits for the writer.
  auto db = BreakStorage(server);
  {
    auto sessions = server.sessions();
    TestAgent agent(*sessions, token, started.id());
    REQUIRE(agent.ready());
    FollowCoach(agent, SyntheticPlayer());
    REQUIRE(agent.HasMilestone(v1::MilestoneEvent::KIND_FINISHED, 0));

    auto stopping = std::async(std::launch::async, [&s] { s.server.server().Shutdown(); });
    const bool stopped = stopping.wait_for(10s) == std::future_status::ready;
    if (!stopped) REQUIRE(db->Execute("UPDATE broken SET on_ = 0").ok());  // let it end
    CHECK(stopped);
    stopping.wait();
    CHECK_FALSE(agent.Finish().ok());  // cut off by the stop
  }
  REQUIRE(db->Execute("UPDATE broken SET on_ = 0").ok());
  server.Restart();
  const v1::Session after = GetSession(server, token, started.id());
  CHECK(after.state() == v1::SESSION_STATE_INTERRUPTED);
  CHECK(after.durable_sequence() == 0);
  CHECK(GetFeedback(server, token, started.id()).error_code() == grpc::StatusCode::NOT_FOUND);
}

TEST_CASE("finish: while storage fails the server takes a bounded number of frames, then refuses") {
  Started s([](server::ServerOptions& o) { o.max_unstored_frames = 20; });
  auto& [server, token, started] = s;
  auto db = BreakStorage(server);
  auto sessions = server.sessions();
  {
    TestAgent agent(*sessions, token, started.id());
    REQUIRE(agent.ready());
    for (std::uint64_t seq = 1; seq <= 30; ++seq) {
      if (!agent.Send(IdentityFrame(seq, 0.01 * static_cast<double>(seq)))) break;
    }
    const grpc::Status end = agent.WaitForEnd(10s);
    CHECK(end.error_code() == grpc::StatusCode::UNAVAILABLE);
    CHECK(end.error_message().find("cannot store frames now") != std::string::npos);
  }
  // Storage is back: the twenty frames it took are stored at the next try...
  REQUIRE(db->Execute("UPDATE broken SET on_ = 0").ok());
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (GetSession(server, token, started.id()).durable_sequence() < 20 &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(10ms);
  }
  // ... and the agent sends the rest again from there.
  TestAgent again(*sessions, token, started.id());
  REQUIRE(again.ready());
  const std::uint64_t durable = again.ready_message().durable_sequence();
  CHECK(durable == 20);
  for (std::uint64_t seq = durable + 1; seq <= 30; ++seq) {
    REQUIRE(again.Send(IdentityFrame(seq, 0.01 * static_cast<double>(seq))));
  }
  REQUIRE(again.WaitForAck(30, 10s));
  REQUIRE(again.Finish().ok());
  CHECK(GetSession(server, token, started.id()).durable_sequence() == 30);
}

}  // namespace
}  // namespace emotion::testing

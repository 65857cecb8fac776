// Fewer than ten sensors through the real server (docs/conventions.md §11, docs/server.md):
// the agent's hello says what it wears, the session stores it before the first frame, the gate
// leaves the rest out, frames are stored with the identity there, and exports and the session
// say so; a later hello wearing otherwise, a worn set without the pelvis, and a routine that
// weighs nothing worn are refused.
#include <algorithm>
#include <catch2/catch.hpp>

#include "emotion/routine.h"
#include "emotion/synthetic.h"
#include "emotion/take_csv.h"
#include "emotion/take_file.h"
#include "server_fixture.h"
#include "test_agent.h"
#include "test_watcher.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;

const SegmentSet kKnee = *ParseSegmentSet("pelvis,thigh_l,shank_l,thigh_r,shank_r");

TEST_CASE("worn segments: a knee patient's five sensors follow the sun salutation to the end") {
  TestServer server;
  server.CreateAccount("pat", v1::ROLE_PLAYER);
  const std::string token = server.Login("pat");
  const v1::Session session = server.StartSession(token, v1::SESSION_MODE_LIVE);
  CHECK(session.worn_segments() == SegmentSet::kAllBits);
  auto sessions = server.sessions();

  // The player follows the expert with the legs and holds the arms anyhow: the arms' numbers
  // are garbage the gate must not see.
  SyntheticPlayerOptions o;
  JointFault f;
  f.segment = Segment::kUpperArmL;
  f.degrees = 70;
  o.faults.push_back(f);
  const Take player = MakeSyntheticPlayer(MakeExpertTake(*BuiltinRoutine("sun-salutation")), o);
  // A watcher there before the agent hears of the worn set when the agent's hello sets it.
  TestWatcher watcher(*sessions, token, session.id());
  REQUIRE(watcher.WaitForEvents(1, 10s));
  {
    TestAgent agent(*sessions, token, session.id(), kKnee.bits());
    REQUIRE(agent.ready());
    CHECK(agent.ready_message().session().worn_segments() == kKnee.bits());
    CHECK(watcher.WaitFor(
        [](const std::vector<v1::WatchEvent>& events) {
          return std::any_of(events.begin(), events.end(), [](const v1::WatchEvent& e) {
            return e.has_session() && e.session().worn_segments() == kKnee.bits();
          });
        },
        10s));
    FollowCoach(agent, player);
    REQUIRE(agent.WaitForMilestone(v1::MilestoneEvent::KIND_FINISHED, 0, 20s));
    // None skipped: the arms did not hold anything up.
    for (const v1::MilestoneEvent& m : agent.milestones()) CHECK_FALSE(m.skipped());
    REQUIRE(agent.Finish().ok());
  }
  // The feedback comes a moment after the finish: the watcher is told.
  REQUIRE(watcher.WaitFor(
      [](const std::vector<v1::WatchEvent>& events) {
        return std::any_of(events.begin(), events.end(),
                           [](const v1::WatchEvent& e) { return e.has_feedback_json(); });
      },
      20s));
  const v1::Session done = server.GetSession(token, session.id());
  CHECK(done.worn_segments() == kKnee.bits());
  CHECK(done.score() > 90);

  auto history = server.history();
  v1::ExportTakeRequest req;
  req.set_session_id(session.id());
  req.set_format("take");
  v1::ExportTakeResponse exported;
  auto ctx = Ctx(token);
  REQUIRE(history->ExportTake(ctx.get(), req, &exported).ok());
  auto take = DecodeTake(exported.content());
  REQUIRE(take.ok());
  CHECK(take->info.worn == kKnee);
  REQUIRE(!take->frames.empty());
  for (const Frame& frame : take->frames) {
    REQUIRE(frame.pose[Index(Segment::kUpperArmL)] == Identity());
    REQUIRE(frame.pose[Index(Segment::kChest)] == Identity());
  }
  req.set_format("csv");
  ctx = Ctx(token);
  REQUIRE(history->ExportTake(ctx.get(), req, &exported).ok());
  auto csv = TakeFromCsv(exported.content(), TakeInfo{});
  REQUIRE(csv.ok());
  CHECK(csv->info.worn == kKnee);
}

TEST_CASE(
    "worn segments: a hello that wears otherwise after frames, or without the pelvis, is refused") {
  TestServer server;
  server.CreateAccount("pat", v1::ROLE_PLAYER);
  const std::string token = server.Login("pat");
  const v1::Session session = server.StartSession(token, v1::SESSION_MODE_CALIBRATE);
  auto sessions = server.sessions();
  {
    TestAgent rootless(*sessions, token, session.id(), kKnee.bits() & ~1u);
    CHECK_FALSE(rootless.ready());
    const grpc::Status s = rootless.Finish();
    CHECK(s.error_code() == grpc::StatusCode::INVALID_ARGUMENT);
    CHECK(s.error_message() ==
          "worn_segments 960 is not a set of segments with the pelvis (bit 0) among bits 0-9");
  }
  {
    // Before any frame a hello may change it; then frames come.
    TestAgent first(*sessions, token, session.id(), SegmentSet::kAllBits);
    REQUIRE(first.ready());
  }
  {
    TestAgent knee(*sessions, token, session.id(), kKnee.bits());
    REQUIRE(knee.ready());
    v1::PoseFrame frame;
    frame.set_sequence(1);
    frame.set_sensor_time_s(0.01);
    for (std::size_t i = 0; i < kSegmentCount; ++i) frame.add_segments()->set_w(1);
    REQUIRE(knee.Send(frame));
    REQUIRE(knee.WaitForAck(1, 10s));
    REQUIRE(knee.Finish().ok());
  }
  TestAgent all(*sessions, token, session.id(), SegmentSet::kAllBits);
  CHECK_FALSE(all.ready());
  const grpc::Status s = all.Finish();
  CHECK(s.error_code() == grpc::StatusCode::FAILED_PRECONDITION);
  CHECK(s.error_message() ==
        "session " + std::to_string(session.id()) +
            " was recorded wearing pelvis,thigh_l,shank_l,thigh_r,shank_r; this agent wears "
            "pelvis,chest,upper_arm_l,forearm_l,upper_arm_r,forearm_r,thigh_l,shank_l,thigh_r,"
            "shank_r: start a new session for these sensors");
  CHECK(server.GetSession(token, session.id()).worn_segments() == kKnee.bits());
}

TEST_CASE(
    "worn segments: a live session whose routine weighs nothing the agent wears is refused at "
    "hello") {
  TestServer server;
  const std::int64_t patient = server.CreateAccount("pat", v1::ROLE_PLAYER);
  const std::string token = server.Login("pat");
  // An arms exercise: its one milestone weighs the arms alone.
  auto routines = server.routines();
  v1::UploadRoutineRequest upload;
  std::string file = "routine arm-raise\nrate_hz 100\nmilestone up\n";
  for (const char* s : {"pelvis", "chest", "thigh_l", "shank_l", "thigh_r", "shank_r"}) {
    file += std::string("  weight ") + s + " 0\n";
  }
  upload.set_routine_file(file + "  shoulder_l elevation 90\n  shoulder_r elevation 90\n");
  v1::Routine routine;
  auto ctx = Ctx(server.admin_token());
  const grpc::Status uploaded = routines->UploadRoutine(ctx.get(), upload, &routine);
  INFO(uploaded.error_message());
  REQUIRE(uploaded.ok());
  v1::AssignRoutineRequest assign;
  assign.set_patient_id(patient);
  assign.set_routine_id("arm-raise");
  v1::AssignRoutineResponse assigned;
  ctx = Ctx(server.admin_token());
  REQUIRE(routines->AssignRoutine(ctx.get(), assign, &assigned).ok());
  v1::StartSessionRequest start;
  start.set_routine_id("arm-raise");
  start.set_mode(v1::SESSION_MODE_LIVE);
  v1::Session session;
  ctx = Ctx(token);
  REQUIRE(server.sessions()->StartSession(ctx.get(), start, &session).ok());

  auto sessions = server.sessions();
  TestAgent knee(*sessions, token, session.id(), kKnee.bits());
  CHECK_FALSE(knee.ready());
  const grpc::Status s = knee.Finish();
  CHECK(s.error_code() == grpc::StatusCode::FAILED_PRECONDITION);
  CHECK(s.error_message() ==
        "routine arm-raise: milestone 1 (up) weighs only segments not worn: the expert and "
        "the player both wear only pelvis,thigh_l,shank_l,thigh_r,shank_r");
  // Nothing stored: the session still wears all ten, and an agent with arm sensors is taken.
  CHECK(server.GetSession(token, session.id()).worn_segments() == SegmentSet::kAllBits);
  const SegmentSet arm_sensors =
      *ParseSegmentSet("pelvis,upper_arm_l,forearm_l,upper_arm_r,forearm_r");
  TestAgent arms(*sessions, token, session.id(), arm_sensors.bits());
  CHECK(arms.ready());
  REQUIRE(arms.Finish().ok());
}

}  // namespace
}  // namespace emotion::testing

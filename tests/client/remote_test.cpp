// The client's view of a live session on the real server (in-process on port 0, SQLite in a
// temporary folder): the token file, the watch stream turned into poses, gate colours and
// prompts, the coach's hints and skipped poses, expert playback's cues, a calibration request
// reaching the agent, the finished session's results, and a watch sent on to the replica that
// runs the session.
#include <grpcpp/grpcpp.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <fstream>
#include <future>
#include <limits>
#include <optional>

#include "capture-agent/local/local_pose.h"
#include "emotion/client/local_pose.h"
#include "emotion/routine.h"
#include "emotion/v1/agent.grpc.pb.h"
#include "emotion/v1/codec.h"
#include "image/png.h"
#include "model/offline.h"
#include "model/timeline.h"
#include "remote/proto_convert.h"
#include "remote/recording.h"
#include "remote/watch_session.h"
#include "server_fixture.h"
#include "test_agent.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;
using render::Mode;
using render::Prompt;
using render::ViewState;

struct LiveFixture {
  TestServer server;
  std::string token;
  std::string token_file;
  Routine routine;
  Take expert;
  v1::Session session;

  // `tweak`: the server's options, as for TestServer.
  explicit LiveFixture(v1::SessionMode mode = v1::SESSION_MODE_LIVE,
                       const std::function<void(server::ServerOptions&)>& tweak = {})
      : server(tweak) {
    server.CreateAccount("pat", v1::ROLE_PLAYER);
    token = server.Login("pat");
    token_file = dir.file("token");
    std::ofstream(token_file) << "127.0.0.1:" << server.port() << "\n" << token << "\n";
    Result<Routine> r = BuiltinRoutine("sun-salutation");
    REQUIRE(r.ok());
    routine = *r;
    expert = MakeExpertTake(routine);
    v1::StartSessionRequest req;
    req.set_routine_id("sun-salutation");
    req.set_mode(mode);
    auto ctx = Ctx(token);
    REQUIRE(server.sessions()->StartSession(ctx.get(), req, &session).ok());
  }

  // `agent`: the local pose stream's address; "off" keeps the tests apart from any agent that
  // listens at the default address on this machine.
  std::unique_ptr<render::WatchSession> Watch(const std::string& agent = "off") {
    render::RemoteOptions o;
    o.token_file = token_file;
    o.session = session.id();
    o.agent = agent;
    Result<std::unique_ptr<render::WatchSession>> w = render::OpenWatchSession(o);
    REQUIRE(w.ok());
    return std::move(w).value();
  }

  TempDir dir;
};

// Polls the view (collecting prompts) until `done` holds or 10 s pass.
template <typename Done>
ViewState PollView(render::WatchSession& w, Mode mode, std::vector<Prompt>& prompts, Done done) {
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  ViewState v = w.View(mode, 0, &prompts);
  while (!done(v) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::yield();
    v = w.View(mode, 0, &prompts);
  }
  return v;
}

// Streams `player` like a player who follows the coach: at each milestone frame the pose is held
// (100 Hz) until the server answers that it is completed; at the end the last pose is held until
// the routine is finished.
void PerformRoutine(TestAgent& agent, const Take& player) {
  std::uint64_t seq = 0;
  double held = 0;
  auto hold_until = [&](const Frame& f, v1::MilestoneEvent::Kind kind, std::uint32_t k) {
    for (int i = 0; i < 3000 && !agent.HasMilestone(kind, k); ++i) {
      agent.WaitForMilestone(kind, k, 2ms);  // ends on the server's answer, not on the time
      held += 0.01;
      Frame again = f;
      again.time_s += held;
      REQUIRE(agent.Send(WireFrame(++seq, again)));
    }
    REQUIRE(agent.HasMilestone(kind, k));
  };
  for (const Frame& f : player.frames) {
    Frame shifted = f;
    shifted.time_s += held;
    REQUIRE(agent.Send(WireFrame(++seq, shifted)));
    if (f.milestone != 0) hold_until(f, v1::MilestoneEvent::KIND_COMPLETED, f.milestone);
  }
  hold_until(player.frames.back(), v1::MilestoneEvent::KIND_FINISHED, 0);
}

// Sends `frame` again and again, 10 ms apart on its clock from `time_s` on, until `until_s`;
// returns the time after the last one sent.
double HoldPose(TestAgent& agent, std::uint64_t& seq, Frame frame, double time_s, double until_s) {
  for (; time_s <= until_s; time_s += 0.01) {
    frame.time_s = time_s;
    REQUIRE(agent.Send(WireFrame(++seq, frame)));
  }
  return time_s;
}

std::size_t CountText(const std::vector<Prompt>& prompts, const std::string& text) {
  return static_cast<std::size_t>(std::count_if(prompts.begin(), prompts.end(),
                                                [&](const Prompt& p) { return p.text == text; }));
}

}  // namespace

TEST_CASE("a finished session: results from the stored take, then the history", "[remote]") {
  LiveFixture f;
  auto watch = f.Watch();
  {
    TestAgent agent(*f.server.sessions(), f.token, f.session.id());
    REQUIRE(agent.ready());
    PerformRoutine(agent, f.expert);
    REQUIRE(agent.Finish().ok());
  }
  std::vector<Prompt> prompts;
  ViewState v = PollView(*watch, Mode::kResults, prompts,
                         [](const ViewState& s) { return s.results.feedback.has_value(); });
  INFO(v.status);
  REQUIRE(v.results.feedback);
  CHECK(v.results.feedback->segments.size() == f.routine.milestones.size());
  CHECK(v.results.feedback->overall.pose_score > 80);
  CHECK(v.results.player_curves[0].size() == render::kCurveSamples);
  CHECK(v.results.progress.size() == 1);
  CHECK(watch->Duration(Mode::kPlayback) > f.expert.DurationS());

  render::RemoteOptions o;
  o.token_file = f.token_file;
  o.history = true;
  Result<std::unique_ptr<render::WatchSession>> history = render::OpenWatchSession(o);
  INFO(history.status().message());
  REQUIRE(history.ok());
  CHECK((*history)->DefaultMode() == Mode::kResults);
  const ViewState h = (*history)->View(Mode::kResults, 0, nullptr);
  REQUIRE(h.results.feedback);
  CHECK(h.results.feedback->overall.score == Approx(v.results.feedback->overall.score));
  REQUIRE(h.results.progress.size() == 1);
  CHECK(h.results.progress[0].session_id == f.session.id());
  REQUIRE(h.results.sessions.size() == 1);
  CHECK(h.results.sessions[0].id == f.session.id());
  CHECK(h.results.sessions[0].state == "finished");
  CHECK(h.results.shown_session == f.session.id());
  CHECK((*history)->OpenSession(f.session.id()).empty());
  CHECK((*history)->OpenSession(f.session.id() + 7).find("not in your history") !=
        std::string::npos);
}

TEST_CASE("a live session: poses, the gate's colours, the milestone prompt, a reset", "[remote]") {
  LiveFixture f;
  auto watch = f.Watch();
  CHECK(watch->DefaultMode() == Mode::kLive);
  CHECK(watch->CanCalibrate());
  TestAgent agent(*f.server.sessions(), f.token, f.session.id());
  REQUIRE(agent.ready());

  // The player follows the expert with the left forearm 45 degrees off, and holds milestone 1.
  std::uint64_t seq = 0;
  double t = 0;
  for (const Frame& expert_frame : f.expert.frames) {
    Frame fr = expert_frame;
    fr.pose[Index(Segment::kForearmL)] = RotXDeg(45) * fr.pose[Index(Segment::kForearmL)];
    t = fr.time_s;
    REQUIRE(agent.Send(WireFrame(++seq, fr)));
    if (expert_frame.milestone == 1) {
      for (int i = 0; i < 150; ++i) {
        t += 0.01;
        fr.time_s = t;
        REQUIRE(agent.Send(WireFrame(++seq, fr)));
      }
      break;
    }
  }
  REQUIRE(agent.WaitForAck(seq, 10s));

  std::vector<Prompt> prompts;
  const ViewState v = PollView(*watch, Mode::kLive, prompts, [](const ViewState& s) {
    return s.waiting && s.errors && s.player && s.milestone == 1;
  });
  INFO(v.status);
  REQUIRE(v.player);
  CHECK(v.title == f.routine.title);
  CHECK(v.milestone == 1);
  CHECK(v.milestone_title == f.routine.milestones[0].title);
  REQUIRE(v.errors);
  CHECK_FALSE((*v.errors)[Index(Segment::kForearmL)].within);
  CHECK((*v.errors)[Index(Segment::kThighL)].within);
  REQUIRE_FALSE(v.worst.empty());
  CHECK(v.worst[0].find("left forearm") == 0);
  // The reached prompt came with the milestone event.
  PollView(*watch, Mode::kLive, prompts, [&](const ViewState&) { return !prompts.empty(); });
  REQUIRE_FALSE(prompts.empty());
  CHECK(prompts[0].text == render::ReachedPrompt(f.routine.milestones[0]));

  // A heading reset from the calibration panel reaches the agent.
  CHECK(watch->RequestReset(render::ResetKind::kHeading, 3.0) == "reset sent to the capture agent");
  CHECK(agent.WaitForCalibration(5s));
}

TEST_CASE("a live session: a player who cannot get into the pose hears the hint once", "[remote]") {
  LiveFixture f;
  auto watch = f.Watch();
  TestAgent agent(*f.server.sessions(), f.token, f.session.id());
  REQUIRE(agent.ready());
  const GateConfig& gate = f.routine.milestones[0].gate;
  const double reached = render::MilestoneTimes(f.expert)[0];
  // The player stays in the start pose past the first hint, and not as long as the second.
  const double until = reached + 1.25 * gate.assist_after_s;
  std::uint64_t seq = 0;
  HoldPose(agent, seq, f.expert.frames.front(), 0.0, until);
  REQUIRE(agent.WaitForAck(seq, 10s));
  REQUIRE(agent.WaitForMilestone(v1::MilestoneEvent::KIND_ASSIST, 1, 10s));
  std::string hint;
  for (const v1::MilestoneEvent& m : agent.milestones()) {
    if (m.kind() == v1::MilestoneEvent::KIND_ASSIST) hint = m.hint();
  }
  REQUIRE_FALSE(hint.empty());

  // Everything up to the last gate state is in once that state is: the stream keeps its order.
  std::vector<Prompt> prompts;
  const ViewState v = PollView(*watch, Mode::kLive, prompts, [&](const ViewState& s) {
    return s.tried_s >= until - reached - 0.1;
  });
  INFO(v.status);
  CHECK(v.tried_s >= until - reached - 0.1);
  CHECK(v.waiting);
  CHECK(v.milestone == 1);
  CHECK(v.hint == hint);
  CHECK(v.tolerance_deg == Approx(gate.tolerance_deg + gate.widen_step_deg));
  CHECK(v.milestone_tolerance_deg == gate.tolerance_deg);
  REQUIRE(prompts.size() == 2);
  CHECK(prompts[0].text == render::ReachedPrompt(f.routine.milestones[0]));
  CHECK(prompts[1].text == render::AssistPrompt(hint));
  CHECK(prompts[1].time_s == Approx(reached + gate.assist_after_s).margin(0.011));
  // Every later gate state carries the hint too; it is not spoken again.
  prompts.clear();
  watch->View(Mode::kLive, 0, &prompts);
  CHECK(prompts.empty());
}

TEST_CASE("a live session: a pose the player cannot hold is skipped, in the view and the results",
          "[remote]") {
  LiveFixture f;
  auto watch = f.Watch();
  TestAgent agent(*f.server.sessions(), f.token, f.session.id());
  REQUIRE(agent.ready());
  const std::vector<std::size_t> marks = *MilestoneFrames(f.expert);
  const GateConfig& gate = f.routine.milestones[1].gate;
  // The player follows the expert, except that at raised arms they stay in prayer pose until the
  // coach goes on; from then on the player is the expert's take, late by the wait.
  std::uint64_t seq = 0;
  double late = 0;
  std::vector<Prompt> prompts;
  for (std::size_t i = 0; i < f.expert.frames.size(); ++i) {
    Frame fr = f.expert.frames[i];
    fr.time_s += late;
    if (i == marks[1]) {
      const Frame prayer = f.expert.frames[marks[0]];
      const double end =
          HoldPose(agent, seq, prayer, fr.time_s, fr.time_s + gate.skip_after_s + 0.2);
      REQUIRE(agent.WaitForMilestone(v1::MilestoneEvent::KIND_COMPLETED, 2, 10s));
      late += end - fr.time_s;
      fr.time_s = end;
      // The prompts so far, before later ones push them out of the client's short queue.
      const ViewState v = PollView(*watch, Mode::kLive, prompts, [&](const ViewState&) {
        return CountText(prompts, render::SkippedPrompt()) > 0;
      });
      CHECK(v.skipped == std::vector<std::uint32_t>{2});
      CHECK(v.completed == 2);
      CHECK_FALSE(v.waiting);
      CHECK(v.milestone == 3);
      CHECK(CountText(prompts, render::SkippedPrompt()) == 1);
      CHECK(CountText(prompts, render::CompletedPrompt(f.routine.milestones[1])) == 0);
      CHECK(CountText(prompts, render::CompletedPrompt(f.routine.milestones[0])) == 1);
    }
    REQUIRE(agent.Send(WireFrame(++seq, fr)));
    if (fr.milestone != 0 && fr.milestone != 2) {
      // Held until the coach is satisfied, as PerformRoutine does.
      Frame held = fr;
      for (int k = 0;
           k < 3000 && !agent.HasMilestone(v1::MilestoneEvent::KIND_COMPLETED, fr.milestone); ++k) {
        agent.WaitForMilestone(v1::MilestoneEvent::KIND_COMPLETED, fr.milestone, 2ms);
        late += 0.01;
        held.time_s += 0.01;
        REQUIRE(agent.Send(WireFrame(++seq, held)));
      }
      REQUIRE(agent.HasMilestone(v1::MilestoneEvent::KIND_COMPLETED, fr.milestone));
    }
  }
  Frame last = f.expert.frames.back();
  last.time_s += late;
  for (int k = 0; k < 3000 && !agent.HasMilestone(v1::MilestoneEvent::KIND_FINISHED, 0); ++k) {
    agent.WaitForMilestone(v1::MilestoneEvent::KIND_FINISHED, 0, 2ms);
    last.time_s += 0.01;
    REQUIRE(agent.Send(WireFrame(++seq, last)));
  }
  REQUIRE(agent.HasMilestone(v1::MilestoneEvent::KIND_FINISHED, 0));
  bool skipped_event = false;
  for (const v1::MilestoneEvent& m : agent.milestones()) {
    if (m.kind() == v1::MilestoneEvent::KIND_COMPLETED) CHECK(m.skipped() == (m.number() == 2));
    skipped_event |= m.kind() == v1::MilestoneEvent::KIND_COMPLETED && m.skipped();
  }
  REQUIRE(skipped_event);
  REQUIRE(agent.Finish().ok());

  const ViewState live =
      PollView(*watch, Mode::kLive, prompts, [](const ViewState& s) { return s.finished; });
  CHECK(live.skipped == std::vector<std::uint32_t>{2});

  const ViewState v = PollView(*watch, Mode::kResults, prompts,
                               [](const ViewState& s) { return s.results.feedback.has_value(); });
  INFO(v.status);
  REQUIRE(v.results.feedback);
  REQUIRE(v.results.feedback->segments.size() == f.routine.milestones.size());
  for (const SegmentFeedback& s : v.results.feedback->segments) {
    CAPTURE(s.index);
    CHECK(s.skipped == (s.index == 2));
  }
}

TEST_CASE("expert playback from the server: each pose is spoken as the expert sets off toward it",
          "[remote]") {
  LiveFixture f(v1::SESSION_MODE_EXPERT_PLAYBACK);
  auto watch = f.Watch();
  CHECK(watch->DefaultMode() == Mode::kExpert);
  const std::vector<double> marks = render::MilestoneTimes(f.expert);
  const Milestone& second = f.routine.milestones[1];
  // The server plays the take in real time: the second cue comes at the end of the first hold.
  std::vector<Prompt> prompts;
  const ViewState v = PollView(*watch, Mode::kExpert, prompts,
                               [&](const ViewState&) { return prompts.size() >= 2; });
  INFO(v.status);
  REQUIRE(prompts.size() == 2);
  CHECK(prompts[0].text == render::ReachedPrompt(f.routine.milestones[0]));
  CHECK(prompts[0].time_s == Approx(0.0));
  CHECK(prompts[1].text == render::ReachedPrompt(second));
  CHECK(prompts[1].time_s ==
        Approx(marks[1] - second.move_s).margin(1.0 / f.routine.rate_hz + 1e-6));
  CHECK(v.milestone == 2);
  CHECK(v.milestone_title == second.title);
  CHECK(v.expert);
  CHECK_FALSE(v.player);
}

TEST_CASE("a session the server does not know is reported, the stream retried", "[remote]") {
  LiveFixture f;
  render::RemoteOptions o;
  o.token_file = f.token_file;
  o.session = f.session.id() + 100;
  Result<std::unique_ptr<render::WatchSession>> w = render::OpenWatchSession(o);
  REQUIRE(w.ok());  // the stream is retried in the background; the view says why it is empty
  const ViewState v = (*w)->View(Mode::kLive, 0, nullptr);
  CHECK_FALSE(v.player);
  CHECK(v.status.find("watch stream ended") != std::string::npos);
}

// One row of a sensor report.
void AddSensor(v1::SensorStatusReport& r, const std::string& segment, const std::string& sensor,
               float latency_ms, float packet_loss) {
  v1::SensorStatus* s = r.add_sensors();
  s->set_segment(segment);
  s->set_sensor(sensor);
  s->set_rate_hz(100);
  s->set_battery(-1);
  s->set_latency_ms(latency_ms);
  s->set_packet_loss(packet_loss);
}

TEST_CASE("a live session: the sensor table gets each tracker's latency and packet loss",
          "[remote][sensors]") {
  LiveFixture f;
  auto watch = f.Watch();
  TestAgent agent(*f.server.sessions(), f.token, f.session.id());
  REQUIRE(agent.ready());
  v1::IngestMessage m;
  AddSensor(*m.mutable_sensors(), "pelvis", "slimevr:02:11:22:33:44:01/0", 3.5f, 0.1f);
  AddSensor(*m.mutable_sensors(), "chest", "xsens:00500101", 0, 0);  // not pinged
  AddSensor(*m.mutable_sensors(), "thigh_l", "slimevr:192.168.1.7:6969/0", 0,
            1);  // every ping lost
  REQUIRE(agent.SendMessage(m));
  std::vector<Prompt> prompts;
  const ViewState v = PollView(*watch, Mode::kLive, prompts,
                               [](const ViewState& s) { return s.sensors.size() == 3; });
  REQUIRE(v.sensors.size() == 3);
  CHECK(v.sensors[0].latency_ms == Approx(3.5));
  CHECK(v.sensors[0].packet_loss == Approx(0.1));
  CHECK(v.sensors[1].latency_ms == 0);
  CHECK(v.sensors[1].packet_loss < 0);  // shown as unknown
  CHECK(v.sensors[2].sensor == "slimevr:192.168.1.7:6969/0");
  CHECK(v.sensors[2].latency_ms == 0);
  CHECK(v.sensors[2].packet_loss == 1);
}

TEST_CASE(
    "the server refuses a sensor report whose latency or loss makes no sense, naming the entry",
    "[remote][sensors]") {
  LiveFixture f;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  struct Case {
    float latency_ms, packet_loss;
    const char* says;
  };
  for (const Case& c :
       {Case{nan, 0, "latency_ms nan is not from 0 to 60000"}, Case{-1, 0, "latency_ms -1"},
        Case{70000, 0, "latency_ms 70000"}, Case{5, 1.5f, "packet_loss 1.5"},
        Case{5, -0.25f, "packet_loss -0.25"}, Case{5, nan, "packet_loss nan"}}) {
    INFO(c.says);
    TestAgent agent(*f.server.sessions(), f.token, f.session.id());
    REQUIRE(agent.ready());
    v1::IngestMessage m;
    AddSensor(*m.mutable_sensors(), "pelvis", "slimevr:02:11:22:33:44:01/0", 3, 0);
    AddSensor(*m.mutable_sensors(), "chest", "slimevr:02:11:22:33:44:01/1", c.latency_ms,
              c.packet_loss);
    REQUIRE(agent.SendMessage(m));
    const grpc::Status st = agent.WaitForEnd(10s);
    CHECK(st.error_code() == grpc::StatusCode::INVALID_ARGUMENT);
    CHECK_THAT(st.error_message(), Catch::Contains("sensor report, entry 2: "));
    CHECK_THAT(st.error_message(), Catch::Contains(c.says));
  }
}

TEST_CASE("sensor rows: latency and loss out of range are shown as unknown", "[remote][sensors]") {
  v1::SensorStatusReport r;
  AddSensor(r, "pelvis", "a", 12, 0);  // pinged, nothing lost
  AddSensor(r, "chest", "b", std::numeric_limits<float>::infinity(),
            0.5f);  // latency nonsense, loss kept
  AddSensor(r, "upper_arm_l", "c", -3, 2);
  AddSensor(r, "forearm_l", "d", 1e9f, std::numeric_limits<float>::quiet_NaN());
  const std::vector<render::SensorRow> rows = render::SensorsFromProto(r);
  REQUIRE(rows.size() == 4);
  CHECK(rows[0].latency_ms == 12);
  CHECK(rows[0].packet_loss == 0);
  CHECK(rows[1].latency_ms == 0);
  CHECK(rows[1].packet_loss == 0.5f);
  CHECK(rows[2].latency_ms == 0);
  CHECK(rows[2].packet_loss < 0);
  CHECK(rows[3].latency_ms == 0);
  CHECK(rows[3].packet_loss < 0);
}

// A program that took the agent's port: it takes anyone in, sends frames, and answers with a
// proof it overheard (a real proof of the player's log-in over other nonces, or the static key
// the local stream once took as its proof).
class Squatter final : public v1::CaptureAgent::Service {
 public:
  Squatter(agent::PoseTap& tap, std::string proof, std::int64_t session)
      : tap_(tap), proof_(std::move(proof)), session_(session) {}
  grpc::Status Challenge(grpc::ServerContext*, const v1::PoseChallengeRequest*,
                         v1::PoseChallenge* out) override {
    out->set_agent_nonce(client::NewLocalPoseNonce());
    return grpc::Status::OK;
  }
  grpc::Status WatchPose(grpc::ServerContext* ctx, const v1::PoseWatchRequest*,
                         grpc::ServerWriter<v1::PoseUpdate>* writer) override {
    ctx->AddInitialMetadata(client::kAgentProofHeader, proof_);
    std::uint64_t last = 0;
    v1::PoseUpdate update;
    while (!ctx->IsCancelled() && !tap_.closed()) {
      auto frame = tap_.WaitNewer(last, std::chrono::steady_clock::now() + 100ms);
      if (!frame) continue;
      update.set_session_id(session_);
      v1::ToProto(frame->sequence, frame->frame, update.mutable_frame());
      if (!writer->Write(update)) break;
      last = frame->sequence;
    }
    return grpc::Status::OK;
  }

 private:
  agent::PoseTap& tap_;
  const std::string proof_;
  const std::int64_t session_;
};

// The capture agent's local pose stream, as the agent serves it, fed with the frames a test
// publishes; or, given `squatter_proof`, a Squatter on the port answering with that proof.
struct LocalAgent {
  agent::PoseTap tap;
  std::unique_ptr<agent::LocalPoseServer> server;
  std::unique_ptr<Squatter> squatter;
  std::unique_ptr<grpc::Server> squatter_server;
  int squatter_port = 0;

  LocalAgent(const std::string& token, std::int64_t session,
             std::optional<std::string> squatter_proof = {}) {
    if (squatter_proof) {
      squatter = std::make_unique<Squatter>(tap, *squatter_proof, session);
      grpc::ServerBuilder builder;
      builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &squatter_port);
      builder.RegisterService(squatter.get());
      squatter_server = builder.BuildAndStart();
      REQUIRE(squatter_port > 0);
      return;
    }
    agent::LocalPoseOptions o;
    o.listen = "127.0.0.1:0";
    o.token = [token]() -> std::optional<std::string> { return token; };
    o.session_id = [session] { return session; };
    auto started = agent::LocalPoseServer::Start(std::move(o), tap);
    REQUIRE(started.ok());
    server = std::move(started).value();
  }
  ~LocalAgent() { Stop(); }
  std::string address() const {
    return "127.0.0.1:" + std::to_string(server ? server->port() : squatter_port);
  }
  // Frame `seq` at 100 Hz: `to_server` through the ingest stream, and the agent's own frame, the
  // same but for its pose `own`, on the local stream.
  void Send(TestAgent& agent, std::uint64_t seq, Frame to_server, const Pose& own) {
    to_server.time_s = 0.01 * static_cast<double>(seq);
    REQUIRE(agent.Send(WireFrame(seq, to_server)));
    to_server.pose = own;
    tap.Publish(seq, to_server);
  }
  void Stop() {
    tap.Close();
    server.reset();
    if (squatter_server) squatter_server->Shutdown(std::chrono::system_clock::now() + 1s);
    squatter_server.reset();
  }
};

bool SamePose(const std::optional<Pose>& a, const Pose& b) {
  if (!a) return false;
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    if (GeodesicAngleDeg((*a)[i], b[i]) > 0.5) return false;
  }
  return true;
}

TEST_CASE("beside the agent: the avatar from the agent's frames, the coaching from the server",
          "[remote][local]") {
  LiveFixture f;
  LocalAgent local(f.token, f.session.id());
  auto watch = f.Watch(local.address());
  TestAgent agent(*f.server.sessions(), f.token, f.session.id());
  REQUIRE(agent.ready());

  // The server gets the expert's own frames; the agent's stream says the left forearm is 60
  // degrees off, so the view tells which one it draws.
  Pose beside = f.expert.frames[0].pose;
  beside[Index(Segment::kForearmL)] = RotXDeg(60) * beside[Index(Segment::kForearmL)];
  std::uint64_t seq = 0;
  auto step = [&](int frames) {
    for (int i = 0; i < frames; ++i) {
      ++seq;
      local.Send(agent, seq, f.expert.frames[std::min<std::size_t>(seq - 1, 20)], beside);
      std::this_thread::sleep_for(2ms);
    }
  };
  std::vector<Prompt> prompts;
  auto drawn_from_agent = [&](const ViewState& v) {
    return SamePose(v.player, beside) && v.source.find("from the agent") != std::string::npos;
  };
  ViewState v = PollView(*watch, Mode::kLive, prompts, [&](const ViewState& s) {
    if (!drawn_from_agent(s)) step(5);
    return drawn_from_agent(s);
  });
  INFO(v.source << " / " << v.status);
  REQUIRE(drawn_from_agent(v));
  // From the server: the expert, moving; the player still from the agent (the server's frames of
  // the player, which it should no longer send at all, are not drawn: batching_test checks that
  // the server sends none).
  step(100);
  REQUIRE(agent.WaitForAck(seq, 10s));
  v = PollView(*watch, Mode::kLive, prompts,
               [&](const ViewState& s) { return s.expert.has_value(); });
  CHECK(v.expert.has_value());
  CHECK(SamePose(v.player, beside));

  // The agent stops: the watch starts over with the server's frames of the player.
  local.Stop();
  v = PollView(*watch, Mode::kLive, prompts, [&](const ViewState& s) {
    if (SamePose(s.player, beside)) step(5);
    return !SamePose(s.player, beside) && s.player.has_value();
  });
  INFO(v.status);
  REQUIRE(v.player);
  CHECK_FALSE(SamePose(v.player, beside));
  CHECK(v.source.find("from the agent") == std::string::npos);
}

TEST_CASE(
    "beside another player's agent, or a program that cannot prove the log-in: the server's frames",
    "[remote][local]") {
  // Another player's agent; a squatter replaying a proof of this player's log-in it overheard
  // from another call; a squatter sending the static key the stream once took.
  const int kind = GENERATE(0, 1, 2);
  LiveFixture f;
  f.server.CreateAccount("other", v1::ROLE_PLAYER);
  const std::string other_token = f.server.Login("other");
  std::optional<std::string> squatter_proof;
  if (kind == 1) {
    squatter_proof =
        client::LocalPoseProof(f.token, client::LocalPoseKey::kAgent, client::NewLocalPoseNonce(),
                               client::NewLocalPoseNonce());
  } else if (kind == 2) {
    squatter_proof = client::LocalPoseKeyFor(f.token, client::LocalPoseKey::kAgent);
  }
  CAPTURE(kind);
  // It even claims the same session number; a squatter takes the client in and sends frames.
  LocalAgent other(other_token, f.session.id(), squatter_proof);
  auto watch = f.Watch(other.address());
  TestAgent agent(*f.server.sessions(), f.token, f.session.id());
  REQUIRE(agent.ready());
  Pose theirs = f.expert.frames[0].pose;
  theirs[Index(Segment::kForearmL)] = RotXDeg(60) * theirs[Index(Segment::kForearmL)];
  // Two seconds of frames (the client tries the agent at once and again every second), the view
  // looked at after each.
  bool drawn_theirs = false;
  bool drawn_server = false;
  for (std::uint64_t seq = 1; seq <= 400; ++seq) {
    other.Send(agent, seq, f.expert.frames[0], theirs);
    std::this_thread::sleep_for(5ms);
    const ViewState v = watch->View(Mode::kLive, 0, nullptr);
    drawn_theirs = drawn_theirs || SamePose(v.player, theirs) ||
                   v.source.find("from the agent") != std::string::npos;
    drawn_server = drawn_server || SamePose(v.player, f.expert.frames[0].pose);
  }
  CHECK_FALSE(drawn_theirs);
  CHECK(drawn_server);
}

TEST_CASE("a watcher pointed at another replica is sent to the session's owner and sees the player",
          "[remote][replicas]") {
  // Replica A (the fixture's server) and B on one database (docs/server.md, "Replicas").
  LiveFixture f(v1::SESSION_MODE_LIVE,
                [](server::ServerOptions& o) { o.advertise = "127.0.0.1:0"; });
  server::ServerOptions options;
  options.listen = "127.0.0.1:0";
  options.advertise = "127.0.0.1:0";
  options.db_path = f.server.db_path();
  options.accounts.password_limits = server::PasswordLimits::Minimum();
  options.clock = [&clock = f.server.clock()] {
    return clock.now.load();
  };  // the tokens' time, as A's
  auto b = server::Server::Start(options);
  REQUIRE(b.status().message() == "");
  // The agent reaches A first, so A runs the session; the client asks B.
  TestAgent agent(*f.server.sessions(), f.token, f.session.id());
  REQUIRE(agent.ready());
  render::RemoteOptions o;
  o.server = "127.0.0.1:" + std::to_string((*b)->port());
  o.token_file = f.token_file;
  o.session = f.session.id();
  o.agent = "off";
  Result<std::unique_ptr<render::WatchSession>> w = render::OpenWatchSession(o);
  REQUIRE(w.ok());
  render::WatchSession& watch = **w;
  std::vector<Prompt> prompts;
  ViewState v = PollView(watch, Mode::kLive, prompts,
                         [&](const ViewState& s) { return s.title == f.routine.title; });
  INFO(v.status);
  REQUIRE(v.title == f.routine.title);

  // The player reaches milestone 1 with the left forearm 45 degrees off and holds it.
  std::uint64_t seq = 0;
  Pose held;
  for (const Frame& expert_frame : f.expert.frames) {
    Frame fr = expert_frame;
    fr.pose[Index(Segment::kForearmL)] = RotXDeg(45) * fr.pose[Index(Segment::kForearmL)];
    REQUIRE(agent.Send(WireFrame(++seq, fr)));
    if (expert_frame.milestone == 1) {
      held = fr.pose;
      HoldPose(agent, seq, fr, fr.time_s + 0.01, fr.time_s + 1.5);
      break;
    }
  }
  REQUIRE(agent.WaitForAck(seq, 10s));
  v = PollView(watch, Mode::kLive, prompts, [&](const ViewState& s) {
    return s.milestone == 1 && s.waiting && SamePose(s.player, held) && !prompts.empty();
  });
  INFO(v.status);
  CHECK(v.milestone == 1);
  CHECK(v.waiting);
  CHECK(SamePose(v.player, held));
  REQUIRE_FALSE(prompts.empty());
  CHECK(prompts[0].text == render::ReachedPrompt(f.routine.milestones[0]));
  CHECK(v.status.empty());            // sent on at once: no failed stream to report
  CHECK((*b)->live_sessions() == 0);  // and B never took the session
  REQUIRE(agent.Finish().ok());
}

TEST_CASE("a missing token file named on the command line is an error", "[remote]") {
  render::RemoteOptions o;
  o.token_file = "/nonexistent/token";
  o.session = 1;
  const Result<std::unique_ptr<render::WatchSession>> w = render::OpenWatchSession(o);
  REQUIRE_FALSE(w.ok());
  CHECK(w.status().message().find("/nonexistent/token") != std::string::npos);
}

}  // namespace emotion::testing

namespace emotion::testing {

TEST_CASE("emotion-client headless on a live session: the gate's red forearm in the picture",
          "[remote]") {
  LiveFixture f;
  TestAgent agent(*f.server.sessions(), f.token, f.session.id());
  REQUIRE(agent.ready());
  // The player reaches milestone 1 with the left forearm 45 degrees off.
  std::uint64_t seq = 0;
  Frame held;
  for (const Frame& expert_frame : f.expert.frames) {
    held = expert_frame;
    held.pose[Index(Segment::kForearmL)] = RotXDeg(45) * held.pose[Index(Segment::kForearmL)];
    REQUIRE(agent.Send(WireFrame(++seq, held)));
    if (expert_frame.milestone == 1) break;
  }
  REQUIRE(agent.WaitForMilestone(v1::MilestoneEvent::KIND_REACHED, 1, 10s));

  // The client connects while the player goes on holding the pose.
  const std::string png = f.dir.file("live.png");
  const std::string cmd =
      "xvfb-run -a -n " + std::to_string(100 + getpid() % 800) + " -s '-screen 0 1024x768x24' " +
      EMOTION_CLIENT_PATH + " --token-file " + f.token_file + " --session " +
      std::to_string(f.session.id()) + " --headless --screenshot " + png +
      " --mode live --guide off --camera front --size 960x540 > " + f.dir.file("out.txt") + " 2>&1";
  std::future<int> run = std::async(std::launch::async, [&] { return std::system(cmd.c_str()); });
  for (int i = 0; i < 6000 && run.wait_for(10ms) != std::future_status::ready; ++i) {
    held.time_s += 0.01;
    REQUIRE(agent.Send(WireFrame(++seq, held)));
  }
  const int rc = run.get();
  std::ifstream out(f.dir.file("out.txt"));
  std::stringstream text;
  text << out.rdbuf();
  INFO(text.str());
  REQUIRE(WIFEXITED(rc));
  REQUIRE(WEXITSTATUS(rc) == 0);

  Result<render::Image> img = render::ReadPng(png);
  REQUIRE(img.ok());
  render::ViewState v;
  v.player = held.pose;
  render::SceneSettings settings;
  settings.guide = render::GuideLayout::kOff;
  settings.camera = render::OrbitCamera::ForPreset(render::CameraPreset::kFront);
  const render::SceneFrame frame =
      render::BuildSceneFrame(v, settings, BodyDimensions::ForHeight(1.75));
  auto pixel = [&](Segment s) {
    const auto p = render::ProjectToPixel(
        frame.camera, render::SegmentMidpoint(frame.avatars[0].placement, s), 960, 540);
    REQUIRE(p);
    return img->At(static_cast<int>(std::lround(p->x)), static_cast<int>(std::lround(p->y)));
  };
  const render::Image::Rgb forearm = pixel(Segment::kForearmL);
  INFO("forearm " << int(forearm.r) << "," << int(forearm.g) << "," << int(forearm.b));
  CHECK(forearm.r > forearm.g + 60);
  CHECK(forearm.r > forearm.b + 60);
  const render::Image::Rgb thigh = pixel(Segment::kThighL);
  INFO("thigh " << int(thigh.r) << "," << int(thigh.g) << "," << int(thigh.b));
  CHECK(thigh.g > thigh.r + 30);
}

}  // namespace emotion::testing

namespace emotion::testing {
namespace {

TEST_CASE(
    "Record expert: a countdown, then the therapist's recording runs, is watched, and Stop ends it",
    "[remote][record]") {
  TestServer server;
  const std::int64_t therapist = server.CreateAccount("ther", v1::ROLE_THERAPIST);
  const std::string token = server.Login("ther");
  TempDir dir;
  const std::string token_file = dir.file("token");
  std::ofstream(token_file) << "127.0.0.1:" << server.port() << "\n" << token << "\n";
  render::RemoteOptions o;
  o.token_file = token_file;
  o.agent = "off";
  auto recorder = render::ExpertRecorder::Connect(o);
  REQUIRE(recorder.ok());

  render::RecordingState state;
  // Pressed at t = 10 with a 3 s countdown: nothing starts before 13.
  CHECK_FALSE(render::StepRecording(state, **recorder, "sun-salutation-a", 3, 10.0, true));
  CHECK(state.phase == render::RecordPhase::kCountdown);
  CHECK_FALSE(render::StepRecording(state, **recorder, "sun-salutation-a", 3, 12.9, std::nullopt));
  v1::ListSessionsResponse listed;
  auto list = [&] {
    auto ctx = Ctx(token);
    REQUIRE(server.history()->ListSessions(ctx.get(), v1::ListSessionsRequest(), &listed).ok());
    return listed.sessions_size();
  };
  CHECK(list() == 0);
  const auto started =
      render::StepRecording(state, **recorder, "sun-salutation-a", 3, 13.0, std::nullopt);
  REQUIRE(started);
  CHECK(state.phase == render::RecordPhase::kRecording);
  REQUIRE(list() == 1);
  CHECK(listed.sessions(0).id() == *started);
  CHECK(listed.sessions(0).kind() == v1::SESSION_KIND_EXPERT_RECORDING);
  CHECK(listed.sessions(0).patient_id() == therapist);

  // The client watches it in calibrate mode while the therapist's agent streams.
  o.session = *started;
  auto watch = render::OpenWatchSession(o);
  REQUIRE(watch.ok());
  const Take expert = *BuiltinExpertTake("sun-salutation-a");
  {
    TestAgent agent(*server.sessions(), token, *started);
    REQUIRE(agent.ready());
    for (std::uint64_t i = 0; i < 50; ++i)
      REQUIRE(agent.Send(WireFrame(i + 1, expert.frames[100 + i])));
    REQUIRE(agent.WaitForAck(50, 10s));
    std::vector<Prompt> prompts;
    const ViewState v = PollView(**watch, Mode::kCalibrate, prompts,
                                 [](const ViewState& s) { return s.player.has_value(); });
    CHECK(v.player.has_value());
    REQUIRE(agent.Finish().ok());
  }

  CHECK_FALSE(render::StepRecording(state, **recorder, "sun-salutation-a", 3, 20.0, false));
  CHECK(state.phase == render::RecordPhase::kIdle);
  CHECK(state.result == "recorded as session " + std::to_string(*started) +
                            ": emotionctl session export " + std::to_string(*started) +
                            " --format take -o expert.take, then routine author");
  REQUIRE(list() == 1);
  CHECK(listed.sessions(0).state() == v1::SESSION_STATE_ENDED);
  CHECK(listed.sessions(0).frame_count() == 50);

  // Cancelled during the countdown: nothing is started.
  CHECK_FALSE(render::StepRecording(state, **recorder, "sun-salutation-a", 3, 30.0, true));
  CHECK_FALSE(render::StepRecording(state, **recorder, "sun-salutation-a", 3, 31.0, false));
  CHECK(state.result == "recording cancelled");
  CHECK_FALSE(render::StepRecording(state, **recorder, "sun-salutation-a", 3, 40.0, std::nullopt));
  CHECK(list() == 1);
}

TEST_CASE("Record expert: a player's client is told why it cannot record", "[remote][record]") {
  LiveFixture f;
  render::RemoteOptions o;
  o.token_file = f.token_file;
  auto recorder = render::ExpertRecorder::Connect(o);
  REQUIRE(recorder.ok());
  render::RecordingState state;
  render::StepRecording(state, **recorder, "sun-salutation", 0, 1.0, true);
  CHECK_FALSE(render::StepRecording(state, **recorder, "sun-salutation", 0, 1.0, std::nullopt));
  CHECK(state.phase == render::RecordPhase::kIdle);
  CHECK(state.result ==
        "the recording did not start: a player records no expert takes; a therapist or an admin "
        "does");
}

}  // namespace
}  // namespace emotion::testing

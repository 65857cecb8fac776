// The whole live flow against a real server: a therapist watches while the patient's agent
// streams a synthetic player who follows the coach's milestone events; the session finishes
// with feedback, and the history has the take, the feedback, the progress and the exports.
#include <algorithm>
#include <catch2/catch.hpp>

#include "emotion/feedback_json.h"
#include "emotion/feedback_options.h"
#include "emotion/routine.h"
#include "emotion/synthetic.h"
#include "emotion/take_csv.h"
#include "emotion/take_file.h"
#include "emotion/take_opensense.h"
#include "server_fixture.h"
#include "test_agent.h"
#include "test_watcher.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;

struct Flow {
  TestServer server;
  std::int64_t patient = 0, therapist = 0;
  std::string patient_token, therapist_token;
  Flow() {
    patient = server.CreateAccount("pat", v1::ROLE_PLAYER);
    therapist = server.CreateAccount("ther", v1::ROLE_THERAPIST);
    server.Assign(therapist, patient);
    patient_token = server.Login("pat");
    therapist_token = server.Login("ther");
  }
  v1::Session Start(v1::SessionMode mode) { return server.StartSession(patient_token, mode); }
};

const Take& SunExpert() {
  static const Take expert = MakeExpertTake(*BuiltinRoutine("sun-salutation"));
  return expert;
}

bool Finished(const std::vector<v1::WatchEvent>& events) {
  return std::any_of(events.begin(), events.end(), [](const auto& e) {
    return e.has_session() && e.session().state() == v1::SESSION_STATE_FINISHED;
  });
}

TEST_CASE("live session: gated playback and stored take with milestones and feedback to watchers") {
  Flow flow;
  const v1::Session started = flow.Start(v1::SESSION_MODE_LIVE);
  REQUIRE(started.state() == v1::SESSION_STATE_ACTIVE);

  auto sessions = flow.server.sessions();
  TestWatcher watcher(*sessions, flow.therapist_token, started.id());
  REQUIRE(watcher.WaitForEvents(1, 10s));
  REQUIRE(watcher.events()[0].has_session());

  // The agent finds its session the way the real one does.
  v1::GetCurrentSessionRequest current_req;
  v1::Session current;
  auto ctx = Ctx(flow.patient_token);
  REQUIRE(sessions->GetCurrentSession(ctx.get(), current_req, &current).ok());
  REQUIRE(current.id() == started.id());

  auto routine = BuiltinRoutine("sun-salutation");
  REQUIRE(routine.ok());
  const Take expert = MakeExpertTake(*routine);
  SyntheticPlayerOptions options;
  options.tempo_all = 1.2;
  options.noise_deg = 1.0;
  const Take player = MakeSyntheticPlayer(expert, options);

  TestAgent agent(*sessions, flow.patient_token, started.id());
  REQUIRE(agent.ready());
  REQUIRE(agent.ready_message().durable_sequence() == 0);
  const std::uint64_t sent_total = FollowCoach(agent, player);
  // Frames that arrived after the routine finished are not part of the take; the server tells
  // how far the take goes, and every frame up to there must be acked.
  auto history = flow.server.history();
  v1::GetSessionRequest get;
  get.set_session_id(started.id());
  v1::Session done;
  REQUIRE(watcher.WaitFor(
      [](const auto& events) {
        return std::any_of(events.begin(), events.end(), [](const auto& e) {
          return e.has_session() && e.session().state() == v1::SESSION_STATE_FINISHED;
        });
      },
      10s));
  ctx = Ctx(flow.therapist_token);
  REQUIRE(history->GetSession(ctx.get(), get, &done).ok());
  const std::uint64_t sent = done.durable_sequence();
  CHECK(sent <= sent_total);
  // FollowCoach sends a frame every 2 ms until it hears FINISHED: what comes after the finishing
  // frame is the reply's round trip, tens of ms normally, a few hundred under ThreadSanitizer.
  CHECK(sent_total - sent < 250);
  REQUIRE(agent.WaitForAck(sent, 10s));
  const std::size_t milestones = routine->milestones.size();
  for (std::uint32_t k = 1; k <= milestones; ++k) {
    CHECK(agent.HasMilestone(v1::MilestoneEvent::KIND_REACHED, k));
  }
  REQUIRE(agent.Finish().ok());

  // The watcher saw frames of both performers, gate states, every event and the feedback.
  REQUIRE(watcher.WaitForEnd(10s).ok());
  const auto events = watcher.events();
  std::size_t players = 0, experts = 0, gates = 0, completed = 0;
  std::string feedback_json;
  bool finished_state = false;
  for (const auto& e : events) {
    players += e.has_player();
    experts += e.has_expert();
    gates += e.has_gate();
    if (e.has_milestone() && e.milestone().kind() == v1::MilestoneEvent::KIND_COMPLETED)
      ++completed;
    if (e.has_feedback_json()) feedback_json = e.feedback_json();
    if (e.has_session() && e.session().state() == v1::SESSION_STATE_FINISHED) finished_state = true;
  }
  CHECK(players + events.back().frames_dropped() >= sent);
  CHECK(experts > 0);
  CHECK(gates > 0);
  CHECK(completed == milestones);
  CHECK(finished_state);
  REQUIRE(!feedback_json.empty());

  // History: the session, its take with a marker per completed milestone, feedback, progress.
  CHECK(done.state() == v1::SESSION_STATE_FINISHED);
  CHECK(done.milestones_completed() == milestones);
  CHECK(done.score() > 0);

  std::vector<v1::TakeFrame> frames;
  v1::GetTakeRequest take_req;
  take_req.set_session_id(started.id());
  take_req.set_max_frames(700);
  for (int page = 0; page < 1000; ++page) {
    v1::GetTakeResponse resp;
    ctx = Ctx(flow.therapist_token);
    REQUIRE(history->GetTake(ctx.get(), take_req, &resp).ok());
    frames.insert(frames.end(), resp.frames().begin(), resp.frames().end());
    if (resp.next_after_sequence() == 0) break;
    take_req.set_after_sequence(resp.next_after_sequence());
  }
  REQUIRE(frames.size() == sent);
  std::uint32_t next_marker = 1;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    REQUIRE(frames[i].frame().sequence() == i + 1);
    if (frames[i].milestone() != 0) CHECK(frames[i].milestone() == next_marker++);
  }
  CHECK(next_marker == milestones + 1);

  v1::FeedbackResponse feedback;
  ctx = Ctx(flow.patient_token);
  REQUIRE(history->GetFeedback(ctx.get(), get, &feedback).ok());
  CHECK(feedback.json() == feedback_json);
  CHECK(!feedback.table().empty());

  v1::GetProgressRequest progress_req;
  progress_req.set_patient_id(flow.patient);
  v1::GetProgressResponse progress;
  ctx = Ctx(flow.therapist_token);
  REQUIRE(history->GetProgress(ctx.get(), progress_req, &progress).ok());
  REQUIRE(progress.points_size() == 1);
  CHECK(progress.points(0).score() == Approx(done.score()));

  v1::ExportTakeRequest export_req;
  export_req.set_session_id(started.id());
  export_req.set_format("csv");
  v1::ExportTakeResponse exported;
  ctx = Ctx(flow.therapist_token);
  REQUIRE(history->ExportTake(ctx.get(), export_req, &exported).ok());
  auto csv = TakeFromCsv(exported.content(), TakeInfo{});
  INFO(csv.status().message());
  REQUIRE(csv.ok());
  CHECK(csv->frames.size() == sent);
  export_req.set_format("bvh");
  ctx = Ctx(flow.therapist_token);
  REQUIRE(history->ExportTake(ctx.get(), export_req, &exported).ok());
  CHECK(exported.content().rfind("HIERARCHY", 0) == 0);
  export_req.set_format("opensense");
  ctx = Ctx(flow.therapist_token);
  REQUIRE(history->ExportTake(ctx.get(), export_req, &exported).ok());
  CHECK(exported.file_name() == "session-" + std::to_string(started.id()) + ".sto");
  auto sto = TakeFromOpenSense(exported.content(), exported.file_name(), TakeInfo{});
  INFO(sto.status().message());
  REQUIRE(sto.ok());
  CHECK(sto->frames.size() == sent);

  // The streamed export: the same bytes for each format, in bounded pieces, the name first.
  for (const char* format : {"csv", "bvh", "opensense", "take"}) {
    INFO(format);
    export_req.set_format(format);
    ctx = Ctx(flow.therapist_token);
    REQUIRE(history->ExportTake(ctx.get(), export_req, &exported).ok());
    auto stream_ctx = Ctx(flow.therapist_token);
    auto reader = history->ExportTakeStream(stream_ctx.get(), export_req);
    v1::ExportTakeChunk chunk;
    std::string joined;
    int pieces = 0;
    while (reader->Read(&chunk)) {
      CHECK(chunk.data().size() <= (256u << 10));
      CHECK(chunk.file_name() == (pieces == 0 ? exported.file_name() : ""));
      joined += chunk.data();
      ++pieces;
    }
    REQUIRE(reader->Finish().ok());
    if (std::string(format) == "take") {
      // Its header holds the time of the export, which may have ticked between the two.
      auto a = DecodeTake(joined), b = DecodeTake(exported.content());
      REQUIRE(a.ok());
      REQUIRE(b.ok());
      CHECK(a->frames.size() == sent);
      CHECK(joined.size() == exported.content().size());
    } else {
      CHECK(joined == exported.content());
    }
    if (std::string(format) == "csv") CHECK(pieces > 1);
  }
  export_req.set_format("pdf");
  auto bad_ctx = Ctx(flow.therapist_token);
  auto bad = history->ExportTakeStream(bad_ctx.get(), export_req);
  v1::ExportTakeChunk none;
  CHECK_FALSE(bad->Read(&none));
  CHECK(bad->Finish().error_code() == grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_CASE("live session: a calibration request reaches the connected agent") {
  Flow flow;
  const v1::Session started = flow.Start(v1::SESSION_MODE_LIVE);
  auto sessions = flow.server.sessions();
  v1::CalibrationRequest req;
  req.set_session_id(started.id());
  req.set_kind(v1::CALIBRATION_KIND_HEADING_RESET);
  v1::CalibrationResponse resp;
  auto ctx = Ctx(flow.therapist_token);
  REQUIRE(sessions->RequestCalibration(ctx.get(), req, &resp).ok());
  CHECK_FALSE(resp.delivered());  // no agent yet

  TestAgent agent(*sessions, flow.patient_token, started.id());
  REQUIRE(agent.ready());
  ctx = Ctx(flow.therapist_token);
  REQUIRE(sessions->RequestCalibration(ctx.get(), req, &resp).ok());
  CHECK(resp.delivered());
  CHECK(agent.WaitForCalibration(10s));
}

TEST_CASE("live session: expert playback streams the expert take to a watcher") {
  Flow flow;
  const v1::Session started = flow.Start(v1::SESSION_MODE_EXPERT_PLAYBACK);
  auto sessions = flow.server.sessions();
  TestWatcher watcher(*sessions, flow.patient_token, started.id());
  // The first second of the expert, at its own pace.
  REQUIRE(watcher.WaitFor(
      [](const auto& events) {
        return std::count_if(events.begin(), events.end(),
                             [](const auto& e) { return e.has_expert(); }) >= 50;
      },
      10s));
  const auto events = watcher.events();
  REQUIRE(events[0].has_session());
  CHECK(events[1].expert().sequence() == 1);
}

}  // namespace
// The coach's help (issue 12): a player who cannot hold a pose is told what to change and let go
// on, the skip recorded in the feedback and the exported take; passed holds send the agent drift
// corrections.

TEST_CASE(
    "live session: a pose that does not come gets hints, then the player goes on, recorded as "
    "skipped") {
  Flow c;
  const v1::Session started = c.Start(v1::SESSION_MODE_LIVE);
  auto sessions = c.server.sessions();
  TestWatcher watcher(*sessions, c.therapist_token, started.id());
  REQUIRE(watcher.WaitForEvents(1, 10s));

  // The left forearm 90 degrees off in the prayer pose (and on into the next segment, so it is
  // held at the milestone): no widening reaches it.
  SyntheticPlayerOptions o;
  JointFault f;
  f.segment = Segment::kForearmL;
  f.degrees = 90;
  f.in_segments = {1, 2};
  o.faults = {f};
  const Take player = MakeSyntheticPlayer(SunExpert(), o);
  TestAgent agent(*sessions, c.patient_token, started.id());
  REQUIRE(agent.ready());
  FollowCoach(agent, player, 6000);
  REQUIRE(watcher.WaitFor(Finished, 20s));

  // The agent and the watcher heard the hints and the skip.
  std::vector<v1::MilestoneEvent> assists;
  bool skipped = false;
  for (const v1::MilestoneEvent& m : agent.milestones()) {
    if (m.kind() == v1::MilestoneEvent::KIND_ASSIST) assists.push_back(m);
    if (m.kind() == v1::MilestoneEvent::KIND_COMPLETED && m.number() == 1) skipped = m.skipped();
    if (m.kind() == v1::MilestoneEvent::KIND_COMPLETED && m.number() > 1) CHECK_FALSE(m.skipped());
  }
  CHECK(skipped);
  REQUIRE(assists.size() == 4);
  for (const auto& a : assists) {
    CHECK(a.number() == 1);
    CHECK(a.hint().find("left") != std::string::npos);
  }
  const auto events = watcher.events();
  const auto heard = std::count_if(events.begin(), events.end(), [](const v1::WatchEvent& e) {
    return e.has_milestone() && e.milestone().kind() == v1::MilestoneEvent::KIND_ASSIST;
  });
  CHECK(heard == 4);
  float widest = 0;
  bool hint_shown = false;
  for (const v1::WatchEvent& e : events) {
    if (!e.has_gate() || e.gate().milestone() != 1) continue;
    widest = std::max(widest, e.gate().tolerance_deg());
    hint_shown |= !e.gate().hint().empty();
  }
  CHECK(widest == 25.0f);
  CHECK(hint_shown);

  // The feedback says so, and the take exported as a take file carries it.
  auto history = c.server.history();
  v1::GetSessionRequest get;
  get.set_session_id(started.id());
  v1::FeedbackResponse feedback;
  auto ctx = Ctx(c.therapist_token);
  REQUIRE(history->GetFeedback(ctx.get(), get, &feedback).ok());
  auto fb = FeedbackFromJson(feedback.json());
  REQUIRE(fb.ok());
  CHECK(fb->segments[0].skipped);
  CHECK(fb->segments[0].gate_tolerance_deg == 25.0);
  for (std::size_t k = 1; k < fb->segments.size(); ++k) {
    CHECK_FALSE(fb->segments[k].skipped);
    CHECK(fb->segments[k].gate_tolerance_deg == 15.0);
  }
  CHECK(feedback.table().find("| skipped") != std::string::npos);
  v1::ExportTakeRequest export_req;
  export_req.set_session_id(started.id());
  export_req.set_format("take");
  v1::ExportTakeResponse exported;
  ctx = Ctx(c.therapist_token);
  REQUIRE(history->ExportTake(ctx.get(), export_req, &exported).ok());
  auto take = DecodeTake(exported.content());
  REQUIRE(take.ok());
  CHECK(take->info.skipped_milestones == std::vector<std::uint32_t>{1});
  // It carries what the gate did at every milestone: the first skipped after 40 s at the widest
  // tolerance, the others held within their own.
  const Routine sun = *BuiltinRoutine("sun-salutation");
  REQUIRE(take->info.gate.size() == sun.milestones.size());
  for (const GateRecord& r : take->info.gate) {
    CAPTURE(r.milestone);
    const GateConfig& gate = sun.milestones[r.milestone - 1].gate;
    CHECK(r.skipped == (r.milestone == 1));
    CHECK(r.tolerance_deg == (r.milestone == 1 ? gate.widen_max_deg : gate.tolerance_deg));
    CHECK(r.required_hold_s == gate.hold_s);
    CHECK(r.waited_s == Approx(fb->segments[r.milestone - 1].timing.wait_s).margin(5e-4));
    if (r.milestone == 1) CHECK(r.waited_s >= gate.skip_after_s);
  }
  // Rated with them against the server's expert take, the exported take gives the feedback the
  // server stored, to the last digit; the streamed export carries the same records.
  v1::GetRoutineRequest routine_req;
  routine_req.set_id("sun-salutation");
  v1::Routine routine;
  ctx = Ctx(c.therapist_token);
  REQUIRE(c.server.routines()->GetRoutine(ctx.get(), routine_req, &routine).ok());
  auto expert = DecodeTake(routine.expert_take());
  REQUIRE(expert.ok());
  auto again = ComputeFeedback(*expert, *take, FeedbackOptionsFor(take->info));
  REQUIRE(again.ok());
  CHECK(FeedbackToJson(*again) == feedback.json());
  CHECK(FeedbackTable(*again) == feedback.table());
  ctx = Ctx(c.therapist_token);
  auto stream = history->ExportTakeStream(ctx.get(), export_req);
  std::string streamed;
  v1::ExportTakeChunk chunk;
  while (stream->Read(&chunk)) streamed += chunk.data();
  REQUIRE(stream->Finish().ok());
  auto streamed_take = DecodeTake(streamed);
  REQUIRE(streamed_take.ok());
  CHECK(streamed_take->info.gate == take->info.gate);
  CHECK(streamed_take->frames.size() == take->frames.size());
}

TEST_CASE(
    "live session: passed holds send the agent a drift correction for the sensor that drifts") {
  Flow c;
  const v1::Session started = c.Start(v1::SESSION_MODE_LIVE);
  auto sessions = c.server.sessions();
  SyntheticPlayerOptions o;
  o.segment_drift_deg_per_min[Index(Segment::kThighL)] = 6.0;  // this agent never applies them
  o.noise_deg = 0.2;  // FollowCoach holds a pose by sending one noisy frame again and again
  const Take player = MakeSyntheticPlayer(SunExpert(), o);
  TestAgent agent(*sessions, c.patient_token, started.id());
  REQUIRE(agent.ready());
  FollowCoach(agent, player);
  REQUIRE(agent.WaitForMilestone(v1::MilestoneEvent::KIND_FINISHED, 0, 20s));

  const auto corrections = agent.corrections();
  REQUIRE(corrections.size() >= 6);
  const int thigh = static_cast<int>(Index(Segment::kThighL));
  double thigh_against_the_rest = 0;
  std::uint32_t last_milestone = 0;
  for (const v1::HeadingCorrection& h : corrections) {
    REQUIRE(h.segment_deg_size() == 10);
    CHECK(h.milestone() > last_milestone);
    last_milestone = h.milestone();
    // The other nine turn together (a turn of the whole body, which the coach ignores), the
    // thigh against them; nothing by more than the bound.
    double others = 0;
    for (int s = 0; s < 10; ++s) {
      CAPTURE(s, h.milestone());
      CHECK(std::abs(h.segment_deg(s)) <= 5.0f);
      if (s != thigh) others += h.segment_deg(s) / 9.0;
    }
    for (int s = 0; s < 10; ++s) {
      if (s != thigh) CHECK(std::abs(h.segment_deg(s) - others) < 1.0);
    }
    thigh_against_the_rest += h.segment_deg(thigh) - others;
  }
  // Each hold turns the thigh back against the rest by what it drifted (the agent here never
  // applies it, so the server sees the whole drift again each time).
  CHECK(thigh_against_the_rest < -5);
}

}  // namespace emotion::testing

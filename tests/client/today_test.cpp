// The client's today screen (docs/client.md, "Today") against the real server: the patient's
// programme as the server reckons it, Start running a live session that a real agent stream
// follows to the end, the rating after it stored with the session, and the comparison with the
// patient's own sessions; then emotion-client --today headless, as a patient's desktop opens it.
#include "model/today.h"

#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <thread>

#include "emotion/routine.h"
#include "image/png.h"
#include "remote/proto_convert.h"
#include "remote/today.h"
#include "server_fixture.h"
#include "test_agent.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;
using render::TodayPhase;
using render::TodayPress;
using render::TodayState;

// Unix seconds of a UTC time.
std::int64_t Utc(int y, unsigned m, unsigned d, int hour) {
  const std::chrono::sys_days day{std::chrono::year(y) / m / d};
  return std::chrono::duration_cast<std::chrono::seconds>(day.time_since_epoch()).count() +
         hour * 3600;
}

// A patient with a prescription of "reach" three times a week from Monday 4 January 2027, whose
// client is logged in through a token file; the server's clock on Wednesday the 6th.
struct Home {
  TestServer server{[](server::ServerOptions& o) { o.accounts.token_ttl_s = 30 * 86400; }};
  TempDir dir;
  std::int64_t patient = 0;
  std::string patient_token, therapist_token, token_file;
  Take expert;

  Home() {
    patient = server.CreateAccount("pat", v1::ROLE_PLAYER);
    const std::int64_t therapist = server.CreateAccount("ther", v1::ROLE_THERAPIST);
    server.Assign(therapist, patient);
    server.clock().now = Utc(2027, 1, 6, 15);
    patient_token = server.Login("pat");
    therapist_token = server.Login("ther");
    expert = server.UploadRoutine(therapist_token, kReachRoutine);

    v1::PrescribeRequest req;
    req.set_patient_id(patient);
    v1::Prescription* p = req.mutable_prescription();
    v1::PrescribedRoutine* r = p->add_routines();
    r->set_routine_id("reach");
    r->set_tolerance_deg(20);
    r->set_hold_s(0.5);
    p->set_times_per_week(3);
    p->set_from("2027-01-04");
    p->set_until("2027-03-28");
    p->set_note("Slowly into the bend.");
    v1::PrescriptionVersion version;
    auto pctx = Ctx(therapist_token);
    REQUIRE(server.programmes()->Prescribe(pctx.get(), req, &version).ok());

    token_file = dir.file("token");
    std::ofstream(token_file) << "127.0.0.1:" << server.port() << "\n" << patient_token << "\n";
  }

  std::unique_ptr<render::HomeProgramme> Connect() const {
    render::RemoteOptions o;
    o.token_file = token_file;
    o.agent = "off";
    auto home = render::HomeProgramme::Connect(o);
    REQUIRE(home.ok());
    return std::move(home).value();
  }

  v1::SessionOutcome Newest() const {
    v1::Programme out;
    auto ctx = Ctx(patient_token);
    REQUIRE(server.programmes()->GetProgramme(ctx.get(), v1::GetProgrammeRequest(), &out).ok());
    REQUIRE(out.recent_size() > 0);
    return out.recent(0);
  }

  // The patient's agent follows the coach through session `id` to its end.
  void Perform(std::int64_t id) {
    TestAgent agent(*server.sessions(), patient_token, id);
    REQUIRE(agent.ready());
    FollowCoach(agent, expert, 600);
    REQUIRE(agent.WaitForMilestone(v1::MilestoneEvent::KIND_FINISHED, 0, 30s));
    REQUIRE(agent.Finish().ok());
  }
};

TodayPress Start(const std::string& routine) {
  TodayPress p;
  p.start = routine;
  return p;
}

}  // namespace

TEST_CASE("today: Start runs a live session, its rating is stored, and the next screen compares",
          "[remote][today]") {
  Home h;
  auto home = h.Connect();
  TodayState state;
  TodayPress refresh;
  refresh.refresh = true;
  CHECK(render::StepToday(state, *home, refresh, false, 0).home);
  const render::TodayView& v = state.view;
  CHECK(v.prescribed);
  CHECK(v.today == "2027-01-06");
  CHECK(render::DueLine(v) == "A session is due today.");
  CHECK(v.note == "Slowly into the bend.");
  REQUIRE(v.routines.size() == 1);
  CHECK(v.routines[0].routine_id == "reach");
  CHECK(v.routines[0].title == "Reach and bend");
  CHECK(v.routines[0].tolerance_deg == 20);
  CHECK(v.recent.empty());
  CHECK(render::OwnSummary(v).empty());

  // Start: a live session of the routine, to watch; nothing else happens until it is over.
  const render::TodayStep started = render::StepToday(state, *home, Start("reach"), false, 1);
  REQUIRE(started.watch);
  CHECK(state.phase == TodayPhase::kSession);
  const v1::Session session = h.server.GetSession(h.patient_token, *started.watch);
  CHECK(session.routine_id() == "reach");
  CHECK(session.state() == v1::SESSION_STATE_ACTIVE);
  CHECK_FALSE(render::StepToday(state, *home, TodayPress(), false, 2).home);
  CHECK(state.phase == TodayPhase::kSession);
  // Until its watch is open, a finished view is the expert playing behind the programme.
  render::StepToday(state, *home, TodayPress(), true, 2.5);
  CHECK(state.phase == TodayPhase::kSession);
  state.watching = true;

  // The routine is done: the rating is asked. Save is tried again while the server still stores
  // the feedback, then the programme is read again and the comparison said.
  h.Perform(*started.watch);
  render::StepToday(state, *home, TodayPress(), true, 3);
  REQUIRE(state.phase == TodayPhase::kRating);
  TodayPress save;
  save.rate = std::make_pair(4, 1);
  render::TodayStep saved = render::StepToday(state, *home, save, false, 4);
  for (double now = 5; state.phase == TodayPhase::kRating && now < 30; now += 1) {
    INFO(state.result);
    REQUIRE(state.pending);
    std::this_thread::sleep_for(100ms);
    saved = render::StepToday(state, *home, TodayPress(), false, now);
  }
  INFO(state.result);
  REQUIRE(state.phase == TodayPhase::kToday);
  CHECK(saved.home);
  CHECK(state.result ==
        "Thank you. Effort 4 (somewhat strong), pain 1 (mild), saved with session " +
            std::to_string(*started.watch) + ".");
  const v1::SessionOutcome rated = h.Newest();
  CHECK(rated.session_id() == *started.watch);
  CHECK(rated.rated());
  CHECK(rated.exertion() == 4);
  CHECK(rated.pain() == 1);
  REQUIRE(state.view.recent.size() == 1);
  CHECK(state.view.recent[0].exertion == 4);
  CHECK(state.view.recent[0].score == Approx(rated.score()));
  CHECK(saved.say == "Your first session scored " + std::to_string(std::lround(rated.score())) +
                         ". The next ones will be measured against it.");
  CHECK(render::DueLine(state.view) != "A session is due today.");  // today's is done
  CHECK(state.view.done_this_week == 1);

  // The next day a session ended early with End session: rated or not, it has no score, and
  // Not now goes back without a rating.
  h.server.clock().now = Utc(2027, 1, 7, 15);
  const render::TodayStep second = render::StepToday(state, *home, Start("reach"), false, 40);
  REQUIRE(second.watch);
  TodayPress end;
  end.end = true;
  render::StepToday(state, *home, end, false, 41);
  CHECK(state.phase == TodayPhase::kRating);
  CHECK(h.server.GetSession(h.patient_token, *second.watch).state() == v1::SESSION_STATE_ENDED);
  TodayPress skip;
  skip.skip = true;
  const render::TodayStep skipped = render::StepToday(state, *home, skip, false, 42);
  CHECK(skipped.home);
  CHECK(skipped.say.empty());       // nothing new to compare
  CHECK(state.compare_until == 0);  // and nothing to wait for: it is over, without a score
  CHECK(state.phase == TodayPhase::kToday);
  REQUIRE(state.view.recent.size() == 2);
  CHECK(state.view.recent[0].id == *second.watch);
  CHECK(state.view.recent[0].over);
  CHECK(std::isnan(state.view.recent[0].score));
  CHECK(state.view.recent[0].exertion == -1);
  CHECK_FALSE(h.Newest().rated());
  CHECK(render::ProgressLine(state.view).size() == 1);

  // The day after, a routine done to its end and Not now pressed at once, while the server may
  // still be storing its feedback: the comparison is said once the programme has its score.
  h.server.clock().now = Utc(2027, 1, 8, 15);
  const render::TodayStep third = render::StepToday(state, *home, Start("reach"), false, 43);
  REQUIRE(third.watch);
  state.watching = true;
  h.Perform(*third.watch);
  render::StepToday(state, *home, TodayPress(), true, 44);
  REQUIRE(state.phase == TodayPhase::kRating);
  render::TodayStep said = render::StepToday(state, *home, skip, false, 45);
  CHECK(said.home);
  for (double now = 46; said.say.empty() && state.compare_until > 0 && now < 80; now += 1) {
    std::this_thread::sleep_for(100ms);
    said = render::StepToday(state, *home, TodayPress(), false, now);
  }
  CHECK(state.compare_until == 0);
  REQUIRE(state.view.recent.size() == 3);
  CHECK(state.view.recent[0].id == *third.watch);
  CHECK(said.say == render::OwnSummary(state.view));
  CHECK_THAT(said.say, Catch::StartsWith("You scored "));

  // A routine the server does not know: the screen says why, and stays.
  render::StepToday(state, *home, Start("nowhere"), false, 90);
  CHECK(state.phase == TodayPhase::kToday);
  CHECK(state.result.find("the session did not start") != std::string::npos);
  CHECK(state.result.find("nowhere") != std::string::npos);
}

TEST_CASE("today: what the server sends is bounded and checked before it is shown",
          "[remote][today]") {
  v1::Programme p;
  p.set_today("2027-01-06 and more");
  p.set_week_percent(std::nan(""));
  p.set_four_weeks_percent(250);
  p.set_due_this_week(1000000);
  for (int i = 0; i < 40; ++i) {
    v1::SessionOutcome* o = p.add_recent();
    o->set_session_id(i + 1);
    o->set_state(v1::SESSION_STATE_FINISHED);
    o->set_score(i == 0 ? 180 : 70);
    o->set_rated(true);
    o->set_exertion(i == 0 ? 11 : 5);
    o->set_pain(2);
  }
  v1::ListRoutinesResponse listed;
  for (int i = 0; i < 30; ++i) {
    v1::Routine* r = listed.add_routines();
    r->set_id("r" + std::to_string(i));
    r->set_title(std::string(500, 't'));
  }
  const render::TodayView v = render::TodayFromProto(p, listed);
  CHECK(v.today == "2027-01-06");
  CHECK(v.week_percent == 0);
  CHECK(v.four_weeks_percent == 100);
  CHECK(v.due_this_week == 14);
  CHECK_FALSE(v.prescribed);
  CHECK(render::DueLine(v) == "No programme has been prescribed yet.");
  CHECK(render::WeekLine(v).empty());
  // Without a prescription the routines listed are offered, at most 20, titles cut to 200 bytes.
  REQUIRE(v.routines.size() == render::kMaxTodayRoutines);
  CHECK(v.routines[0].title.size() == 200);
  REQUIRE(v.recent.size() == render::kMaxTodaySessions);
  CHECK(std::isnan(v.recent[0].score));  // 180 is no score
  CHECK(v.recent[0].exertion == -1);     // nor 11 a rating
  CHECK(v.recent[0].pain == 2);
  CHECK(v.recent[1].score == 70);
  CHECK(render::ProgressLine(v, 5).size() == 5);
}

namespace {

// emotion-client with `args`, in a virtual X display: its exit code and what it printed.
std::pair<int, std::string> RunClient(const TempDir& dir, const std::string& args) {
  const std::string out = dir.file("out.txt");
  const std::string cmd = "xvfb-run -a -n " + std::to_string(100 + getpid() % 800) +
                          " -s '-screen 0 1024x768x24' " + EMOTION_CLIENT_PATH + " " + args +
                          " > " + out + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, text.str()};
}

}  // namespace

TEST_CASE("emotion-client --today headless: the programme as the patient's desktop opens it",
          "[remote][today]") {
  Home h;
  const std::string png = h.dir.file("today.png");
  const auto [rc, text] =
      RunClient(h.dir, "--today --token-file " + h.token_file + " --headless --screenshot " + png +
                           " --size 960x540 --wav " + h.dir.file("today.wav"));
  INFO(text);
  REQUIRE(rc == 0);
  CHECK(text.find("today 2027-01-06: A session is due today.") != std::string::npos);
  CHECK(text.find("This week: 0 of ") != std::string::npos);
  CHECK(text.find("start: reach (Reach and bend) within 20 degrees") != std::string::npos);
  // The expert behind the programme says nothing: only a session started from it speaks.
  CHECK(text.find("wav " + h.dir.file("today.wav") + ": 0 prompts") != std::string::npos);
  Result<render::Image> img = render::ReadPng(png);
  REQUIRE(img.ok());
  CHECK(img->width == 960);
  // The today panel covers the middle of the window: ImGui's light window over the floor, which
  // is darker beside it.
  auto brightness = [&](int x, int y) {
    const render::Image::Rgb c = img->At(x, y);
    return int(c.r) + c.g + c.b;
  };
  INFO("panel " << brightness(200, 450) << ", floor " << brightness(40, 450));
  CHECK(brightness(200, 450) > 690);
  CHECK(brightness(200, 450) > brightness(40, 450) + 60);

  // Not logged in: a clear error, not an empty screen.
  const auto [no_login, why] = RunClient(
      h.dir, "--today --token-file " + h.dir.file("none") + " --headless --screenshot " + png);
  INFO(why);
  CHECK(no_login == 1);
  CHECK(why.find("emotion-client: ") != std::string::npos);
  CHECK(why.find(h.dir.file("none")) != std::string::npos);

  // --today starts its own sessions: with --session it is refused before anything opens.
  const auto [both, refused] = RunClient(h.dir, "--today --session 3");
  INFO(refused);
  CHECK(both == 2);
  CHECK(refused.find("--today starts its own sessions") != std::string::npos);
}

}  // namespace emotion::testing

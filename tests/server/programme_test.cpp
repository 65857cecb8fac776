// The home programme through the real server (docs/programme.md): a therapist's prescription in
// versions, each live session recording the version and gate it ran under, the patient's rating,
// adherence over a calendar on the server's clock (set by the test, in the patient's time zone),
// and the gate's progression as a simulated patient's scores rise and fall. The patients follow a
// short routine of two poses through a real agent stream, so every session is scored by the coach.
#include <catch2/catch.hpp>
#include <cmath>
#include <thread>

#include "emotion/routine.h"
#include "emotion/take_file.h"
#include "server_fixture.h"
#include "test_agent.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;

// Unix seconds of a UTC time.
std::int64_t Utc(int y, unsigned m, unsigned d, int hour, int minute = 0) {
  const std::chrono::sys_days day{std::chrono::year(y) / m / d};
  return std::chrono::duration_cast<std::chrono::seconds>(day.time_since_epoch()).count() +
         hour * 3600 + minute * 60;
}

struct Clinic {
  // The test moves the server's clock over weeks: the log-ins last as long.
  TestServer server{[](server::ServerOptions& o) { o.accounts.token_ttl_s = 300 * 86400; }};
  std::int64_t patient = 0, therapist = 0;
  std::string patient_token, therapist_token;
  Take expert;  // copied exactly: a good session
  Take stiff;   // standing still through it: every pose let go, a poor session

  Clinic() {
    patient = server.CreateAccount("pat", v1::ROLE_PLAYER);
    therapist = server.CreateAccount("ther", v1::ROLE_THERAPIST);
    server.Assign(therapist, patient);
    patient_token = server.Login("pat");
    therapist_token = server.Login("ther");
    expert = server.UploadRoutine(therapist_token, kReachRoutine);
    stiff = expert;
    for (Frame& f : stiff.frames) f.pose = expert.frames.front().pose;
  }

  v1::Prescription Weekly(double tolerance_deg) const {
    v1::Prescription p;
    v1::PrescribedRoutine* r = p.add_routines();
    r->set_routine_id("reach");
    r->set_tolerance_deg(tolerance_deg);
    r->set_hold_s(0.5);
    p.set_times_per_week(3);
    p.set_from("2027-01-04");
    p.set_until("2027-03-28");
    p.set_time_zone("America/New_York");
    return p;
  }

  grpc::Status Prescribe(const v1::Prescription& p, v1::PrescriptionVersion* out,
                         const std::string& token = "") const {
    v1::PrescribeRequest req;
    req.set_patient_id(patient);
    *req.mutable_prescription() = p;
    auto ctx = Ctx(token.empty() ? therapist_token : token);
    return server.programmes()->Prescribe(ctx.get(), req, out);
  }

  v1::Programme Programme() const {
    v1::GetProgrammeRequest req;
    v1::Programme out;
    auto ctx = Ctx(patient_token);
    const grpc::Status s = server.programmes()->GetProgramme(ctx.get(), req, &out);
    INFO(s.error_message());
    REQUIRE(s.ok());
    return out;
  }

  std::vector<v1::PrescriptionVersion> Versions() const {
    v1::ListPrescriptionsRequest req;
    req.set_patient_id(patient);
    v1::ListPrescriptionsResponse out;
    auto ctx = Ctx(therapist_token);
    REQUIRE(server.programmes()->ListPrescriptions(ctx.get(), req, &out).ok());
    return {out.versions().begin(), out.versions().end()};
  }

  std::int64_t Start() {
    v1::StartSessionRequest start;
    start.set_routine_id("reach");
    start.set_mode(v1::SESSION_MODE_LIVE);
    v1::Session session;
    auto ctx = Ctx(patient_token);
    const grpc::Status s = server.sessions()->StartSession(ctx.get(), start, &session);
    INFO(s.error_message());
    REQUIRE(s.ok());
    return session.id();
  }

  // A live session at `unix_s` on the server's clock, the patient acting out `player` to the
  // end; returns it once its feedback is stored.
  v1::Session Run(const Take& player, std::int64_t unix_s) {
    server.clock().now = unix_s;
    const std::int64_t id = Start();
    auto sessions = server.sessions();
    {
      TestAgent agent(*sessions, patient_token, id);
      REQUIRE(agent.ready());
      FollowCoach(agent, player, 600);
      REQUIRE(agent.WaitForMilestone(v1::MilestoneEvent::KIND_FINISHED, 0, 30s));
      REQUIRE(agent.Finish().ok());
    }
    const auto deadline = std::chrono::steady_clock::now() + 30s;
    for (;;) {
      v1::Session s = server.GetSession(patient_token, id);
      if (s.state() == v1::SESSION_STATE_FINISHED) return s;
      REQUIRE(std::chrono::steady_clock::now() < deadline);
      std::this_thread::sleep_for(10ms);
    }
  }

  // A live session at `unix_s` that the patient ends before the routine's end.
  std::int64_t RunEndedEarly(std::int64_t unix_s) {
    server.clock().now = unix_s;
    const std::int64_t id = Start();
    v1::EndSessionRequest req;
    req.set_session_id(id);
    v1::Session ended;
    auto ctx = Ctx(patient_token);
    REQUIRE(server.sessions()->EndSession(ctx.get(), req, &ended).ok());
    return id;
  }

  // What the gate held the session's player to at each milestone: the stored take's records.
  std::vector<GateRecord> Gate(std::int64_t session_id) const {
    v1::ExportTakeRequest req;
    req.set_session_id(session_id);
    req.set_format("take");
    v1::ExportTakeResponse exported;
    auto ctx = Ctx(patient_token);
    REQUIRE(server.history()->ExportTake(ctx.get(), req, &exported).ok());
    auto take = DecodeTake(exported.content());
    REQUIRE(take.ok());
    return take->info.gate;
  }

  grpc::Status Rate(std::int64_t session_id, std::uint32_t exertion, std::uint32_t pain) const {
    v1::RateSessionRequest req;
    req.set_session_id(session_id);
    req.set_exertion(exertion);
    req.set_pain(pain);
    v1::RateSessionResponse out;
    auto ctx = Ctx(patient_token);
    return server.programmes()->RateSession(ctx.get(), req, &out);
  }
};

TEST_CASE("programme: a change is a new version, and a session runs under the newest") {
  Clinic c;
  c.server.clock().now = Utc(2027, 1, 3, 12);
  v1::PrescriptionVersion first, second;
  v1::Prescription p = c.Weekly(20);
  p.set_note("Slowly into the bend; stop if the knee hurts.");
  REQUIRE(c.Prescribe(p, &first).ok());
  CHECK(first.version() == 1);
  CHECK(first.created_by() == c.therapist);
  CHECK(first.created_unix() == Utc(2027, 1, 3, 12));
  // Prescribing assigns: the patient sees the routine.
  v1::ListRoutinesRequest list;
  list.set_patient_id(c.patient);
  v1::ListRoutinesResponse routines;
  auto ctx = Ctx(c.patient_token);
  REQUIRE(c.server.routines()->ListRoutines(ctx.get(), list, &routines).ok());
  REQUIRE(routines.routines_size() == 1);
  CHECK(routines.routines(0).id() == "reach");

  // The therapist changes the tolerance and the days: version 2; version 1 is as it was.
  c.server.clock().now = Utc(2027, 1, 5, 9);
  p.mutable_routines(0)->set_tolerance_deg(25);
  p.clear_times_per_week();
  for (std::uint32_t d : {1u, 3u, 5u}) p.add_days(d);
  REQUIRE(c.Prescribe(p, &second).ok());
  CHECK(second.version() == 2);
  const auto versions = c.Versions();
  REQUIRE(versions.size() == 2);
  CHECK(versions[0].version() == 2);
  CHECK(versions[0].prescription().days_size() == 3);
  CHECK(versions[0].prescription().routines(0).tolerance_deg() == 25);
  CHECK(versions[1].version() == 1);
  CHECK(versions[1].prescription().times_per_week() == 3);
  CHECK(versions[1].prescription().days_size() == 0);
  CHECK(versions[1].prescription().routines(0).tolerance_deg() == 20);
  CHECK(versions[1].prescription().note() == p.note());
  CHECK(versions[1].prescription().time_zone() == "America/New_York");

  // The session runs with version 2's gate, and its stored take says so at every milestone.
  const v1::Session done = c.Run(c.expert, Utc(2027, 1, 6, 15));
  const v1::Programme programme = c.Programme();
  REQUIRE(programme.current().version() == 2);
  REQUIRE(programme.recent_size() == 1);
  CHECK(programme.recent(0).session_id() == done.id());
  CHECK(programme.recent(0).prescription_version() == 2);
  CHECK(programme.recent(0).gate_tolerance_deg() == 25);
  CHECK(programme.recent(0).state() == v1::SESSION_STATE_FINISHED);
  CHECK(programme.recent(0).score() == Approx(done.score()));
  const std::vector<GateRecord> gate = c.Gate(done.id());
  REQUIRE(gate.size() == 2);
  for (const GateRecord& g : gate) {
    CHECK(g.tolerance_deg == 25);
    CHECK(g.required_hold_s == 0.5);
  }

  // The patient says how it felt; a second rating replaces the first.
  CHECK_FALSE(programme.recent(0).rated());
  REQUIRE(c.Rate(done.id(), 5, 2).ok());
  REQUIRE(c.Rate(done.id(), 6, 3).ok());
  const v1::SessionOutcome rated = c.Programme().recent(0);
  CHECK(rated.rated());
  CHECK(rated.exertion() == 6);
  CHECK(rated.pain() == 3);
  CHECK(c.Rate(done.id(), 11, 0).error_code() == grpc::StatusCode::INVALID_ARGUMENT);
  CHECK(c.Rate(done.id(), 0, 12).error_code() == grpc::StatusCode::INVALID_ARGUMENT);
  CHECK(c.Programme().recent(0).exertion() == 6);
  // A session still running is rated when it is over.
  const std::int64_t running = c.Start();
  CHECK(c.Rate(running, 3, 0).error_code() == grpc::StatusCode::FAILED_PRECONDITION);
}

TEST_CASE("programme: a prescription that breaks a rule is refused, naming the field") {
  Clinic c;
  struct Bad {
    const char* what;
    std::function<void(v1::Prescription&)> change;
  };
  const std::vector<Bad> bad = {
      {"routines[0].tolerance_deg", [](auto& p) { p.mutable_routines(0)->set_tolerance_deg(0); }},
      {"routines[0].hold_s", [](auto& p) { p.mutable_routines(0)->set_hold_s(61); }},
      {"routines: none", [](auto& p) { p.clear_routines(); }},
      {"routines[1].routine_id", [](auto& p) { *p.add_routines() = p.routines(0); }},
      {"routines[0].routine_id: routine 'nowhere' not found",
       [](auto& p) { p.mutable_routines(0)->set_routine_id("nowhere"); }},
      {"frequency", [](auto& p) { p.add_days(2); }},
      {"days[0]: 8 is not a day",
       [](auto& p) {
         p.clear_times_per_week();
         p.add_days(8);
       }},
      {"until: 2027-01-03 is before 2027-01-04", [](auto& p) { p.set_until("2027-01-03"); }},
      {"from: ", [](auto& p) { p.set_from("4 January 2027"); }},
      {"time_zone: 'Mars/Olympus_Mons'", [](auto& p) { p.set_time_zone("Mars/Olympus_Mons"); }},
      {"time_zone: '../../etc/passwd'", [](auto& p) { p.set_time_zone("../../etc/passwd"); }},
      {"note: longer than 2000", [](auto& p) { p.set_note(std::string(2001, 'x')); }},
      {"routines[0].progression: the bounds must hold",
       [](auto& p) {
         auto* g = p.mutable_routines(0)->mutable_progression();
         g->set_enabled(true);
         g->set_min_tolerance_deg(30);  // above the starting tolerance
       }},
  };
  for (const Bad& b : bad) {
    v1::Prescription p = c.Weekly(20);
    b.change(p);
    v1::PrescriptionVersion out;
    const grpc::Status s = c.Prescribe(p, &out);
    INFO(b.what << ": " << s.error_message());
    CHECK(s.error_code() != grpc::StatusCode::OK);
    CHECK(s.error_message().find(b.what) != std::string::npos);
  }
  CHECK(c.Versions().empty());
  // The patient does not prescribe for themselves; the rules held, the therapist does.
  v1::PrescriptionVersion out;
  CHECK(c.Prescribe(c.Weekly(20), &out, c.patient_token).error_code() ==
        grpc::StatusCode::PERMISSION_DENIED);
  CHECK(c.Versions().empty());
  REQUIRE(c.Prescribe(c.Weekly(20), &out).ok());
  CHECK(c.Versions().size() == 1);
}

TEST_CASE(
    "programme: adherence over a calendar, in the patient's time zone, on the server's clock") {
  Clinic c;
  c.server.clock().now = Utc(2027, 1, 1, 12);
  v1::PrescriptionVersion version;
  REQUIRE(c.Prescribe(c.Weekly(20), &version).ok());  // three a week from Monday 4 January
  // Before the programme: nothing is due, nothing is missed.
  v1::Programme before = c.Programme();
  CHECK(before.today() == "2027-01-01");
  CHECK_FALSE(before.in_programme());
  CHECK(before.due_this_week() == 0);
  CHECK(before.week_percent() == 100);

  // Week 1: Monday, Wednesday twice (one day), Friday: all three. New York is UTC-5 in January.
  c.Run(c.expert, Utc(2027, 1, 4, 15));
  c.Run(c.expert, Utc(2027, 1, 6, 14));
  c.Run(c.expert, Utc(2027, 1, 6, 23));
  c.Run(c.expert, Utc(2027, 1, 8, 16));
  // Week 2: one, at 21:00 on Monday in New York, which is Tuesday in UTC.
  c.Run(c.expert, Utc(2027, 1, 12, 2));
  // Wednesday of week 2, noon in New York: by Wednesday three a week asks for one (3 x 3/7).
  c.server.clock().now = Utc(2027, 1, 13, 17);
  v1::Programme week2 = c.Programme();
  CHECK(week2.today() == "2027-01-13");
  CHECK(week2.in_programme());
  CHECK(week2.recent(0).day() == "2027-01-11");
  CHECK(week2.due_this_week() == 3);
  CHECK(week2.done_this_week() == 1);
  CHECK(week2.left_this_week() == 2);
  CHECK(week2.week_percent() == 100);
  CHECK(week2.due_today());
  CHECK(week2.streak_weeks() == 1);  // week 1 got all it asked for
  // Over four weeks: week 1's three of three, and this week's one of one.
  CHECK(week2.four_weeks_percent() == 100);
  // The chart's weeks: eight, this one last, counted so far.
  REQUIRE(week2.weeks_size() == 8);
  CHECK(week2.weeks(7).monday() == "2027-01-11");
  CHECK(week2.weeks(7).due() == 3);
  CHECK(week2.weeks(7).done() == 1);
  CHECK(week2.weeks(6).monday() == "2027-01-04");
  CHECK(week2.weeks(6).done() == 3);
  CHECK(week2.weeks(5).due() == 0);  // before the programme

  // Week 3: one ended early, which is not a session done.
  c.RunEndedEarly(Utc(2027, 1, 19, 15));
  // Thursday of week 3 at 23:30 in New York (Friday in UTC): due by Thursday one (3 x 4/7),
  // none done; over four weeks 3 + 1 + 0 done of 3 + 3 + 1 due.
  c.server.clock().now = Utc(2027, 1, 22, 4, 30);
  v1::Programme week3 = c.Programme();
  CHECK(week3.today() == "2027-01-21");
  CHECK(week3.done_this_week() == 0);
  CHECK(week3.week_percent() == 0);
  CHECK(week3.four_weeks_percent() == Approx(100.0 * 4 / 7));
  CHECK(week3.streak_weeks() == 0);  // week 2 got one of three
  CHECK(week3.due_today());
  CHECK(week3.recent(0).state() == v1::SESSION_STATE_ENDED);
  CHECK(week3.recent_size() == 6);

  // A session that night: today is done, and the week so far is kept to.
  c.Run(c.expert, Utc(2027, 1, 22, 4, 40));
  v1::Programme after = c.Programme();
  CHECK(after.done_this_week() == 1);
  CHECK(after.week_percent() == 100);
  CHECK_FALSE(after.due_today());
  CHECK(after.recent(0).day() == "2027-01-21");
}

TEST_CASE(
    "programme: the patient list's figures in one call, as the calls one at a time give them") {
  Clinic c;
  const std::int64_t quiet = c.server.CreateAccount("quiet", v1::ROLE_PLAYER);
  const std::int64_t elsewhere = c.server.CreateAccount("elsewhere", v1::ROLE_PLAYER);
  c.server.Assign(c.therapist, quiet);  // `elsewhere` has no therapist
  c.server.clock().now = Utc(2027, 1, 1, 12);
  v1::PrescriptionVersion version;
  REQUIRE(c.Prescribe(c.Weekly(20), &version).ok());
  const double poor = c.Run(c.stiff, Utc(2027, 1, 4, 15)).score();
  const double good = c.Run(c.expert, Utc(2027, 1, 6, 15)).score();
  REQUIRE(good > poor);
  c.RunEndedEarly(Utc(2027, 1, 8, 15));
  c.server.clock().now = Utc(2027, 1, 9, 12);

  auto overviews = [&](const std::string& token, const std::vector<std::int64_t>& ids,
                       v1::ListPatientOverviewsResponse* out) {
    v1::ListPatientOverviewsRequest req;
    for (std::int64_t id : ids) req.add_patient_ids(id);
    req.set_since_unix(Utc(2027, 1, 5, 0));
    auto ctx = Ctx(token);
    return c.server.programmes()->ListPatientOverviews(ctx.get(), req, out);
  };
  v1::ListPatientOverviewsResponse both;
  const grpc::Status s = overviews(c.therapist_token, {quiet, c.patient}, &both);
  INFO(s.error_message());
  REQUIRE(s.ok());
  REQUIRE(both.patients_size() == 2);  // in the order asked
  const v1::PatientOverview& none = both.patients(0);
  CHECK(none.patient_id() == quiet);
  CHECK(none.sessions() == 0);
  CHECK(none.newest_state() == v1::SESSION_STATE_UNSPECIFIED);
  CHECK(none.recent_scores_size() == 0);
  CHECK_FALSE(none.programme().has_current());

  const v1::PatientOverview& o = both.patients(1);
  CHECK(o.patient_id() == c.patient);
  CHECK(o.sessions() == 3);
  CHECK(o.sessions_since() == 2);  // the 6th and the 8th
  CHECK(o.newest_state() == v1::SESSION_STATE_ENDED);
  CHECK(o.newest_started_unix() == Utc(2027, 1, 8, 15));
  REQUIRE(o.recent_scores_size() == 2);  // the finished ones, oldest first
  CHECK(o.recent_scores(0) == poor);
  CHECK(o.recent_scores(1) == good);
  // The programme is GetProgramme's, to the byte.
  v1::GetProgrammeRequest preq;
  preq.set_patient_id(c.patient);
  v1::Programme alone;
  auto ctx = Ctx(c.therapist_token);
  REQUIRE(c.server.programmes()->GetProgramme(ctx.get(), preq, &alone).ok());
  CHECK(o.programme().SerializeAsString() == alone.SerializeAsString());
  CHECK(o.programme().has_current());

  // Only whom the caller may see, all or nothing, and the bounds.
  v1::ListPatientOverviewsResponse out;
  grpc::Status refused = overviews(c.therapist_token, {c.patient, elsewhere}, &out);
  CHECK(refused.error_code() == grpc::StatusCode::PERMISSION_DENIED);
  CHECK_THAT(refused.error_message(), Catch::Contains("patient_ids[1]"));
  CHECK(overviews(c.server.admin_token(), {elsewhere}, &out).ok());
  CHECK(overviews(c.patient_token, {c.patient}, &out).error_code() ==
        grpc::StatusCode::PERMISSION_DENIED);
  CHECK(overviews(c.therapist_token, {}, &out).error_code() == grpc::StatusCode::INVALID_ARGUMENT);
  refused = overviews(c.therapist_token, {c.patient, c.patient}, &out);
  CHECK(refused.error_code() == grpc::StatusCode::INVALID_ARGUMENT);
  CHECK_THAT(refused.error_message(), Catch::Contains("twice"));
  refused = overviews(c.therapist_token, {0}, &out);
  CHECK_THAT(refused.error_message(), Catch::Contains("patient_ids[0] must be positive"));
  refused = overviews(c.server.admin_token(), std::vector<std::int64_t>(201, c.patient), &out);
  CHECK(refused.error_code() == grpc::StatusCode::INVALID_ARGUMENT);
  CHECK_THAT(refused.error_message(), Catch::Contains("at most 200"));
}

TEST_CASE("programme: the gate tightens as the patient's scores rise and loosens as they fall") {
  Clinic c;
  c.server.clock().now = Utc(2027, 1, 4, 12);
  v1::Prescription p = c.Weekly(20);
  v1::ProgressionRule* g = p.mutable_routines(0)->mutable_progression();
  g->set_enabled(true);
  g->set_step_deg(3);
  g->set_tighten_after(2);
  g->set_tighten_above(85);
  g->set_loosen_after(2);
  g->set_loosen_below(60);
  g->set_min_tolerance_deg(14);
  g->set_max_tolerance_deg(26);
  v1::PrescriptionVersion version;
  REQUIRE(c.Prescribe(p, &version).ok());
  auto next = [&] { return c.Programme().routines(0).next_tolerance_deg(); };
  std::int64_t when = Utc(2027, 1, 4, 15);
  auto run = [&](const Take& player) {
    when += 3600;
    return c.Run(player, when);
  };
  CHECK(next() == 20);

  // Two good sessions: the gate narrows by a step.
  const v1::Session good1 = run(c.expert);
  CHECK(good1.score() > 85);
  CHECK(next() == 20);
  CHECK(run(c.expert).score() > 85);
  CHECK(next() == 17);
  // The next session runs at 17 degrees.
  const v1::Session at17 = run(c.stiff);
  CHECK(at17.score() < 60);
  for (const GateRecord& r : c.Gate(at17.id())) {
    CHECK(r.tolerance_deg == 17);
    CHECK(r.skipped);  // standing still, every pose was let go
  }
  CHECK(c.Programme().recent(0).skipped_poses() == 2);
  CHECK(c.Programme().recent(0).poses() == 2);
  CHECK(next() == 17);
  // A session ended early says nothing of the patient's form: the count starts again.
  when += 3600;
  c.RunEndedEarly(when);
  CHECK(run(c.stiff).score() < 60);
  CHECK(next() == 17);
  CHECK(run(c.stiff).score() < 60);
  CHECK(next() == 20);  // two poor sessions in a row: back a step

  // A new version starts its own count from the tolerance it states.
  c.server.clock().now = when + 60;
  p.mutable_routines(0)->set_tolerance_deg(22);
  REQUIRE(c.Prescribe(p, &version).ok());
  const v1::Programme fresh = c.Programme();
  CHECK(fresh.routines(0).next_tolerance_deg() == 22);
  CHECK(fresh.routines(0).sessions_this_version() == 0);
  const v1::Session v2 = run(c.expert);
  CHECK(c.Gate(v2.id()).front().tolerance_deg == 22);
  CHECK(c.Programme().routines(0).sessions_this_version() == 1);
}

}  // namespace
}  // namespace emotion::testing

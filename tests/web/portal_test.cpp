// The portal's handlers against a real session server (in-process on port 0, SQLite in a temporary
// folder) through the real HTTP server on port 0: sign-in and its cookie, CSRF, what a therapist
// and a player may see, the report and the streamed downloads, the live event stream while an
// agent streams (also through a replica that does not run the session), the admin's forms, and
// bad requests.
#include "portal.h"

#include <sys/socket.h>
#include <sys/time.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <catch2/catch.hpp>
#include <condition_variable>
#include <cstring>
#include <future>
#include <mutex>
#include <regex>
#include <sstream>
#include <thread>

#include "emotion/routine.h"
#include "emotion/take_csv.h"
#include "emotion/take_file.h"
#include "emotion/take_opensense.h"
#include "http.h"
#include "ops/metrics.h"
#include "routine_editor.h"
#include "server/storage/database.h"
#include "server_fixture.h"
#include "test_agent.h"
#include "web_client.h"
#include "web_metrics.h"

namespace emotion::testing {
namespace {

using namespace std::chrono_literals;

void AdvertiseAny(server::ServerOptions& o) { o.advertise = "127.0.0.1:0"; }

struct PortalWorld {
  TestServer server;
  // Only for `behind_replica`: replica B on the server's database, the one the portal reaches,
  // while `server` is replica A (docs/server.md, "Replicas").
  std::unique_ptr<server::Server> replica_b;
  std::unique_ptr<web::Portal> portal;
  std::unique_ptr<web::HttpServer> http;
  std::int64_t ther = 0, pat = 0, uma = 0, quinn = 0;

  explicit PortalWorld(const std::function<void(web::HttpOptions&)>& tweak = {},
                       bool behind_replica = false,
                       const std::function<void(server::ServerOptions&)>& server_tweak = {},
                       const std::function<void(web::PortalOptions&)>& portal_tweak = {})
      : server([behind_replica, server_tweak](server::ServerOptions& o) {
          if (behind_replica) AdvertiseAny(o);
          if (server_tweak) server_tweak(o);
        }) {
    ther = server.CreateAccount("ther", v1::ROLE_THERAPIST);
    uma = server.CreateAccount("uma", v1::ROLE_THERAPIST);
    v1::RegisterRequest reg;
    reg.set_name("pat");
    reg.set_password(kPassword);
    reg.set_role(v1::ROLE_PLAYER);
    reg.set_display_name("Pat <b>O'Neil</b>");
    v1::Account made;
    REQUIRE(server.accounts()->Register(Ctx(server.admin_token()).get(), reg, &made).ok());
    pat = made.id();
    quinn = server.CreateAccount("quinn", v1::ROLE_PLAYER);
    server.Assign(ther, pat);
    server.Assign(uma, quinn);
    web::PortalOptions o;
    o.channel = server.channel();
    o.server = "127.0.0.1:" + std::to_string(server.port());
    o.live_rate_hz = 50;
    if (behind_replica) {
      server::ServerOptions b;
      b.listen = "127.0.0.1:0";
      AdvertiseAny(b);
      b.db_path = server.db_path();
      b.accounts.password_limits = server::PasswordLimits::Minimum();
      // The same time as A's, or a token signed in through B is expired at A.
      b.clock = [&clock = server.clock()] { return clock.now.load(); };
      auto started = server::Server::Start(b);
      REQUIRE(started.status().message() == "");
      replica_b = std::move(*started);
      o.server = "127.0.0.1:" + std::to_string(replica_b->port());
      o.channel = grpc::CreateChannel(o.server, grpc::InsecureChannelCredentials());
    }
    if (portal_tweak) portal_tweak(o);
    portal = std::make_unique<web::Portal>(o);
    web::HttpOptions h;
    h.listen = "127.0.0.1:0";
    if (tweak) tweak(h);
    auto started = portal->Serve(h);
    REQUIRE(started.ok());
    http = std::move(*started);
  }

  WebClient Browser() const { return WebClient(http->port()); }

  WebClient SignIn(const std::string& name) const {
    WebClient b = Browser();
    const HttpReply form = b.Get("/login");
    REQUIRE(form.status == 200);
    const HttpReply r = b.PostForm(
        "/login", {{"csrf", WebClient::Csrf(form.body)}, {"name", name}, {"password", kPassword}});
    REQUIRE(r.status == 303);
    REQUIRE(b.cookies().count(web::kTokenCookie) == 1);
    return b;
  }

  // A live session of pat's, performed to its end by a test agent; returns its id once finished.
  std::int64_t FinishedSession() {
    const std::string token = server.Login("pat");
    v1::Session s = server.StartSession(token, v1::SESSION_MODE_LIVE);
    Result<Routine> routine = BuiltinRoutine("sun-salutation");
    REQUIRE(routine.ok());
    {
      TestAgent agent(*server.sessions(), token, s.id());
      REQUIRE(agent.ready());
      FollowCoach(agent, MakeExpertTake(*routine));
      REQUIRE(agent.Finish().ok());
    }
    for (int i = 0; i < 200; ++i) {
      if (server.GetSession(token, s.id()).state() == v1::SESSION_STATE_FINISHED) return s.id();
      std::this_thread::sleep_for(50ms);
    }
    FAIL("the session did not finish");
    return 0;
  }
};

// A copy of the sun salutation named `id`.
std::string RoutineCopy(const std::string& id) {
  return std::regex_replace(std::string(BuiltinRoutineText("sun-salutation")),
                            std::regex("routine sun-salutation"), "routine " + id);
}

constexpr const char* kBoundary = "----emotiontest7d3";

// One part of a multipart form, as a browser sends a field or a file.
std::string UploadPart(const std::string& name, const std::string& file, const std::string& data) {
  return std::string("--") + kBoundary + "\r\nContent-Disposition: form-data; name=\"" + name +
         "\"" + (file.empty() ? "" : "; filename=\"" + file + "\"") + "\r\n\r\n" + data + "\r\n";
}

// The routine upload's body: the routine `id` (RoutineCopy) with its expert take, over 1 MiB.
std::string RoutineUpload(const std::string& csrf, const std::string& id) {
  const std::string text = RoutineCopy(id);
  Result<Routine> parsed = ParseRoutine(text, id + ".routine");
  REQUIRE(parsed.ok());
  return UploadPart("csrf", "", csrf) + UploadPart("routine", id + ".routine", text) +
         UploadPart("expert", id + ".take", EncodeTake(MakeExpertTake(*parsed))) + "--" +
         kBoundary + "--\r\n";
}

std::string ErrorText(const std::string& page) {
  std::smatch m;
  static const std::regex re("<p class=\"error\"[^>]*>([^<]*)</p>");
  return std::regex_search(page, m, re) ? m[1].str() : std::string();
}

}  // namespace

TEST_CASE(
    "sign-in: the token in an HttpOnly, SameSite=Strict cookie, one refusal for any wrong name or "
    "password",
    "[web]") {
  PortalWorld w;
  WebClient b = w.Browser();
  HttpReply form = b.Get("/login");
  REQUIRE(form.status == 200);
  const std::string csp = form.Header("content-security-policy");
  CHECK(csp.find("script-src 'self'") != std::string::npos);
  CHECK(csp.find("unsafe-inline") == std::string::npos);
  CHECK(form.Header("x-frame-options") == "DENY");
  CHECK(form.body.find("<script>") == std::string::npos);
  const std::string csrf = WebClient::Csrf(form.body);
  REQUIRE(csrf.size() == 64);

  const HttpReply wrong =
      b.PostForm("/login", {{"csrf", csrf}, {"name", "ther"}, {"password", "not the password"}});
  const HttpReply unknown =
      b.PostForm("/login", {{"csrf", csrf}, {"name", "nobody"}, {"password", "not the password"}});
  CHECK(wrong.status == 401);
  CHECK(unknown.status == wrong.status);
  CHECK(ErrorText(wrong.body) == "The name or password is wrong.");
  CHECK(ErrorText(unknown.body) == ErrorText(wrong.body));
  CHECK(b.cookies().count(web::kTokenCookie) == 0);

  // After a few failures the server's throttle holds the next tries of that name back (its clock
  // stands still here); the portal says so.
  int status = 401;
  for (int i = 0; i < 10 && status == 401; ++i) {
    status = b.PostForm("/login", {{"csrf", csrf}, {"name", "ther"}, {"password", "again wrong"}})
                 .status;
  }
  CHECK(status == 429);

  // Without the form's own cookie, or with a token of another form, sign-in is refused.
  WebClient stranger = w.Browser();
  CHECK(stranger.PostForm("/login", {{"csrf", csrf}, {"name", "uma"}, {"password", kPassword}})
            .status == 403);
  CHECK(stranger.cookies().count(web::kTokenCookie) == 0);

  WebClient good = w.Browser();
  const HttpReply page = good.Get("/login");
  const HttpReply in = good.PostForm(
      "/login", {{"csrf", WebClient::Csrf(page.body)}, {"name", "uma"}, {"password", kPassword}});
  REQUIRE(in.status == 303);
  CHECK(in.Header("location") == "/");
  std::string set;
  for (const std::string& c : in.All("set-cookie")) {
    if (c.rfind(std::string(web::kTokenCookie) + "=", 0) == 0) set = c;
  }
  CHECK(set.find("HttpOnly") != std::string::npos);
  CHECK(set.find("SameSite=Strict") != std::string::npos);
  CHECK(set.find("Secure") == std::string::npos);  // plain HTTP here
  std::smatch age;
  REQUIRE(std::regex_search(set, age, std::regex("Max-Age=([0-9]+)")));
  CHECK(std::stol(age[1].str()) > 3600);
  const HttpReply home = good.Get("/");
  CHECK(home.status == 303);
  CHECK(home.Header("location") == "/patients");

  // Sign-out needs the page's CSRF token; after it the token no longer works anywhere.
  const HttpReply patients = good.Get("/patients");
  REQUIRE(patients.status == 200);
  const std::string token = good.cookies()[web::kTokenCookie];
  CHECK(good.PostForm("/logout", {}).status == 403);
  CHECK(good.PostForm("/logout", {{"csrf", WebClient::Csrf(patients.body)}}).status == 303);
  CHECK(good.cookies().count(web::kTokenCookie) == 0);
  // A second token cookie beside a good one (as a sibling subdomain could add) signs nobody in.
  {
    WebClient tossed = w.SignIn("uma");
    const std::string mine = tossed.cookies()[web::kTokenCookie];
    const HttpReply both =
        tossed.Get("/patients", {{"Cookie", std::string(web::kTokenCookie) + "=" + mine + "; " +
                                                web::kTokenCookie + "=" + token}});
    CHECK(both.status == 303);
    CHECK(both.Header("location") == "/login");
  }
  good.cookies()[web::kTokenCookie] = token;
  const HttpReply after = good.Get("/patients");
  CHECK(after.status == 303);
  CHECK(after.Header("location") == "/login");
}

TEST_CASE("change password: the current one is checked, the new one twice, then it signs in",
          "[web]") {
  PortalWorld w;
  WebClient b = w.SignIn("pat");
  const HttpReply form = b.Get("/password");
  REQUIRE(form.status == 200);
  const std::string csrf = WebClient::Csrf(form.body);
  CHECK(b.PostForm(
             "/password",
             {{"old", kPassword}, {"new", "a new long password"}, {"again", "a new long password"}})
            .status == 403);
  const HttpReply differ = b.PostForm("/password", {{"csrf", csrf},
                                                    {"old", kPassword},
                                                    {"new", "a new long password"},
                                                    {"again", "another long password"}});
  CHECK(differ.status == 400);
  CHECK(ErrorText(differ.body) == "The two new passwords differ.");
  const HttpReply wrong = b.PostForm("/password", {{"csrf", csrf},
                                                   {"old", "not my password"},
                                                   {"new", "a new long password"},
                                                   {"again", "a new long password"}});
  CHECK(wrong.status == 400);
  CHECK(ErrorText(wrong.body) == "The current password is wrong.");
  const HttpReply shorter = b.PostForm(
      "/password", {{"csrf", csrf}, {"old", kPassword}, {"new", "short"}, {"again", "short"}});
  CHECK(shorter.status == 400);
  CHECK(!ErrorText(shorter.body).empty());
  // The wrong tries above count toward the name's throttle; the server's clock stands still, so
  // move it past the wait before the real change.
  w.server.clock().now += 3600;
  const HttpReply changed = b.PostForm("/password", {{"csrf", csrf},
                                                     {"old", kPassword},
                                                     {"new", "a new long password"},
                                                     {"again", "a new long password"}});
  CHECK(changed.status == 200);
  CHECK(changed.body.find("Your password is changed.") != std::string::npos);
  WebClient again = w.Browser();
  const HttpReply login = again.Get("/login");
  CHECK(again
            .PostForm("/login", {{"csrf", WebClient::Csrf(login.body)},
                                 {"name", "pat"},
                                 {"password", "a new long password"}})
            .status == 303);
}

TEST_CASE("patients: a therapist sees their own, is refused another's, and names are escaped",
          "[web]") {
  PortalWorld w;
  WebClient b = w.SignIn("ther");
  const HttpReply list = b.Get("/patients");
  REQUIRE(list.status == 200);
  CHECK(list.body.find("Pat &lt;b&gt;O&#39;Neil&lt;/b&gt;") != std::string::npos);
  CHECK(list.body.find("<b>O'Neil") == std::string::npos);
  CHECK(list.body.find("/patients/" + std::to_string(w.pat) + "\"") != std::string::npos);
  CHECK(list.body.find("quinn") == std::string::npos);
  CHECK(b.Get("/patients?q=NEIL").body.find("/patients/" + std::to_string(w.pat) + "\"") !=
        std::string::npos);
  CHECK(b.Get("/patients?q=zzz").body.find("No patient's name contains that.") !=
        std::string::npos);

  const HttpReply own = b.Get("/patients/" + std::to_string(w.pat));
  CHECK(own.status == 200);
  CHECK(own.body.find("id=\"patient-name\">Pat &lt;b&gt;") != std::string::npos);
  const HttpReply other = b.Get("/patients/" + std::to_string(w.quinn));
  CHECK(other.status == 403);
  CHECK(other.body.find("quinn") == std::string::npos);

  CHECK(b.Get("/patients/abc").status == 400);
  CHECK(b.Get("/patients/-3").status == 400);
  CHECK(b.Get("/nowhere").status == 404);
  const HttpReply method = b.PostForm("/patients", {});
  CHECK(method.status == 405);
  CHECK(method.Header("allow") == "GET");
  CHECK(b.Get("/admin").status == 403);

  // Assigning a routine needs the page's token, and then lands.
  const std::string csrf = WebClient::Csrf(own.body);
  CHECK(b.PostForm("/patients/" + std::to_string(w.pat) + "/routines",
                   {{"routine", "sun-salutation"}})
            .status == 403);
  CHECK(b.PostForm("/patients/" + std::to_string(w.pat) + "/routines",
                   {{"csrf", csrf}, {"routine", "sun-salutation"}})
            .status == 303);
  const HttpReply assigned = b.Get("/patients/" + std::to_string(w.pat));
  CHECK(assigned.body.find("<ul id=\"assigned\"><li>Sun salutation") != std::string::npos);
  // A POST from another site is refused even with the right token.
  CHECK(b.PostForm("/patients/" + std::to_string(w.pat) + "/routines",
                   {{"csrf", csrf}, {"routine", "sun-salutation"}},
                   {{"Origin", "http://evil.example"}})
            .status == 403);
}

TEST_CASE(
    "a finished session: the patient's page, the report, and the take streamed as CSV, BVH, "
    "OpenSense and take file",
    "[web]") {
  PortalWorld w;
  const std::int64_t id = w.FinishedSession();
  const std::string sid = std::to_string(id);
  WebClient b = w.SignIn("ther");

  // The list's row, from one ListPatientOverviews call: the last session, one this week, one score.
  const HttpReply list = b.Get("/patients");
  REQUIRE(list.status == 200);
  CHECK(list.body.find(", finished</td><td>1</td><td><span class=\"muted\">one score</span>") !=
        std::string::npos);

  const HttpReply patient = b.Get("/patients/" + std::to_string(w.pat));
  REQUIRE(patient.status == 200);
  CHECK(patient.body.find("<a href=\"/sessions/" + sid + "\">") != std::string::npos);
  CHECK(patient.body.find(">finished<") != std::string::npos);
  CHECK(patient.body.find("id=\"progress-chart\"") != std::string::npos);
  CHECK(patient.body.find("class=\"curve\"") != std::string::npos);
  Result<Routine> routine = BuiltinRoutine("sun-salutation");
  REQUIRE(routine.ok());
  CHECK(patient.body.find("<td>1. " + routine->milestones[0].title) != std::string::npos);

  const HttpReply report = b.Get("/sessions/" + sid);
  REQUIRE(report.status == 200);
  CHECK(report.body.find("id=\"scores-chart\"") != std::string::npos);
  CHECK(report.body.find("class=\"bar\"") != std::string::npos);
  CHECK(report.body.find("<style>") == std::string::npos);
  CHECK(report.body.find("style=") == std::string::npos);

  const v1::Session stored = w.server.GetSession(w.server.admin_token(), id);
  const HttpReply csv = b.Get("/sessions/" + sid + "/download?format=csv");
  REQUIRE(csv.status == 200);
  CHECK(csv.Header("transfer-encoding") == "chunked");
  CHECK(csv.Header("content-disposition") == "attachment; filename=\"session-" + sid + ".csv\"");
  TakeInfo info;
  info.routine = "sun-salutation";
  info.rate_hz = 100;
  info.player = "pat";
  info.recorded_at = "2026-12-20T00:00:00Z";
  Result<Take> parsed = TakeFromCsv(csv.body, info);
  INFO(parsed.status().message());
  REQUIRE(parsed.ok());
  CHECK(parsed->frames.size() == stored.frame_count());
  // The same bytes as the server's one-piece export.
  v1::ExportTakeRequest ereq;
  ereq.set_session_id(id);
  ereq.set_format("csv");
  v1::ExportTakeResponse whole;
  REQUIRE(w.server.history()->ExportTake(Ctx(w.server.admin_token()).get(), ereq, &whole).ok());
  CHECK(whole.content() == csv.body);

  const HttpReply bvh = b.Get("/sessions/" + sid + "/download?format=bvh");
  REQUIRE(bvh.status == 200);
  CHECK(bvh.body.rfind("HIERARCHY\n", 0) == 0);
  CHECK(bvh.body.find("Frames: " + std::to_string(stored.frame_count()) + "\n") !=
        std::string::npos);
  // OpenSim's orientations: the same motion as the CSV, as global orientations.
  CHECK(report.body.find("/download?format=opensense\">OpenSense (.sto)</a>") != std::string::npos);
  const HttpReply sto = b.Get("/sessions/" + sid + "/download?format=opensense");
  REQUIRE(sto.status == 200);
  CHECK(sto.Header("content-disposition") == "attachment; filename=\"session-" + sid + ".sto\"");
  CHECK(sto.body.rfind("DataRate=100.000000\nDataType=Quaternion\n", 0) == 0);
  Result<Take> oriented = TakeFromOpenSense(sto.body, "session-" + sid + ".sto", info);
  INFO(oriented.status().message());
  REQUIRE(oriented.ok());
  REQUIRE(oriented->frames.size() == parsed->frames.size());
  double worst_rad = 0;
  for (std::size_t i = 0; i < parsed->frames.size(); ++i) {
    CHECK(oriented->frames[i].time_s == parsed->frames[i].time_s);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      worst_rad = std::max(
          worst_rad, GeodesicAngleRad(oriented->frames[i].pose[s], parsed->frames[i].pose[s]));
    }
  }
  CHECK(worst_rad < 1e-9);
  const HttpReply take = b.Get("/sessions/" + sid + "/download?format=take");
  REQUIRE(take.status == 200);
  Result<Take> decoded = DecodeTake(take.body);
  REQUIRE(decoded.ok());
  CHECK(decoded->frames.size() == stored.frame_count());
  CHECK(b.Get("/sessions/" + sid + "/download?format=xls").status == 400);

  // Another therapist and another player are refused; the player sees their own.
  WebClient uma = w.SignIn("uma");
  CHECK(uma.Get("/sessions/" + sid).status == 404);
  CHECK(uma.Get("/sessions/" + sid + "/download?format=csv").status == 404);
  CHECK(uma.Get("/patients/" + std::to_string(w.pat)).status == 403);
  WebClient quinn = w.SignIn("quinn");
  CHECK(quinn.Get("/sessions/" + sid).status == 404);
  WebClient pat = w.SignIn("pat");
  CHECK(pat.Get("/").Header("location") == "/patients/" + std::to_string(w.pat));
  CHECK(pat.Get("/patients").Header("location") == "/patients/" + std::to_string(w.pat));
  CHECK(pat.Get("/sessions/" + sid).status == 200);
  CHECK(pat.Get("/patients/" + std::to_string(w.quinn)).status == 403);
}

TEST_CASE(
    "live: the event stream carries both bodies, the gate and the milestones while an agent "
    "streams",
    "[web]") {
  PortalWorld w;
  const std::string token = w.server.Login("pat");
  const v1::Session s = w.server.StartSession(token, v1::SESSION_MODE_LIVE);
  const std::string sid = std::to_string(s.id());
  WebClient b = w.SignIn("ther");

  const HttpReply page = b.Get("/live/" + sid);
  REQUIRE(page.status == 200);
  CHECK(page.body.find("<script src=\"/static/live.js\" defer></script>") != std::string::npos);
  CHECK(std::regex_search(page.body, std::regex("<script>|<script [^s]|\\son[a-z]+=\"")) == false);
  CHECK(page.body.find("id=\"live-canvas\"") != std::string::npos);
  const HttpReply script = b.Get("/static/live.js");
  CHECK(script.status == 200);
  CHECK(script.Header("content-type").rfind("text/javascript", 0) == 0);
  CHECK(script.body.find("EventSource") != std::string::npos);
  CHECK(w.SignIn("uma").Get("/live/" + sid).status == 404);

  // No agent yet: the reset is not delivered, and the page says so.
  const HttpReply reset = b.PostForm("/live/" + sid + "/calibrate",
                                     {{"csrf", WebClient::Csrf(page.body)}, {"kind", "heading"}},
                                     {{"X-Requested-With", "fetch"}});
  CHECK(reset.status == 200);
  CHECK(reset.body.find("No capture agent") != std::string::npos);

  Result<Routine> routine = BuiltinRoutine("sun-salutation");
  REQUIRE(routine.ok());
  // The stream is read on a thread of its own (no Catch macros there); the agent starts once the
  // stream has said its first word, the session.
  int frames = 0, with_player = 0, with_gate = 0, completed = 0;
  std::size_t player_frames = 0;
  bool finished = false, feedback = false, ended = false;
  std::promise<void> opened;
  std::atomic<bool> said_open{false};
  // The first player frame of an event has twenty points (two per segment) of three numbers.
  auto twenty_points = [](const std::string& data) {
    const std::size_t at = data.find("\"players\":[{\"t\":");
    const std::size_t p = at == std::string::npos ? at : data.find("\"p\":[[", at);
    const std::size_t end = p == std::string::npos ? p : data.find("]]", p);
    if (end == std::string::npos) return false;
    const std::string points = data.substr(p + 5, end - p - 5);
    return std::count(points.begin(), points.end(), '[') == 20 &&
           std::count(points.begin(), points.end(), ',') == 20 * 3 - 1;
  };
  auto reader = std::async(std::launch::async, [&] {
    return ReadEvents(b, "/live/" + sid + "/events", 60s,
                      [&](const std::string& name, const std::string& data) {
                        if (!said_open.exchange(true)) opened.set_value();
                        if (name == "frame") {
                          ++frames;
                          if (twenty_points(data)) ++with_player;
                          for (std::size_t at = data.find("\"p\":[["); at != std::string::npos;
                               at = data.find("\"p\":[[", at + 1)) {
                            ++player_frames;
                          }
                          if (data.find("\"gate\":{\"waiting\":true") != std::string::npos)
                            ++with_gate;
                        } else if (name == "milestone") {
                          if (data.find("\"kind\":\"completed\"") != std::string::npos) ++completed;
                          if (data.find("\"kind\":\"finished\"") != std::string::npos)
                            finished = true;
                        } else if (name == "feedback") {
                          feedback = data.find("\"score\":") != std::string::npos;
                        } else if (name == "end") {
                          ended = true;
                          return false;
                        }
                        return true;
                      });
  });
  REQUIRE(opened.get_future().wait_for(20s) == std::future_status::ready);
  std::uint64_t sent = 0;
  {
    TestAgent agent(*w.server.sessions(), token, s.id());
    REQUIRE(agent.ready());
    sent = FollowCoach(agent, MakeExpertTake(*routine));
    REQUIRE(agent.Finish().ok());
  }
  const std::string status = reader.get();
  // Every player frame reaches the browser, though events come at most 50 a second.
  CHECK(player_frames >= sent * 95 / 100);
  CHECK(player_frames <= sent);
  CHECK(status == "HTTP/1.1 200 OK");
  CHECK(frames > 50);
  CHECK(with_player > 50);
  CHECK(with_gate > 0);
  CHECK(completed == static_cast<int>(routine->milestones.size()));
  CHECK(finished);
  CHECK(feedback);
  CHECK(ended);
}

TEST_CASE("live: behind another replica, the event stream comes from the one that runs the session",
          "[web][replicas]") {
  PortalWorld w({}, /*behind_replica=*/true);
  const std::string token = w.server.Login("pat");
  const v1::Session s = w.server.StartSession(token, v1::SESSION_MODE_LIVE);
  const std::string sid = std::to_string(s.id());
  Result<Routine> routine = BuiltinRoutine("sun-salutation");
  REQUIRE(routine.ok());
  // The agent reaches A first, so A runs the session; the portal asks B.
  TestAgent agent(*w.server.sessions(), token, s.id());
  REQUIRE(agent.ready());
  WebClient browser = w.SignIn("ther");

  // Read on a thread of its own (no Catch macros there), as in the test above.
  std::size_t player_frames = 0;
  int completed = 0;
  bool finished = false;
  std::string end;
  std::promise<void> opened;
  std::atomic<bool> said_open{false};
  auto reader = std::async(std::launch::async, [&] {
    return ReadEvents(browser, "/live/" + sid + "/events", 60s,
                      [&](const std::string& name, const std::string& data) {
                        if (!said_open.exchange(true)) opened.set_value();
                        if (name == "frame") {
                          for (std::size_t at = data.find("\"p\":[["); at != std::string::npos;
                               at = data.find("\"p\":[[", at + 1)) {
                            ++player_frames;
                          }
                        } else if (name == "milestone") {
                          if (data.find("\"kind\":\"completed\"") != std::string::npos) ++completed;
                          if (data.find("\"kind\":\"finished\"") != std::string::npos)
                            finished = true;
                        } else if (name == "end") {
                          end = data;
                          return false;
                        }
                        return true;
                      });
  });
  REQUIRE(opened.get_future().wait_for(20s) == std::future_status::ready);
  const std::uint64_t sent = FollowCoach(agent, MakeExpertTake(*routine));
  REQUIRE(agent.Finish().ok());
  const std::string status = reader.get();
  INFO(end);
  CHECK(status == "HTTP/1.1 200 OK");
  CHECK(player_frames >= sent * 95 / 100);
  CHECK(player_frames <= sent);
  CHECK(completed == static_cast<int>(routine->milestones.size()));
  CHECK(finished);
  CHECK(end.find("The session is over.") != std::string::npos);
  CHECK(w.replica_b->live_sessions() == 0);  // B never took the session
}

TEST_CASE("metrics: a page is its route, whatever the path") {
  CHECK(web::PageOfPath("/") == "/");
  CHECK(web::PageOfPath("/login") == "/login");
  CHECK(web::PageOfPath("/patients/12") == "/patients/{id}");
  CHECK(web::PageOfPath("/sessions/9/routine/timeline") == "/sessions/{id}/routine/timeline");
  CHECK(web::PageOfPath("/live/3/events") == "/live/{id}/events");
  CHECK(web::PageOfPath("/static/live.js") == "/static/*");
  CHECK(web::PageOfPath("/static/anything-at-all.css") == "/static/*");
  CHECK(web::PageOfPath("/patients/pat") == "other");  // no number: no page
  CHECK(web::PageOfPath("/patients/0") == "other");
  CHECK(web::PageOfPath("/wp-admin/setup.php") == "other");
  CHECK(web::PageOfPath(std::string(100000, '/') + "x") == "other");
}

namespace {

// The value of `series` ("name{labels}") in what `scraper`'s /metrics serves, 0 when not counted.
double MetricValue(WebClient& scraper, const std::string& series) {
  const HttpReply r = scraper.Get("/metrics");
  REQUIRE(r.status == 200);
  std::istringstream lines(r.body);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind(series + " ", 0) == 0) return std::stod(line.substr(series.size() + 1));
  }
  return 0.0;
}

}  // namespace

TEST_CASE("metrics: the portal's answers by page and code, and its open event streams", "[web]") {
  web::WebMetrics metrics;
  PortalWorld w([&metrics](web::HttpOptions& h) {
    h.on_answer = [&metrics](const web::Request& r, int status) {
      metrics.Answered(r.path, status);
    };
    h.keepalive_every = 200ms;  // a closed event stream is noticed soon
  });
  auto listener = ops::Listener::Start("127.0.0.1:0", metrics.registry(),
                                       [&] { metrics.SetOpenStreams(w.http->open_streams()); });
  REQUIRE(listener.ok());
  WebClient scraper((*listener)->port());
  auto value = [&](const std::string& series) { return MetricValue(scraper, series); };

  WebClient anonymous = w.Browser();
  CHECK(anonymous.Get("/patients/12").status == 303);  // to the sign-in
  WebClient b = w.SignIn("ther");
  CHECK(b.Get("/static/live.js").status == 200);
  CHECK(b.Get("/no/such/page").status == 404);
  CHECK(b.Get("/patients/" + std::to_string(w.pat)).status == 200);
  CHECK(value(R"(emotion_web_requests_total{code="303",page="/patients/{id}"})") == 1);
  CHECK(value(R"(emotion_web_requests_total{code="200",page="/patients/{id}"})") == 1);
  CHECK(value(R"(emotion_web_requests_total{code="200",page="/static/*"})") == 1);
  CHECK(value(R"(emotion_web_requests_total{code="404",page="other"})") == 1);
  CHECK(value(R"(emotion_web_requests_total{code="200",page="/login"})") >= 1);  // the form
  CHECK(value(R"(emotion_web_requests_total{code="303",page="/login"})") == 1);  // signed in
  CHECK(value("emotion_web_open_streams") == 0);

  // A live view's event stream counts while it is open.
  const std::string token = w.server.Login("pat");
  const v1::Session s = w.server.StartSession(token, v1::SESSION_MODE_LIVE);
  std::promise<void> opened;
  std::promise<void> close;
  auto reader = std::async(std::launch::async, [&] {
    bool first = true;
    return ReadEvents(b, "/live/" + std::to_string(s.id()) + "/events", 30s,
                      [&](const std::string&, const std::string&) {
                        if (first) opened.set_value();
                        first = false;
                        close.get_future().wait();
                        return false;
                      });
  });
  REQUIRE(opened.get_future().wait_for(20s) == std::future_status::ready);
  CHECK(value("emotion_web_open_streams") == 1);
  close.set_value();
  CHECK(reader.get() == "HTTP/1.1 200 OK");
  bool closed = false;
  for (int i = 0; i < 100 && !closed; ++i) {
    closed = value("emotion_web_open_streams") == 0;
    if (!closed) std::this_thread::sleep_for(50ms);
  }
  CHECK(closed);
  CHECK(value(R"(emotion_web_requests_total{code="200",page="/live/{id}/events"})") == 1);
}

TEST_CASE("admin: accounts, assignments and a routine upload through the forms", "[web]") {
  PortalWorld w;
  WebClient b = w.SignIn(kAdminName);
  HttpReply admin = b.Get("/admin");
  REQUIRE(admin.status == 200);
  const std::string csrf = WebClient::Csrf(admin.body);
  HttpReply made = b.PostForm("/admin/accounts", {{"csrf", csrf},
                                                  {"name", "tess"},
                                                  {"display_name", "Tess T."},
                                                  {"role", "therapist"},
                                                  {"password", "a good long password"}});
  CHECK(made.status == 200);
  CHECK(made.body.find("Created therapist tess") != std::string::npos);
  HttpReply dup = b.PostForm(
      "/admin/accounts",
      {{"csrf", csrf}, {"name", "tess"}, {"role", "player"}, {"password", "a good long password"}});
  CHECK(dup.status == 409);
  CHECK(!ErrorText(dup.body).empty());
  CHECK(b.PostForm(
             "/admin/accounts",
             {{"csrf", csrf}, {"name", "x"}, {"role", "emperor"}, {"password", "long enough pw"}})
            .status == 400);
  std::smatch id;
  REQUIRE(std::regex_search(made.body, id, std::regex("number ([0-9]+)")));
  CHECK(b.PostForm("/admin/assign", {{"csrf", csrf},
                                     {"therapist", id[1].str()},
                                     {"patient", std::to_string(w.quinn)},
                                     {"action", "assign"}})
            .status == 200);
  WebClient tess = w.Browser();
  const HttpReply form = tess.Get("/login");
  REQUIRE(tess.PostForm("/login", {{"csrf", WebClient::Csrf(form.body)},
                                   {"name", "tess"},
                                   {"password", "a good long password"}})
              .status == 303);
  CHECK(tess.Get("/patients").body.find("/patients/" + std::to_string(w.quinn) + "\"") !=
        std::string::npos);

  // A routine with its expert take, as a browser sends files.
  const std::string text = RoutineCopy("sun-copy");
  const std::string body = RoutineUpload(csrf, "sun-copy");
  const auto part = UploadPart;
  HttpReply up = b.Send("POST", web::kUploadPath, body,
                        std::string("multipart/form-data; boundary=") + kBoundary);
  INFO(ErrorText(up.body));
  CHECK(up.status == 200);
  CHECK(up.body.find("Uploaded the routine") != std::string::npos);
  CHECK(up.body.find("sun-copy") != std::string::npos);
  // A routine file that is not UTF-8 text is refused before it reaches the server.
  const std::string not_text =
      part("csrf", "", csrf) + part("routine", "bad.routine", "routine bad\n\xFF\xFE\n") +
      part("expert", "bad.take", "not a take") + "--" + std::string(kBoundary) + "--\r\n";
  HttpReply refused = b.Send("POST", web::kUploadPath, not_text,
                             std::string("multipart/form-data; boundary=") + kBoundary);
  CHECK(refused.status == 400);
  CHECK(refused.body.find("The routine file is not UTF-8 text") != std::string::npos);
  // Without the token, and cut short, it is refused.
  const std::string no_csrf =
      part("routine", "a.routine", text) + "--" + std::string(kBoundary) + "--\r\n";
  CHECK(b.Send("POST", web::kUploadPath, no_csrf,
               std::string("multipart/form-data; boundary=") + kBoundary)
            .status == 403);
  CHECK(b.Send("POST", web::kUploadPath, body.substr(0, body.size() / 2),
               std::string("multipart/form-data; boundary=") + kBoundary)
            .status == 400);
  // A therapist may not: a body this large is not even read (the server says who they are first),
  // and a small one is refused by the page.
  CHECK(w.SignIn("ther")
            .Send("POST", web::kUploadPath, body,
                  std::string("multipart/form-data; boundary=") + kBoundary)
            .status == 413);
  CHECK(w.SignIn("ther")
            .Send("POST", web::kUploadPath, no_csrf,
                  std::string("multipart/form-data; boundary=") + kBoundary)
            .status == 403);
}

namespace {

std::string Unescape(std::string s) {
  const std::pair<const char*, const char*> entities[] = {
      {"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&#39;", "'"}, {"&amp;", "&"}};
  for (const auto& [from, to] : entities) {
    for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + 1)) {
      s.replace(at, std::strlen(from), to);
    }
  }
  return s;
}

// What a browser sends for the editor's form as the page has it: every input of #routine-form.
std::vector<std::pair<std::string, std::string>> EditorFields(const std::string& page) {
  const std::size_t from = page.find("id=\"routine-form\"");
  REQUIRE(from != std::string::npos);
  const std::string form = page.substr(from, page.find("</form>", from) - from);
  std::vector<std::pair<std::string, std::string>> out;
  const std::regex input("<input[^>]*name=\"([^\"]+)\"[^>]*value=\"([^\"]*)\"");
  for (std::sregex_iterator it(form.begin(), form.end(), input), end; it != end; ++it) {
    out.emplace_back((*it)[1].str(), Unescape((*it)[2].str()));
  }
  return out;
}

void SetField(std::vector<std::pair<std::string, std::string>>& fields, const std::string& name,
              const std::string& value) {
  for (auto& [n, v] : fields) {
    if (n == name) {
      v = value;
      return;
    }
  }
  fields.emplace_back(name, value);
}

std::size_t Count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

}  // namespace

TEST_CASE(
    "routine editor: a therapist lays out a routine on a session's take, checks it, saves and "
    "assigns it",
    "[web]") {
  PortalWorld w;
  const std::int64_t sid = w.FinishedSession();
  const std::string base = "/sessions/" + std::to_string(sid) + "/routine";
  WebClient b = w.SignIn("ther");

  // The proposal: twelve holds like the sun salutation's twelve milestones.
  const HttpReply page = b.Get(base + "?like=sun-salutation");
  INFO(ErrorText(page.body));
  REQUIRE(page.status == 200);
  CHECK(Count(page.body, "<fieldset class=\"milestone\">") == 12 + 1);  // and the template's
  CHECK(page.body.find("<script src=\"/static/editor.js\"") != std::string::npos);
  CHECK(page.body.find("<script>") == std::string::npos);
  CHECK(page.body.find("value=\"prayer\"") != std::string::npos);
  CHECK(b.Get("/sessions/" + std::to_string(sid)).body.find("href=\"" + base + "\"") !=
        std::string::npos);

  const HttpReply timeline = b.Get(base + "/timeline");
  REQUIRE(timeline.status == 200);
  CHECK(timeline.Header("content-type") == "application/json");
  const std::size_t frames = Count(timeline.body, "],[");
  CHECK(frames > 100);
  CHECK(Count(timeline.body.substr(0, timeline.body.find("\"points\"")), ",") + 1 <=
        web::kMaxTimelineFrames);
  CHECK(timeline.body.find("\"holds\":[[") != std::string::npos);
  {
    // The first frame's twenty points are a standing body's: ankles near the floor, the top
    // of the chest over a metre up (millimetres).
    const std::size_t at = timeline.body.find("\"points\":[[") + 11;
    std::vector<double> v;
    std::stringstream numbers(timeline.body.substr(at, timeline.body.find(']', at) - at));
    for (std::string n; std::getline(numbers, n, ',');) v.push_back(std::stod(n));
    REQUIRE(v.size() == 60);
    double low = 1e9, high = -1e9;
    for (std::size_t i = 2; i < 60; i += 3) {
      low = std::min(low, v[i]);
      high = std::max(high, v[i]);
    }
    CHECK(low == Approx(0).margin(100));  // the ankles, a foot's height up
    CHECK(high > 1200);
  }

  std::vector<std::pair<std::string, std::string>> fields = EditorFields(page.body);
  SetField(fields, "id", "pat-salute");
  SetField(fields, "title", "Pat's salute");
  auto stored = [&](const std::string& id) {
    v1::GetRoutineRequest req;
    req.set_id(id);
    v1::Routine r;
    const grpc::Status s =
        w.server.routines()->GetRoutine(Ctx(w.server.admin_token()).get(), req, &r);
    return std::pair{s.error_code(), r};
  };

  // Checked: the server would take it, and nothing is stored.
  auto with = [&](std::vector<std::pair<std::string, std::string>> f, const std::string& action) {
    f.emplace_back("action", action);
    return b.PostForm(base, f);
  };
  const HttpReply checked = with(fields, "check");
  INFO(ErrorText(checked.body));
  CHECK(checked.status == 200);
  CHECK(checked.body.find(
            "The routine checks out: the server would take pat-salute, 12 milestones") !=
        std::string::npos);
  CHECK(stored("pat-salute").first == grpc::StatusCode::NOT_FOUND);

  // A value that is not a number comes back as typed, with the milestone named.
  auto bad = fields;
  SetField(bad, "m3_tolerance", "abc");
  const HttpReply not_number = with(bad, "check");
  CHECK(not_number.status == 400);
  CHECK(not_number.body.find("milestone 4: Tolerance (deg) &#39;abc&#39; is not a number") !=
        std::string::npos);
  CHECK(not_number.body.find("value=\"abc\"") != std::string::npos);
  // Two milestones on one time: the draft says which.
  bad = fields;
  for (auto& [n, v] : bad) {
    if (n == "m2_at")
      v = std::find_if(bad.begin(), bad.end(), [](auto& f) { return f.first == "m1_at"; })->second;
  }
  const HttpReply same_time = with(bad, "check");
  CHECK(same_time.status == 400);
  CHECK(same_time.body.find("is not after milestone 2") != std::string::npos);
  // Without the page's CSRF token, refused.
  bad = fields;
  SetField(bad, "csrf", "0000");
  CHECK(with(bad, "save").status == 403);
  CHECK(stored("pat-salute").first == grpc::StatusCode::NOT_FOUND);

  // The last milestone removed, a new one added by hand and the rows sent out of order; saved and
  // assigned to pat.
  std::vector<std::pair<std::string, std::string>> edited;
  for (const auto& f : fields) {
    if (f.first.rfind("m11_", 0) != 0) edited.push_back(f);
  }
  auto value = [&](const std::string& name) {
    return std::find_if(edited.begin(), edited.end(), [&](auto& f) { return f.first == name; })
        ->second;
  };
  const double t4 = std::stod(value("m4_at")), t5 = std::stod(value("m5_at"));
  const std::vector<std::pair<std::string, std::string>> added = {
      {"m40_at", std::to_string((t4 + t5) / 2)},
      {"m40_id", "between"},
      {"m40_title", "Between"},
      {"m40_say", "Hold it halfway"},
      {"m40_praise", ""},
      {"m40_tolerance", "20"},
      {"m40_hold", "0.5"},
      {"m40_assist", "8"},
      {"m40_widen_step", "5"},
      {"m40_widen_max", "25"},
      {"m40_skip", "30"},
      {"m40_weights", "1,1,1,1,1,1,1,1,1,1"}};
  edited.insert(edited.end(), added.begin(), added.end());
  edited.emplace_back("assign", std::to_string(w.pat));
  const HttpReply saved = with(edited, "save");
  INFO(ErrorText(saved.body));
  REQUIRE(saved.status == 303);
  CHECK(saved.Header("location").rfind("/routines?saved=pat-salute&assigned=", 0) == 0);
  const auto [code, routine] = stored("pat-salute");
  REQUIRE(code == grpc::StatusCode::OK);
  REQUIRE(routine.milestones_size() == 12);
  CHECK(routine.title() == "Pat's salute");
  CHECK(routine.milestones(5).id() == "between");  // in time order, after milestone 5
  CHECK(routine.milestones(5).tolerance_deg() == 20);
  CHECK(routine.milestones(5).expert_time_s() > routine.milestones(4).expert_time_s());
  CHECK(routine.milestones(6).expert_time_s() > routine.milestones(5).expert_time_s());
  auto expert = DecodeTake(routine.expert_take());
  REQUIRE(expert.ok());
  auto parsed = ParseRoutine(routine.source_text(), "pat-salute.routine");
  REQUIRE(parsed.ok());
  CHECK(parsed->milestones[5].instruction == "Hold it halfway");
  v1::ListRoutinesRequest assigned_req;
  assigned_req.set_patient_id(w.pat);
  v1::ListRoutinesResponse assigned;
  REQUIRE(w.server.routines()
              ->ListRoutines(Ctx(w.server.admin_token()).get(), assigned_req, &assigned)
              .ok());
  CHECK(std::any_of(assigned.routines().begin(), assigned.routines().end(),
                    [](const v1::Routine& r) { return r.id() == "pat-salute"; }));
  const HttpReply list = b.Get(saved.Header("location"));
  CHECK(list.status == 200);
  CHECK(list.body.find(
            "Saved the routine pat-salute and assigned it to Pat &lt;b&gt;O&#39;Neil&lt;/b&gt;") !=
        std::string::npos);
  // Saved once only: the same id again is refused as taken.
  const HttpReply again = with(edited, "save");
  CHECK(again.status == 409);
  CHECK(again.body.find("exists already") != std::string::npos);

  // Whose it is not: the player, another therapist.
  CHECK(w.SignIn("pat").Get(base).status == 403);
  CHECK(w.SignIn("uma").Get(base).status == 404);
  CHECK(w.SignIn("uma").Get(base + "/timeline").status == 404);
  CHECK(b.Get(base + "?still=abc").status == 400);

  // The therapist's own expert recording: listed with the routines, and its page leads back there.
  v1::StartSessionRequest rec;
  rec.set_routine_id("sun-salutation");
  rec.set_kind(v1::SESSION_KIND_EXPERT_RECORDING);
  v1::Session recording;
  REQUIRE(
      w.server.sessions()->StartSession(Ctx(w.server.Login("ther")).get(), rec, &recording).ok());
  const std::string rid = std::to_string(recording.id());
  const HttpReply routines_page = b.Get("/routines");
  CHECK(routines_page.body.find("href=\"/sessions/" + rid + "\"") != std::string::npos);
  CHECK(routines_page.body.find("no frames yet") != std::string::npos);
  const HttpReply recording_page = b.Get("/sessions/" + rid);
  CHECK(recording_page.body.find("<a href=\"/routines\">Back to the routines</a>") !=
        std::string::npos);
  CHECK(recording_page.body.find("Back to the patient") == std::string::npos);
  CHECK(b.Get("/sessions/" + std::to_string(sid)).body.find("Back to the patient") !=
        std::string::npos);
}

namespace {

// Sends `text` as it is and returns the reply's status line (empty when the connection closed
// first).
std::string Raw(int port, const std::string& text) {
  namespace net = boost::asio;
  net::io_context io;
  net::ip::tcp::socket socket(io);
  socket.connect(net::ip::tcp::endpoint(net::ip::make_address("127.0.0.1"),
                                        static_cast<unsigned short>(port)));
  boost::system::error_code ec;
  net::write(socket, net::buffer(text), ec);
  std::string reply;
  char buf[4096];
  while (reply.find("\r\n") == std::string::npos) {
    const std::size_t n = socket.read_some(net::buffer(buf), ec);
    if (ec) break;
    reply.append(buf, n);
  }
  return reply.substr(0, reply.find("\r\n"));
}

// Sends `text` and reads every byte the portal answers until it closes the connection (or 3 s
// pass with nothing more).
std::string RawAll(int port, const std::string& text) {
  namespace net = boost::asio;
  net::io_context io;
  net::ip::tcp::socket socket(io);
  socket.connect(net::ip::tcp::endpoint(net::ip::make_address("127.0.0.1"),
                                        static_cast<unsigned short>(port)));
  timeval wait{3, 0};
  ::setsockopt(socket.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &wait, sizeof wait);
  boost::system::error_code ec;
  net::write(socket, net::buffer(text), ec);
  std::string reply;
  char buf[4096];
  for (;;) {
    const std::size_t n = socket.read_some(net::buffer(buf), ec);
    if (ec) break;
    reply.append(buf, n);
  }
  return reply;
}

}  // namespace

TEST_CASE("metrics: requests refused before any page are counted, under no page", "[web]") {
  web::WebMetrics metrics;
  PortalWorld w([&metrics](web::HttpOptions& h) {
    h.on_answer = [&metrics](const web::Request& r, int status) {
      metrics.Answered(r.path, status);
    };
  });
  auto listener = ops::Listener::Start("127.0.0.1:0", metrics.registry(), [] {});
  REQUIRE(listener.ok());
  WebClient scraper((*listener)->port());
  const int port = w.http->port();
  CHECK(Raw(port, "GET /login HTTP/1.1\r\nHost: x\r\nX-Filler: " + std::string(20000, 'a') +
                      "\r\n\r\n") == "HTTP/1.1 431 Request Header Fields Too Large");
  CHECK(Raw(port, "POST /login HTTP/1.1\r\nHost: x\r\nContent-Length: 2097152\r\n\r\nname=a") ==
        "HTTP/1.1 413 Payload Too Large");
  CHECK(Raw(port, "GARBAGE\r\n\r\n").rfind("HTTP/1.1 400", 0) == 0);
  CHECK(Raw(port, "GET nothing HTTP/1.1\r\nHost: x\r\n\r\n").rfind("HTTP/1.1 400", 0) == 0);
  CHECK(MetricValue(scraper, R"(emotion_web_requests_total{code="431",page="other"})") == 1);
  CHECK(MetricValue(scraper, R"(emotion_web_requests_total{code="413",page="other"})") == 1);
  CHECK(MetricValue(scraper, R"(emotion_web_requests_total{code="400",page="other"})") == 2);
  // None of them is taken for a page's.
  CHECK(MetricValue(scraper, R"(emotion_web_requests_total{code="431",page="/login"})") == 0);
  CHECK(MetricValue(scraper, R"(emotion_web_requests_total{code="400",page="/"})") == 0);
}

TEST_CASE("bad requests: too large, malformed, too slow", "[web]") {
  PortalWorld w([](web::HttpOptions& h) { h.request_timeout = 500ms; });
  const int port = w.http->port();
  CHECK(Raw(port, "GET /login HTTP/1.1\r\nHost: x\r\nX-Filler: " + std::string(20000, 'a') +
                      "\r\n\r\n") == "HTTP/1.1 431 Request Header Fields Too Large");
  CHECK(Raw(port,
            "POST /login HTTP/1.1\r\nHost: x\r\nContent-Type: application/x-www-form-urlencoded\r\n"
            "Content-Length: 2097152\r\n\r\nname=a") == "HTTP/1.1 413 Payload Too Large");
  CHECK(Raw(port, "GARBAGE\r\n\r\n").rfind("HTTP/1.1 400", 0) == 0);
  // The upload's larger limit is for a signed-in browser only.
  const std::string upload =
      "POST /admin/routines HTTP/1.1\r\nHost: x\r\nContent-Type: multipart/form-data; "
      "boundary=b\r\n"
      "Content-Length: 3000000\r\n";
  CHECK(Raw(port, upload + "\r\n") == "HTTP/1.1 413 Payload Too Large");
  // A token-shaped cookie the server does not know gets no larger limit: refused unread.
  CHECK(Raw(port, upload + "Cookie: emotion_token=" + std::string(43, 'x') + "\r\n\r\n" +
                      std::string(3000000, '-')) == "HTTP/1.1 413 Payload Too Large");
  CHECK(Raw(port, "GET nothing HTTP/1.1\r\nHost: x\r\n\r\n").rfind("HTTP/1.1 400", 0) == 0);
  // A body framed any way but Content-Length or exactly "chunked" is refused, and what follows
  // it is never read as a request of its own (smuggling behind a proxy).
  const std::string smuggled = "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n";
  for (const std::string te :
       {"Transfer-Encoding: xchunked\r\n", "Transfer-Encoding: chunked, identity\r\n",
        "Transfer-Encoding: chunked\r\nTransfer-Encoding: identity\r\n",
        "Transfer-Encoding: chunked\r\nContent-Length: 5\r\n"}) {
    CAPTURE(te);
    std::string request = "POST /login HTTP/1.1\r\nHost: x\r\n";
    request += te;
    request += "\r\n";
    request += smuggled;
    const std::string replies = RawAll(port, request);
    CHECK(replies.rfind("HTTP/1.1 400", 0) == 0);
    CHECK(replies.find("200 OK") == std::string::npos);  // /healthz never answered: closed
  }
  // (Beast refuses the last two as it reads the headers; the first two are ours to refuse.)
  CHECK(RawAll(port, "POST /login HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: xchunked\r\n\r\n")
            .find("Transfer-Encoding must be exactly") != std::string::npos);
  // Chunked as it should be is read.
  const std::string chunked = RawAll(port,
                                     "POST /login HTTP/1.1\r\nHost: x\r\nConnection: close\r\n"
                                     "Content-Type: application/x-www-form-urlencoded\r\n"
                                     "Transfer-Encoding: chunked\r\n\r\n6\r\nname=a\r\n0\r\n\r\n");
  CHECK(chunked.rfind("HTTP/1.1 400", 0) != 0);
  WebClient b = w.Browser();
  CHECK(b.Send("POST", "/login", "name=%zz", "application/x-www-form-urlencoded").status == 400);
  // Not UTF-8 in a form, a query or the address: 400 naming where, never the server's error.
  const HttpReply not_text =
      b.Send("POST", "/login", "name=ann&password=%FF", "application/x-www-form-urlencoded");
  CHECK(not_text.status == 400);
  CHECK(not_text.body.find("The form field 'password' is not UTF-8 text.") != std::string::npos);
  const HttpReply not_text_query = b.Get("/patients?q=%C0%AF");
  CHECK(not_text_query.status == 400);
  CHECK(not_text_query.body.find("The query field 'q' is not UTF-8 text.") != std::string::npos);
  CHECK(b.Get("/patients/%FF").status == 400);
  {
    // Signed in, where the old code reached the server: changing a password to bytes.
    WebClient ther = w.SignIn("ther");
    const HttpReply form = ther.Get("/password");
    const HttpReply changed = ther.PostForm("/password", {{"csrf", WebClient::Csrf(form.body)},
                                                          {"old", "\xFF"},
                                                          {"new", "a good long password"},
                                                          {"again", "a good long password"}});
    CHECK(changed.status == 400);
    CHECK(changed.body.find("not UTF-8 text") != std::string::npos);
  }
  CHECK(b.Get("/patients?q=%").status == 400);
  CHECK(b.Get("/static/nothing.js").status == 404);

  // A client that starts a request and stops is cut off after request_timeout.
  const auto start = std::chrono::steady_clock::now();
  CHECK(Raw(port, "GET /login HTTP/1.1\r\nHost: x\r\n").empty());
  CHECK(std::chrono::steady_clock::now() - start >= 400ms);
  CHECK(std::chrono::steady_clock::now() - start < 10s);
}

TEST_CASE("at most max_connections at once, and room again when one goes", "[web]") {
  PortalWorld w([](web::HttpOptions& h) { h.max_connections = 4; });
  namespace net = boost::asio;
  net::io_context io;
  const net::ip::tcp::endpoint at(net::ip::make_address("127.0.0.1"),
                                  static_cast<unsigned short>(w.http->port()));
  std::vector<std::unique_ptr<net::ip::tcp::socket>> held;
  for (int i = 0; i < 4; ++i) {
    held.push_back(std::make_unique<net::ip::tcp::socket>(io));
    held.back()->connect(at);
  }
  // The four are accepted (one answers), then a fifth is closed without an answer.
  net::write(*held[0], net::buffer(std::string("GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")));
  char buf[512];
  boost::system::error_code ec;
  CHECK(held[0]->read_some(net::buffer(buf), ec) > 0);
  CHECK(Raw(w.http->port(), "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n").empty());
  held.clear();
  bool answered = false;
  for (int i = 0; i < 100 && !answered; ++i) {
    std::this_thread::sleep_for(20ms);
    answered = Raw(w.http->port(), "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n") == "HTTP/1.1 200 OK";
  }
  CHECK(answered);
}

TEST_CASE("uploads: a made-up token gets no large-body slot, so an admin's upload is still read",
          "[web]") {
  PortalWorld w;
  namespace net = boost::asio;
  net::io_context io;
  // Four uploads that send their head and a little of a large body, then stall: as slow clients
  // holding the slots did before the server was asked about the cookie.
  std::vector<std::unique_ptr<net::ip::tcp::socket>> stalled;
  std::vector<std::string> answers;
  for (int i = 0; i < 4; ++i) {
    auto socket = std::make_unique<net::ip::tcp::socket>(io);
    socket->connect(net::ip::tcp::endpoint(net::ip::make_address("127.0.0.1"),
                                           static_cast<unsigned short>(w.http->port())));
    const std::string head =
        std::string("POST ") + web::kUploadPath +
        " HTTP/1.1\r\nHost: x\r\nContent-Type: multipart/form-data; boundary=b\r\n"
        "Content-Length: 3000000\r\nCookie: emotion_token=" +
        std::string(43, 'a' + i) + "\r\n\r\n" + std::string(1000, '-');
    net::write(*socket, net::buffer(head));
    stalled.push_back(std::move(socket));
  }
  // Each is answered at once, unread, with 413.
  for (auto& socket : stalled) {
    timeval wait{5, 0};
    ::setsockopt(socket->native_handle(), SOL_SOCKET, SO_RCVTIMEO, &wait, sizeof wait);
    char buf[256];
    boost::system::error_code ec;
    const std::size_t n = socket->read_some(net::buffer(buf), ec);
    answers.emplace_back(buf, ec ? 0 : n);
    CHECK(answers.back().rfind("HTTP/1.1 413", 0) == 0);
  }
  WebClient admin = w.SignIn(kAdminName);
  const std::string csrf = WebClient::Csrf(admin.Get("/admin").body);
  const HttpReply up =
      admin.Send("POST", web::kUploadPath, RoutineUpload(csrf, "sun-while-stalled"),
                 std::string("multipart/form-data; boundary=") + kBoundary);
  INFO(ErrorText(up.body));
  CHECK(up.status == 200);
  CHECK(up.body.find("Uploaded the routine") != std::string::npos);
}

namespace {

double SecondsOf(const std::function<void()>& f) {
  const auto start = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

TEST_CASE(
    "a flood of sign-ins: the other pages answer, the flooding address gets its share, others sign "
    "in",
    "[web]") {
  // The real Argon2id limits: each sign-in costs the server tens of milliseconds. The portal sits
  // behind a proxy on 127.0.0.1 that says who each client is.
  PortalWorld w([](web::HttpOptions& h) { h.trusted_proxies = {"127.0.0.1"}; }, false,
                [](server::ServerOptions& o) {
                  o.accounts.password_limits = server::PasswordLimits::Interactive();
                });
  std::atomic<bool> stop{false};
  std::atomic<int> answers{0}, refused_for_client{0};
  std::vector<std::thread> flood;
  flood.reserve(60);
  // 60 clients of one address, each with the form's token, posting made-up names as fast as
  // they are answered.
  for (int t = 0; t < 60; ++t) {
    flood.emplace_back([&, t] {
      const std::map<std::string, std::string> from{{"X-Forwarded-For", "203.0.113.9"}};
      WebClient b = w.Browser();
      const std::string csrf = WebClient::Csrf(b.Get("/login", from).body);
      for (int i = 0; !stop; ++i) {
        const HttpReply r =
            b.PostForm("/login",
                       {{"csrf", csrf},
                        {"name", "nobody-" + std::to_string(t) + "-" + std::to_string(i)},
                        {"password", "guess guess"}},
                       from);
        if (r.status == 429) {
          ++refused_for_client;
          std::this_thread::sleep_for(5ms);
        }
        ++answers;
      }
    });
  }
  while (answers < 120) std::this_thread::sleep_for(5ms);
  std::vector<double> health, pages;
  for (int i = 0; i < 20; ++i) {
    health.push_back(SecondsOf([&] { CHECK(w.Browser().Get("/healthz").status == 200); }));
    pages.push_back(SecondsOf([&] { CHECK(w.Browser().Get("/login").status == 200); }));
  }
  // Someone at another address signs in meanwhile.
  const std::map<std::string, std::string> home{{"X-Forwarded-For", "198.51.100.4"}};
  WebClient pat = w.Browser();
  const std::string csrf = WebClient::Csrf(pat.Get("/login", home).body);
  int status = 0;
  const double sign_in = SecondsOf([&] {
    status =
        pat.PostForm("/login", {{"csrf", csrf}, {"name", "pat"}, {"password", kPassword}}, home)
            .status;
  });
  stop = true;
  for (std::thread& t : flood) t.join();
  std::sort(health.begin(), health.end());
  std::sort(pages.begin(), pages.end());
  CAPTURE(health, pages, sign_in, answers.load(), refused_for_client.load());
  CHECK(health.back() < 0.5);
  CHECK(pages.back() < 0.5);
  CHECK(status == 303);
  CHECK(sign_in < 3.0);
  CHECK(refused_for_client > 0);  // the flooding address has its two, and is told so past them
}

TEST_CASE(
    "report pages: at most max_take_pages hold a whole take at once, the others wait their turn",
    "[web]") {
  for (const int most : {1, 2}) {
    CAPTURE(most);
    PortalWorld w({}, false, {}, [most](web::PortalOptions& o) { o.max_take_pages = most; });
    const std::string sid = std::to_string(w.FinishedSession());
    // Signed in one after another (one name's sign-ins are checked one at a time), then six
    // reports asked at once, more than the portal's four handler threads.
    std::vector<WebClient> browsers;
    browsers.reserve(6);
    for (int i = 0; i < 6; ++i) browsers.push_back(w.SignIn("ther"));
    std::atomic<int> reports{0};
    std::vector<std::thread> asking;
    asking.reserve(browsers.size());
    for (WebClient& b : browsers) {
      asking.emplace_back([&] {
        const HttpReply r = b.Get("/sessions/" + sid);
        if (r.status == 200 && r.body.find("curves") != std::string::npos) ++reports;
      });
    }
    for (std::thread& t : asking) t.join();
    CHECK(reports == 6);  // every one made, in turn
    CHECK(w.portal->take_pages_peak() >= 1);
    CHECK(w.portal->take_pages_peak() <= most);
  }
}

TEST_CASE("the client of a request: the peer, or what a trusted proxy forwarded for", "[web]") {
  for (const bool trusted : {false, true}) {
    web::HttpOptions options;
    options.listen = "127.0.0.1:0";
    if (trusted) options.trusted_proxies = {"127.0.0.1"};
    auto started = web::HttpServer::Start(options, [](const web::Request& r) {
      web::Response resp;
      resp.content_type = "text/plain";
      resp.body = r.client;
      return resp;
    });
    REQUIRE(started.ok());
    WebClient b((*started)->port());
    CHECK(b.Get("/").body == "127.0.0.1");
    // The last hop is what the proxy saw; what the client wrote before it is not believed.
    const std::string forwarded = b.Get("/", {{"X-Forwarded-For", "10.9.9.9, 192.0.2.7"}}).body;
    CHECK(forwarded == (trusted ? "192.0.2.7" : "127.0.0.1"));
    // Not an address: the proxy itself.
    CHECK(b.Get("/", {{"X-Forwarded-For", "192.0.2.7, not-an-address"}}).body == "127.0.0.1");
  }
}

TEST_CASE("a health check answers on the I/O thread while every handler thread is busy", "[web]") {
  web::HttpOptions options;
  options.listen = "127.0.0.1:0";
  options.handler_threads = 1;
  // The portal's own: /healthz is one of these.
  web::HttpOptions portal_options;
  PortalWorld w;
  w.portal->ConfigureHttp(portal_options);
  REQUIRE(portal_options.on_io_thread.contains("/healthz"));
  options.on_io_thread = portal_options.on_io_thread;
  std::mutex mu;
  std::condition_variable cv;
  bool release = false, holding = false;
  auto started = web::HttpServer::Start(options, [&](const web::Request&) {
    std::unique_lock lock(mu);
    holding = true;
    cv.notify_all();
    cv.wait_for(lock, std::chrono::seconds(20), [&] { return release; });
    web::Response resp;
    resp.content_type = "text/plain";
    resp.body = "slow\n";
    return resp;
  });
  REQUIRE(started.ok());
  const int port = (*started)->port();
  std::atomic<bool> slow_answered{false};
  std::thread slow([&] {
    WebClient c(port);
    CHECK(c.Get("/patients").body == "slow\n");
    slow_answered = true;
  });
  {
    std::unique_lock lock(mu);
    REQUIRE(cv.wait_for(lock, std::chrono::seconds(10), [&] { return holding; }));
  }
  // The only handler thread is held: the health check answers all the same, and HEAD too.
  WebClient b(port);
  const HttpReply health = b.Get("/healthz");
  CHECK(health.status == 200);
  CHECK(health.body == "ok\n");
  CHECK(health.Header("x-content-type-options") == "nosniff");  // the portal's headers too
  CHECK(b.Send("HEAD", "/healthz", "", "").status == 200);
  CHECK_FALSE(slow_answered);
  {
    std::lock_guard lock(mu);
    release = true;
  }
  cv.notify_all();
  slow.join();
  CHECK(slow_answered);
}

TEST_CASE("a stream that fails part way ends without its last chunk, and HEAD starts none",
          "[web]") {
  std::atomic<int> runs{0};
  web::HttpOptions options;
  options.listen = "127.0.0.1:0";
  auto started = web::HttpServer::Start(options, [&](const web::Request& r) {
    web::Response resp;
    resp.content_type = "text/plain";
    resp.stream = [&runs, fail = r.path == "/fail"](web::BodySink& sink) {
      ++runs;
      sink.Write("first part\n");
      if (fail) throw std::runtime_error("the source broke");
      sink.Write("second part\n");
    };
    return resp;
  });
  REQUIRE(started.ok());
  const int port = (*started)->port();
  WebClient b(port);
  const HttpReply whole = b.Get("/ok");
  CHECK(whole.body == "first part\nsecond part\n");
  CHECK(runs == 1);
  // Beast reads the cut body as a partial message: the client knows it is not the whole file.
  CHECK_THROWS(b.Get("/fail"));
  CHECK(runs == 2);
  const HttpReply head = b.Send("HEAD", "/ok", "", "");
  CHECK(head.status == 200);
  CHECK(head.body.empty());
  CHECK(runs == 2);
}

TEST_CASE("multipart and url-encoded parsing refuse what does not follow the format", "[web]") {
  std::map<std::string, std::string> out;
  CHECK(web::ParseUrlEncoded("a=1&b=two+words&c=%C3%A9", out));
  CHECK(out["b"] == "two words");
  CHECK(out["c"] == "\xC3\xA9");
  out.clear();
  CHECK_FALSE(web::ParseUrlEncoded("a=%4", out));
  std::string many;
  for (int i = 0; i < 65; ++i) many += "f" + std::to_string(i) + "=1&";
  CHECK_FALSE(web::ParseUrlEncoded(many, out));
  // A form may have more (the routine editor's), up to its own limit.
  CHECK(web::ParseUrlEncoded(many, out, web::kMaxFormFields));
  for (std::size_t i = 65; i <= web::kMaxFormFields; ++i) many += "f" + std::to_string(i) + "=1&";
  CHECK_FALSE(web::ParseUrlEncoded(many, out, web::kMaxFormFields));
  const auto cookies = web::ParseCookies("a=1; emotion_token=abc; b=");
  CHECK(cookies.at("emotion_token") == "abc");
  // A name sent twice (one may have been tossed from a sibling domain) is neither value.
  const auto tossed =
      web::ParseCookies("emotion_token=mine; a=1; emotion_token=theirs; emotion_token=third");
  CHECK(tossed.count("emotion_token") == 0);
  CHECK(tossed.at("a") == "1");
  CHECK(web::UrlEncode("a b/<") == "a%20b%2F%3C");
  CHECK(web::IsUtf8("plain, \xC3\xA9t\xC3\xA9, \xE2\x82\xAC, \xF0\x9F\x98\x80"));
  for (const char* bad : {"\xFF", "\xC3", "\xC0\xAF", "\xE0\x80\xAF", "\xED\xA0\x80",
                          "\xF4\x90\x80\x80", "\x80", "a\xE2\x82"}) {
    CAPTURE(bad);
    CHECK_FALSE(web::IsUtf8(bad));
  }
}

namespace {

// quinn's prescription, by the admin: three a week from Monday 4 January (the server's clock is
// on Friday 15 January 2027), and no session done.
void PrescribeForQuinn(PortalWorld& w) {
  v1::PrescribeRequest req;
  req.set_patient_id(w.quinn);
  v1::Prescription* p = req.mutable_prescription();
  v1::PrescribedRoutine* r = p->add_routines();
  r->set_routine_id("sun-salutation");
  r->set_tolerance_deg(20);
  r->set_hold_s(1);
  p->set_times_per_week(3);
  p->set_from("2027-01-04");
  p->set_until("2027-03-28");
  v1::PrescriptionVersion out;
  REQUIRE(w.server.programmes()->Prescribe(Ctx(w.server.admin_token()).get(), req, &out).ok());
}

std::size_t Versions(PortalWorld& w, std::int64_t patient) {
  v1::ListPrescriptionsRequest req;
  req.set_patient_id(patient);
  v1::ListPrescriptionsResponse out;
  REQUIRE(
      w.server.programmes()->ListPrescriptions(Ctx(w.server.admin_token()).get(), req, &out).ok());
  return static_cast<std::size_t>(out.versions_size());
}

}  // namespace

TEST_CASE("programme pages: who needs attention comes first, with the reasons and adherence",
          "[web]") {
  PortalWorld w;
  w.server.Assign(w.ther, w.quinn);
  PrescribeForQuinn(w);
  WebClient b = w.SignIn("ther");
  const HttpReply list = b.Get("/patients");
  REQUIRE(list.status == 200);
  // quinn has missed every session: ahead of pat, whose name comes first.
  const std::size_t quinn_at = list.body.find("/patients/" + std::to_string(w.quinn) + "\"");
  const std::size_t pat_at = list.body.find("/patients/" + std::to_string(w.pat) + "\"");
  REQUIRE(quinn_at != std::string::npos);
  REQUIRE(pat_at != std::string::npos);
  CHECK(quinn_at < pat_at);
  CHECK(list.body.find("<span class=\"reason\">adherence 0% over four weeks</span>") !=
        std::string::npos);
  CHECK(list.body.find("<td>0% / 0%</td>") != std::string::npos);
  CHECK(list.body.find("no programme") != std::string::npos);  // pat's row

  // A clinic that asks less: nobody needs attention (the lowest adherence still comes first).
  PortalWorld lenient({}, false, {}, [](web::PortalOptions& o) {
    o.attention.four_weeks_below_percent = 0;
    o.attention.week_below_percent = 0;
  });
  lenient.server.Assign(lenient.ther, lenient.quinn);
  PrescribeForQuinn(lenient);
  WebClient c = lenient.SignIn("ther");
  const HttpReply calm = c.Get("/patients");
  REQUIRE(calm.status == 200);
  CHECK(calm.body.find("class=\"reason\"") == std::string::npos);
  CHECK(calm.body.find("<td>0% / 0%</td>") != std::string::npos);
}

TEST_CASE("patients: one patient the server cannot answer for costs only their own row's figures",
          "[web]") {
  PortalWorld w;
  w.server.Assign(w.ther, w.quinn);
  PrescribeForQuinn(w);
  w.FinishedSession();  // pat's
  // quinn's stored prescription now names a time zone no server knows: their programme, and so
  // the overview call of every patient asked with them, fails.
  {
    auto db = storage::Database::Open(w.server.db_path(), {});
    REQUIRE(db.ok());
    REQUIRE(
        (*db)
            ->Execute("UPDATE prescriptions SET time_zone = 'Nowhere/Else' WHERE patient_id = " +
                      std::to_string(w.quinn))
            .ok());
  }
  WebClient b = w.SignIn("ther");
  const HttpReply list = b.Get("/patients");
  REQUIRE(list.status == 200);
  // pat's row keeps its figures; quinn's is there with the name alone.
  CHECK(list.body.find(", finished</td><td>1</td>") != std::string::npos);
  const std::size_t quinn_at = list.body.find("/patients/" + std::to_string(w.quinn) + "\"");
  REQUIRE(quinn_at != std::string::npos);
  const std::size_t row_end = list.body.find("</tr>", quinn_at);
  CHECK(list.body.substr(quinn_at, row_end - quinn_at).find("no programme") != std::string::npos);
}

TEST_CASE("programme pages: a patient's programme, its versions and chart, and the form", "[web]") {
  PortalWorld w;
  w.server.Assign(w.ther, w.quinn);
  PrescribeForQuinn(w);
  WebClient b = w.SignIn("ther");
  const std::string page_path = "/patients/" + std::to_string(w.quinn);
  const HttpReply page = b.Get(page_path);
  REQUIRE(page.status == 200);
  CHECK(page.body.find("Version 1, prescribed") != std::string::npos);
  CHECK(page.body.find("3 sessions a week, 2027-01-04 to 2027-03-28 (UTC)") != std::string::npos);
  CHECK(page.body.find("This week 0 of 3 done.") != std::string::npos);
  CHECK(page.body.find("id=\"adherence-chart\"") != std::string::npos);
  std::size_t bars = 0;
  for (std::size_t at = page.body.find("<rect class=\"due\""); at != std::string::npos;
       at = page.body.find("<rect class=\"due\"", at + 1)) {
    ++bars;
  }
  CHECK(bars == 8);
  CHECK(page.body.find("week of 2027-01-04: 0 of 3 done") != std::string::npos);
  REQUIRE(page.body.find("id=\"prescribe\"") != std::string::npos);

  // The form prescribes version 2: on Mondays and Thursdays, a wider gate.
  const std::string csrf = WebClient::Csrf(page.body);
  std::vector<std::pair<std::string, std::string>> form = {{"csrf", csrf},
                                                           {"routine_0", "sun-salutation"},
                                                           {"tolerance_0", "22"},
                                                           {"hold_0", "1.5"},
                                                           {"routine_1", ""},
                                                           {"frequency", "days"},
                                                           {"day_mon", "1"},
                                                           {"day_thu", "1"},
                                                           {"from", "2027-01-04"},
                                                           {"until", "2027-03-28"},
                                                           {"time_zone", "Europe/Amsterdam"},
                                                           {"note", "Slowly."},
                                                           {"progression", "1"},
                                                           {"min_deg", "10"},
                                                           {"max_deg", "30"}};
  const HttpReply saved = b.PostForm(page_path + "/programme", form);
  CHECK(saved.status == 303);
  CHECK(Versions(w, w.quinn) == 2);
  const HttpReply after = b.Get(page_path);
  CHECK(after.body.find("Version 2, prescribed") != std::string::npos);
  CHECK(after.body.find("on Mon, Thu, 2027-01-04 to 2027-03-28 (Europe/Amsterdam)") !=
        std::string::npos);
  CHECK(after.body.find("progression 2° after 3 over 85 or 2 under 60, within 10–30°") !=
        std::string::npos);
  CHECK(after.body.find("value=\"22\"") != std::string::npos);  // the form starts from it

  // A rule broken: the server's words, nothing stored.
  form[9].second = "2027-01-01";  // until before from
  const HttpReply refused = b.PostForm(page_path + "/programme", form);
  CHECK(refused.status == 400);
  CHECK(ErrorText(refused.body).find("until: 2027-01-01 is before 2027-01-04") !=
        std::string::npos);
  form[9].second = "2027-03-28";
  form[2].second = "wide";
  CHECK(b.PostForm(page_path + "/programme", form).status == 400);
  CHECK(Versions(w, w.quinn) == 2);
  form[2].second = "22";

  // The patient reads their programme and cannot prescribe.
  WebClient q = w.SignIn("quinn");
  const HttpReply own = q.Get(page_path);
  REQUIRE(own.status == 200);
  CHECK(own.body.find("Version 2, prescribed") != std::string::npos);
  CHECK(own.body.find("id=\"prescribe\"") == std::string::npos);
  form[0].second = WebClient::Csrf(own.body);
  CHECK(q.PostForm(page_path + "/programme", form).status == 403);
  // Another therapist's patient.
  WebClient u = w.SignIn("uma");
  const std::string pat_path = "/patients/" + std::to_string(w.pat) + "/programme";
  form[0].second = WebClient::Csrf(u.Get("/password").body);
  const HttpReply denied = u.PostForm(pat_path, form);
  INFO(ErrorText(denied.body));
  CHECK(denied.status == 403);
  CHECK(Versions(w, w.pat) == 0);
}

}  // namespace emotion::testing

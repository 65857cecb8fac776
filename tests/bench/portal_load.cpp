// Load on the therapists' portal (docs/benchmarks.md, "Portal"): many signed-in therapists at once
// (each their own account) browsing the patient list, a patient's page and a session's report,
// downloading the take as CSV, and watching a live session's event stream, against the real session
// server and the real portal in this process (both on port 0, SQLite in a temporary folder), one
// agent streaming the live session at 100 Hz. Every user has their own connections.
//
// First each page is timed alone (one user, nothing else running: the baseline), then under the
// load, in the same run; and /healthz is probed every 50 ms throughout. Reports each page's
// median, 99th percentile and worst time, the requests per second, and the live watchers'
// events per second.
//
//   portal_load [--users N] [--watchers W] [--seconds S] [--healthz-in-pool]
// (--users: therapists browsing and downloading, default 16; --watchers: of them, how many watch
//  the live session instead, default 4; --seconds: how long the load runs, default 10;
//  --healthz-in-pool: /healthz answered by the handler threads, as before it had the I/O
//  thread's, for the baseline in the same run)
#define CATCH_CONFIG_RUNNER  // the fixtures' helpers include Catch; nothing here runs a test
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "emotion/routine.h"
#include "http.h"
#include "portal.h"
#include "server/server.h"
#include "server_fixture.h"
#include "test_agent.h"
#include "web_client.h"

namespace {

namespace v1 = emotion::v1;
using emotion::testing::HttpReply;
using emotion::testing::TestAgent;
using emotion::testing::WebClient;
using Clock = std::chrono::steady_clock;

constexpr const char* kUsage =
    "usage: portal_load [--users N] [--watchers W] [--seconds S] [--healthz-in-pool]\n";
constexpr int kPatients = 4;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

// Times per page kind, from any thread.
class Timings {
 public:
  void Add(const std::string& page, double seconds, bool ok) {
    std::lock_guard lock(mu_);
    times_[page].push_back(seconds);
    if (!ok) ++failed_[page];
  }
  std::map<std::string, std::vector<double>> times() const {
    std::lock_guard lock(mu_);
    return times_;
  }
  int failed(const std::string& page) const {
    std::lock_guard lock(mu_);
    auto it = failed_.find(page);
    return it == failed_.end() ? 0 : it->second;
  }

 private:
  mutable std::mutex mu_;
  std::map<std::string, std::vector<double>> times_;
  std::map<std::string, int> failed_;
};

struct Pages {
  std::vector<std::pair<std::string, std::string>> all;  // kind, address
};

// The server, its accounts and sessions, and the portal in front of it.
struct World {
  std::string dir;
  std::unique_ptr<emotion::server::Server> server;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<emotion::web::Portal> portal;
  std::unique_ptr<emotion::web::HttpServer> http;
  std::vector<std::int64_t> patients, finished;
  std::int64_t live_session = 0;
  std::string live_token;

  std::string Login(const std::string& name) const {
    v1::LoginRequest req;
    req.set_name(name);
    req.set_password(emotion::testing::kPassword);
    v1::LoginResponse resp;
    auto ctx = emotion::testing::Ctx("");
    if (!v1::Accounts::NewStub(channel)->Login(ctx.get(), req, &resp).ok())
      throw std::runtime_error("login " + name);
    return resp.token();
  }
  std::int64_t Register(const std::string& admin, const std::string& name, v1::Role role) const {
    v1::RegisterRequest req;
    req.set_name(name);
    req.set_password(emotion::testing::kPassword);
    req.set_role(role);
    v1::Account made;
    auto ctx = emotion::testing::Ctx(admin);
    if (!v1::Accounts::NewStub(channel)->Register(ctx.get(), req, &made).ok())
      throw std::runtime_error("register " + name);
    return made.id();
  }
  v1::Session Start(const std::string& token) const {
    v1::StartSessionRequest req;
    req.set_routine_id("sun-salutation");
    req.set_mode(v1::SESSION_MODE_LIVE);
    v1::Session s;
    auto ctx = emotion::testing::Ctx(token);
    if (!v1::Sessions::NewStub(channel)->StartSession(ctx.get(), req, &s).ok())
      throw std::runtime_error("start");
    return s;
  }

  // `therapists`: accounts ther0, ther1, ..., each looking after every patient.
  World(int therapists, bool healthz_in_pool) {
    dir = std::filesystem::temp_directory_path() / ("portal_load." + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    emotion::server::ServerOptions o;
    o.listen = "127.0.0.1:0";
    o.db_path = dir + "/portal.db";
    o.accounts.password_limits = emotion::server::PasswordLimits::Minimum();
    if (!emotion::server::CreateAdmin(o.db_path, emotion::testing::kAdminName,
                                      emotion::testing::kPassword, o.accounts.password_limits)
             .ok()) {
      throw std::runtime_error("create the admin");
    }
    auto started = emotion::server::Server::Start(o);
    if (!started.ok()) throw std::runtime_error(started.status().message());
    server = std::move(*started);
    channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(server->port()),
                                  grpc::InsecureChannelCredentials());
    const std::string admin = Login(emotion::testing::kAdminName);
    std::vector<std::int64_t> ther;
    for (int t = 0; t < therapists; ++t)
      ther.push_back(Register(admin, "ther" + std::to_string(t), v1::ROLE_THERAPIST));
    auto routine = emotion::BuiltinRoutine("sun-salutation");
    if (!routine.ok()) throw std::runtime_error(routine.status().message());
    const emotion::Take expert = emotion::MakeExpertTake(*routine);
    for (int i = 0; i <= kPatients; ++i) {
      const std::int64_t id = Register(admin, "pat" + std::to_string(i), v1::ROLE_PLAYER);
      for (std::int64_t t : ther) {
        v1::AssignPatientRequest assign;
        assign.set_therapist_id(t);
        assign.set_patient_id(id);
        v1::AssignPatientResponse assigned;
        auto ctx = emotion::testing::Ctx(admin);
        if (!v1::Accounts::NewStub(channel)->AssignPatient(ctx.get(), assign, &assigned).ok()) {
          throw std::runtime_error("assign");
        }
      }
      patients.push_back(id);
      const std::string token = Login("pat" + std::to_string(i));
      const v1::Session s = Start(token);
      if (i == kPatients) {  // the last one stays live, streamed during the run
        live_session = s.id();
        live_token = token;
        break;
      }
      auto stub = v1::Sessions::NewStub(channel);
      TestAgent agent(*stub, token, s.id());
      if (!agent.ready()) throw std::runtime_error("agent not ready");
      emotion::testing::FollowCoach(agent, expert);
      if (!agent.Finish().ok()) throw std::runtime_error("finish");
      finished.push_back(s.id());
    }
    // The sessions' feedback is made after the agents finish: wait for the reports.
    for (std::int64_t id : finished) {
      for (int i = 0; i < 400; ++i) {
        v1::GetSessionRequest req;
        req.set_session_id(id);
        v1::Session s;
        auto ctx = emotion::testing::Ctx(admin);
        if (v1::History::NewStub(channel)->GetSession(ctx.get(), req, &s).ok() &&
            s.state() == v1::SESSION_STATE_FINISHED) {
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(25));
      }
    }
    emotion::web::PortalOptions po;
    po.channel = channel;
    po.server = "127.0.0.1:" + std::to_string(server->port());
    portal = std::make_unique<emotion::web::Portal>(po);
    emotion::web::HttpOptions h;
    h.listen = "127.0.0.1:0";
    portal->ConfigureHttp(h);
    if (healthz_in_pool) h.on_io_thread.clear();
    auto web = emotion::web::HttpServer::Start(
        h, [this](const emotion::web::Request& r) { return portal->Handle(r); });
    if (!web.ok()) throw std::runtime_error(web.status().message());
    http = std::move(*web);
  }
  ~World() {
    http.reset();
    portal.reset();
    server.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }

  WebClient SignedIn(int therapist) const {
    WebClient b(http->port());
    const HttpReply form = b.Get("/login");
    const HttpReply in = b.PostForm("/login", {{"csrf", WebClient::Csrf(form.body)},
                                               {"name", "ther" + std::to_string(therapist)},
                                               {"password", emotion::testing::kPassword}});
    if (in.status != 303) throw std::runtime_error("sign-in: " + std::to_string(in.status));
    return b;
  }

  // The pages a browsing therapist opens, in turn.
  Pages Browsing(int user) const {
    Pages p;
    const std::int64_t patient = patients[static_cast<std::size_t>(user) % kPatients];
    const std::int64_t session = finished[static_cast<std::size_t>(user) % finished.size()];
    p.all = {{"patient list", "/patients"},
             {"patient page", "/patients/" + std::to_string(patient)},
             {"session report", "/sessions/" + std::to_string(session)},
             {"CSV download", "/sessions/" + std::to_string(session) + "/download?format=csv"},
             {"style sheet", "/static/portal.css"}};
    return p;
  }
};

void Browse(const World& w, WebClient& b, int user, Timings& t,
            const std::function<bool()>& go_on) {
  const Pages pages = w.Browsing(user);
  for (std::size_t i = 0; go_on(); ++i) {
    const auto& [kind, address] = pages.all[i % pages.all.size()];
    const auto start = Clock::now();
    bool ok = false;
    try {
      ok = b.Get(address).status == 200;
    } catch (const std::exception&) {
    }
    t.Add(kind, Seconds(Clock::now() - start), ok);
  }
}

void Print(const char* title, const Timings& t, double seconds) {
  std::printf("%s\n%-16s %8s %8s %8s %8s %6s %7s\n", title, "page", "count", "p50 ms", "p99 ms",
              "max ms", "failed", "per s");
  for (const auto& [page, v] : t.times()) {
    std::printf("%-16s %8zu %8.1f %8.1f %8.1f %6d %7.1f\n", page.c_str(), v.size(),
                1000 * Percentile(v, 0.5), 1000 * Percentile(v, 0.99), 1000 * Percentile(v, 1.0),
                t.failed(page), seconds > 0 ? static_cast<double>(v.size()) / seconds : 0.0);
  }
}

}  // namespace

int main(int argc, char** argv) {
  int users = 16, watchers = 4, seconds = 10;
  bool healthz_in_pool = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--healthz-in-pool") {
      healthz_in_pool = true;
      continue;
    }
    int* target = a == "--users"      ? &users
                  : a == "--watchers" ? &watchers
                  : a == "--seconds"  ? &seconds
                                      : nullptr;
    if (target == nullptr || i + 1 >= argc || (*target = std::atoi(argv[++i])) <= 0) {
      std::fputs(kUsage, stderr);
      return 2;
    }
  }
  try {
    World w(users, healthz_in_pool);
    // The live session's agent streams the expert's take over and over at 100 Hz.
    std::atomic<bool> stop{false};
    auto live_stub = v1::Sessions::NewStub(w.channel);
    std::thread agent_thread([&] {
      TestAgent agent(*live_stub, w.live_token, w.live_session);
      const emotion::Take expert =
          emotion::MakeExpertTake(*emotion::BuiltinRoutine("sun-salutation"));
      const auto begin = Clock::now();
      for (std::uint64_t seq = 1; !stop && agent.ready(); ++seq) {
        emotion::Frame f = expert.frames[(seq - 1) % expert.frames.size()];
        f.time_s = 0.01 * static_cast<double>(seq);
        if (!agent.Send(emotion::testing::WireFrame(seq, f))) break;
        std::this_thread::sleep_until(begin + std::chrono::milliseconds(10 * seq));
      }
    });

    // The baseline: each page alone.
    Timings alone;
    {
      WebClient b = w.SignedIn(0);
      int rounds = 0;
      Browse(w, b, 0, alone, [&] { return rounds++ < 100; });
    }
    // Everyone signs in first, one after another: the portal lets one address have only a few
    // sign-ins under way (docs/portal.md), and here every user comes from 127.0.0.1.
    std::vector<WebClient> browsers;
    for (int u = 0; u < users; ++u) browsers.push_back(w.SignedIn(u));
    Timings loaded, health;
    std::atomic<long> events{0};
    const auto until = Clock::now() + std::chrono::seconds(seconds);
    const auto go_on = [&] { return Clock::now() < until; };
    std::vector<std::thread> threads;
    for (int u = 0; u < users; ++u) {
      if (u < watchers) {
        threads.emplace_back([&, u] {
          WebClient& b = browsers[static_cast<std::size_t>(u)];
          const auto left =
              std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now());
          emotion::testing::ReadEvents(b, "/live/" + std::to_string(w.live_session) + "/events",
                                       left, [&](const std::string&, const std::string&) {
                                         ++events;
                                         return go_on();
                                       });
        });
      } else {
        threads.emplace_back(
            [&, u] { Browse(w, browsers[static_cast<std::size_t>(u)], u, loaded, go_on); });
      }
    }
    threads.emplace_back([&] {
      while (go_on()) {
        const auto start = Clock::now();
        bool ok = false;
        try {
          ok = WebClient(w.http->port()).Get("/healthz").status == 200;
        } catch (const std::exception&) {
        }
        health.Add("/healthz", Seconds(Clock::now() - start), ok);
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    });
    for (std::thread& t : threads) t.join();
    stop = true;
    agent_thread.join();

    Print("each page alone (one user, 20 rounds):", alone, 0);
    std::printf("\n");
    Print(("under load: " + std::to_string(users - watchers) + " browsing, " +
           std::to_string(watchers) + " watching live, " + std::to_string(seconds) + " s:")
              .c_str(),
          loaded, seconds);
    Print("", health, seconds);
    std::printf("live events %.1f a second per watcher\n",
                watchers > 0 ? static_cast<double>(events) / seconds / watchers : 0.0);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "portal_load: %s\n", e.what());
    return 1;
  }
  return 0;
}

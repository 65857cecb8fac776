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

#include "bench_clinic.h"
#include "emotion/routine.h"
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
  emotion::testing::BenchClinic clinic{"portal_load"};
  std::vector<std::int64_t> patients, finished;
  std::int64_t live_session = 0;
  std::string live_token;

  // `therapists`: accounts ther0, ther1, ..., each looking after every patient.
  World(int therapists, bool healthz_in_pool) {
    std::vector<std::int64_t> ther;
    for (int t = 0; t < therapists; ++t)
      ther.push_back(clinic.Register("ther" + std::to_string(t), v1::ROLE_THERAPIST));
    auto routine = emotion::BuiltinRoutine("sun-salutation");
    if (!routine.ok()) throw std::runtime_error(routine.status().message());
    const emotion::Take expert = emotion::MakeExpertTake(*routine);
    for (int i = 0; i <= kPatients; ++i) {
      const std::int64_t id = clinic.Register("pat" + std::to_string(i), v1::ROLE_PLAYER);
      for (std::int64_t t : ther) clinic.Assign(t, id);
      patients.push_back(id);
      const std::string token = clinic.Login("pat" + std::to_string(i));
      const v1::Session s = clinic.Start(token);
      if (i == kPatients) {  // the last one stays live, streamed during the run
        live_session = s.id();
        live_token = token;
        break;
      }
      auto stub = v1::Sessions::NewStub(clinic.channel());
      TestAgent agent(*stub, token, s.id());
      if (!agent.ready()) throw std::runtime_error("agent not ready");
      emotion::testing::FollowCoach(agent, expert);
      if (!agent.Finish().ok()) throw std::runtime_error("finish");
      finished.push_back(s.id());
    }
    // The sessions' feedback is made after the agents finish: wait for the reports.
    auto history = v1::History::NewStub(clinic.channel());
    for (std::int64_t id : finished) {
      for (int i = 0; i < 400; ++i) {
        v1::GetSessionRequest req;
        req.set_session_id(id);
        v1::Session s;
        auto ctx = emotion::testing::Ctx(clinic.admin_token());
        if (history->GetSession(ctx.get(), req, &s).ok() &&
            s.state() == v1::SESSION_STATE_FINISHED) {
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(25));
      }
    }
    clinic.StartPortal([&](emotion::web::HttpOptions& h) {
      if (healthz_in_pool) h.on_io_thread.clear();
    });
  }

  WebClient SignedIn(int therapist) const {
    return clinic.SignIn("ther" + std::to_string(therapist));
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
    auto live_stub = v1::Sessions::NewStub(w.clinic.channel());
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
          ok = WebClient(w.clinic.http_port()).Get("/healthz").status == 200;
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

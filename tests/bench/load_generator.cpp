// Load generator for the session server (docs/benchmarks.md, "Server"): N concurrent live
// sessions, each with an agent streaming frames at --rate-hz and a watcher, against a real
// server started in-process on port 0 with a SQLite file in a temporary folder. Every agent and
// watcher has its own connection. Reports frames lost (sent but never seen by the watcher) and
// the frame-to-watcher latency: from the agent's write to the watcher's read of that frame.
//
//   load_generator [--sessions N] [--seconds S] [--rate-hz R]
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "server.h"
#include "temp_dir.h"

namespace {

using namespace emotion;
using Clock = std::chrono::steady_clock;

constexpr const char* kPassword = "load generator password";

struct SessionLoad {
  std::int64_t id = 0;
  std::string token;
  std::vector<Clock::time_point> sent;  // by sequence
  std::vector<double> latency_ms;
  std::uint64_t frames_sent = 0;
  std::uint64_t frames_seen = 0;
  std::uint64_t dropped_reported = 0;
  std::uint64_t acked = 0;
  std::atomic<bool> watching{false};
};

std::shared_ptr<grpc::Channel> Connect(int port) {
  return grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                             grpc::InsecureChannelCredentials());
}

bool Check(const grpc::Status& s, const char* what) {
  if (!s.ok()) std::fprintf(stderr, "load_generator: %s: %s\n", what, s.error_message().c_str());
  return s.ok();
}

v1::PoseFrame Frame(std::uint64_t seq, double t) {
  v1::PoseFrame f;
  f.set_sequence(seq);
  f.set_sensor_time_s(t);
  for (int i = 0; i < 10; ++i) f.add_segments()->set_w(1.0f);
  return f;
}

void Watch(int port, SessionLoad& s, std::atomic<bool>& stop) {
  auto stub = v1::Sessions::NewStub(Connect(port));
  grpc::ClientContext ctx;
  ctx.AddMetadata("authorization", "Bearer " + s.token);
  v1::WatchRequest req;
  req.set_session_id(s.id);
  auto reader = stub->Watch(&ctx, req);
  v1::WatchEvent event;
  std::thread canceller([&] {
    while (!stop) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    ctx.TryCancel();
  });
  while (reader->Read(&event)) {
    const auto now = Clock::now();
    s.watching = true;
    if (event.has_player()) {
      const std::uint64_t seq = event.player().sequence();
      if (seq < s.sent.size()) {
        s.latency_ms.push_back(std::chrono::duration<double, std::milli>(now - s.sent[seq]).count());
      }
      ++s.frames_seen;
    }
    s.dropped_reported = event.frames_dropped();
  }
  (void)reader->Finish();
  canceller.join();
}

void Stream(int port, SessionLoad& s, double seconds, double rate_hz) {
  auto stub = v1::Sessions::NewStub(Connect(port));
  grpc::ClientContext ctx;
  ctx.AddMetadata("authorization", "Bearer " + s.token);
  auto stream = stub->Ingest(&ctx);
  v1::IngestMessage m;
  m.mutable_hello()->set_session_id(s.id);
  stream->Write(m);
  v1::IngestReply reply;
  if (!stream->Read(&reply) || !reply.has_ready()) {
    std::fprintf(stderr, "load_generator: session %lld: no ready\n", static_cast<long long>(s.id));
    return;
  }
  std::thread acks([&] {
    while (stream->Read(&reply)) {
      if (reply.has_ack()) s.acked = reply.ack().durable_sequence();
    }
  });
  const auto frames = static_cast<std::uint64_t>(seconds * rate_hz);
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / rate_hz));
  // Sessions start spread over one period, as real agents would.
  const auto start = Clock::now() + period * (s.id % 97) / 97;
  for (std::uint64_t seq = 1; seq <= frames; ++seq) {
    std::this_thread::sleep_until(start + period * static_cast<long>(seq - 1));
    s.sent[seq] = Clock::now();
    m.Clear();
    *m.mutable_frame() = Frame(seq, static_cast<double>(seq) / rate_hz);
    if (!stream->Write(m)) break;
    s.frames_sent = seq;
  }
  // Wait (bounded) for the last ack, then close.
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (s.acked < s.frames_sent && Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  stream->WritesDone();
  acks.join();
  (void)stream->Finish();
}

double Percentile(std::vector<double>& v, double p) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

}  // namespace

int main(int argc, char** argv) {
  int sessions = 200;
  double seconds = 10;
  double rate_hz = 100;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--sessions") sessions = std::atoi(argv[i + 1]);
    else if (a == "--seconds") seconds = std::atof(argv[i + 1]);
    else if (a == "--rate-hz") rate_hz = std::atof(argv[i + 1]);
    else {
      std::fprintf(stderr, "usage: load_generator [--sessions N] [--seconds S] [--rate-hz R]\n");
      return 2;
    }
  }
  if (sessions < 1 || seconds <= 0 || rate_hz <= 0 || rate_hz > 1000) {
    std::fprintf(stderr, "load_generator: bad arguments\n");
    return 2;
  }
  emotion::testing::TempDir dir;
  server::ServerOptions options;
  options.listen = "127.0.0.1:0";
  options.db_path = dir.file("load.db");
  options.password_limits = server::PasswordLimits::Minimum();
  if (!server::CreateAdmin(options.db_path, "admin", kPassword, options.password_limits).ok()) {
    return 1;
  }
  auto started = server::Server::Start(options);
  if (!started.ok()) {
    std::fprintf(stderr, "load_generator: %s\n", started.status().message().c_str());
    return 1;
  }
  const int port = (*started)->port();
  auto accounts = v1::Accounts::NewStub(Connect(port));
  auto session_stub = v1::Sessions::NewStub(Connect(port));
  auto login = [&](const std::string& name, std::string* token) {
    v1::LoginRequest req;
    req.set_name(name);
    req.set_password(kPassword);
    v1::LoginResponse resp;
    grpc::ClientContext ctx;
    if (!Check(accounts->Login(&ctx, req, &resp), "login")) return false;
    *token = resp.token();
    return true;
  };
  std::string admin;
  if (!login("admin", &admin)) return 1;

  const auto frames = static_cast<std::size_t>(seconds * rate_hz);
  std::vector<std::unique_ptr<SessionLoad>> loads;
  for (int i = 0; i < sessions; ++i) {
    auto s = std::make_unique<SessionLoad>();
    const std::string name = "player" + std::to_string(i);
    v1::RegisterRequest reg;
    reg.set_name(name);
    reg.set_password(kPassword);
    reg.set_role(v1::ROLE_PLAYER);
    v1::Account account;
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", "Bearer " + admin);
    if (!Check(accounts->Register(&ctx, reg, &account), "register")) return 1;
    if (!login(name, &s->token)) return 1;
    v1::StartSessionRequest start;
    start.set_routine_id("sun-salutation");
    start.set_mode(v1::SESSION_MODE_LIVE);
    v1::Session session;
    grpc::ClientContext ctx2;
    ctx2.AddMetadata("authorization", "Bearer " + s->token);
    if (!Check(session_stub->StartSession(&ctx2, start, &session), "start")) return 1;
    s->id = session.id();
    s->sent.resize(frames + 1);
    s->latency_ms.reserve(frames);
    loads.push_back(std::move(s));
  }

  std::atomic<bool> stop{false};
  std::vector<std::thread> watchers, agents;
  for (auto& s : loads) watchers.emplace_back([&, p = s.get()] { Watch(port, *p, stop); });
  for (auto& s : loads) {
    while (!s->watching) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  const auto begin = Clock::now();
  for (auto& s : loads) agents.emplace_back([&, p = s.get()] { Stream(port, *p, seconds, rate_hz); });
  for (auto& t : agents) t.join();
  const double elapsed = std::chrono::duration<double>(Clock::now() - begin).count();
  // Let the watchers read what is still on its way, then stop them.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  stop = true;
  for (auto& t : watchers) t.join();
  (*started)->Shutdown();

  std::vector<double> all;
  std::uint64_t sent = 0, seen = 0, unacked = 0, dropped = 0;
  for (auto& s : loads) {
    all.insert(all.end(), s->latency_ms.begin(), s->latency_ms.end());
    sent += s->frames_sent;
    seen += s->frames_seen;
    dropped += s->dropped_reported;
    unacked += s->frames_sent - std::min(s->frames_sent, s->acked);
  }
  const double p50 = Percentile(all, 0.50);
  const double p99 = Percentile(all, 0.99);
  const double max = all.empty() ? 0 : *std::max_element(all.begin(), all.end());
  std::printf("sessions %d  rate %.0f Hz  %.1f s  frames sent %llu  lost %llu (dropped by server "
              "%llu)  unacked %llu  latency p50 %.2f ms  p99 %.2f ms  max %.2f ms  %s\n",
              sessions, rate_hz, elapsed, static_cast<unsigned long long>(sent),
              static_cast<unsigned long long>(sent - seen), static_cast<unsigned long long>(dropped),
              static_cast<unsigned long long>(unacked), p50, p99, max,
              (sent == seen && unacked == 0 && p99 < 20.0) ? "PASS" : "MISS");
  return 0;
}

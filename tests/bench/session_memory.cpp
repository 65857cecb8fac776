// Resident memory per live session against the session's length (docs/benchmarks.md, "Memory per
// live session"): N live sessions of the sun salutation on the real hub, writer and store (a
// SQLite file in a temporary folder; no gRPC, which costs the same however long a session runs),
// each fed M minutes of frames at R Hz as fast as the writer stores them. The players stand
// still in the first pose and the routine's poses are never skipped (skip_after_s 0), so every
// session stays live to the end, its expert waiting at the second milestone.
//
// Every --every minutes of the sessions' time it waits for the writer to store what it has,
// gives freed memory back to the system (malloc_trim) and prints the process's resident memory,
// less what it was before the first frame, divided by the sessions.
//
//   session_memory [--sessions N] [--minutes M] [--rate-hz R] [--batch-ms B] [--every K]
#include <malloc.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "emotion/routine.h"
#include "server/live/ingest_writer.h"
#include "server/live/routine_cache.h"
#include "server/live/session_hub.h"
#include "server/store/credentials.h"
#include "server/store/store.h"
#include "temp_dir.h"

namespace {

using namespace emotion;
using namespace emotion::server;

constexpr const char* kUsage = R"(usage: session_memory [options]
  --sessions N   live sessions at once (default 100)
  --minutes M    how long each runs, in its own time (default 30)
  --rate-hz R    frames a second of each (default 100)
  --batch-ms B   frames of this long go in one message (default 40)
  --every K      report every K minutes (default 5)
)";

struct Args {
  int sessions = 100;
  double minutes = 30;
  double rate_hz = 100;
  double batch_ms = 40;
  double every = 5;
};

[[noreturn]] void Die(const std::string& why) {
  std::fprintf(stderr, "session_memory: %s\n", why.c_str());
  std::exit(1);
}

Args Parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help") {
      std::fputs(kUsage, stdout);
      std::exit(0);
    }
    if (i + 1 >= argc) Die(flag + " needs a value\n" + kUsage);
    char* end = nullptr;
    const double v = std::strtod(argv[++i], &end);
    if (*end != '\0' || !(v > 0) || v > 1e6) Die(flag + ": not a positive number: " + argv[i]);
    if (flag == "--sessions")
      a.sessions = static_cast<int>(v);
    else if (flag == "--minutes")
      a.minutes = v;
    else if (flag == "--rate-hz")
      a.rate_hz = v;
    else if (flag == "--batch-ms")
      a.batch_ms = v;
    else if (flag == "--every")
      a.every = v;
    else
      Die("unknown option " + flag + "\n" + kUsage);
  }
  return a;
}

// VmRSS of /proc/self/status, in KiB.
long ResidentKiB() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::strtol(line.c_str() + 6, nullptr, 10);
  }
  Die("no VmRSS in /proc/self/status");
}

// The sun salutation whose poses wait for the player for ever.
RoutineRecord Patient(const RoutineRecord& builtin) {
  RoutineRecord r = builtin;
  r.id = "sun-salutation-waits";
  std::string& text = r.source_text;
  const std::string from = "routine sun-salutation\n";
  if (auto at = text.find(from); at != std::string::npos) {
    text.replace(at, from.size(), "routine " + r.id + "\n");
  } else {
    Die("the built-in routine does not start as expected");
  }
  for (std::size_t at = 0; (at = text.find("skip_after_s ", at)) != std::string::npos;) {
    const std::size_t end = text.find_first_of(" \n#", at + 13);
    text.replace(at, end - at, "skip_after_s 0");
    at += 14;
  }
  return r;
}

struct Session {
  std::shared_ptr<AgentChannel> agent;
  std::shared_ptr<SessionHub::Live> live;
};

}  // namespace

int main(int argc, char** argv) {
  const Args args = Parse(argc, argv);
  testing::TempDir dir;
  Store::Options so;
  so.path = dir.file("memory.db");
  so.accounts.password_limits = PasswordLimits::Minimum();
  auto store = Store::Open(so);
  if (!store.ok()) Die(store.status().message());
  auto builtin = (*store)->routines().GetRoutine("sun-salutation");
  if (!builtin.ok()) Die(builtin.status().message());
  if (ApiStatus st = (*store)->routines().AddRoutine(Patient(*builtin), std::nullopt); !st.ok()) {
    Die(st.message());
  }
  RoutineCache routines(**store);
  SessionHub hub(**store, routines, SessionHub::Options{});
  IngestWriter::Options wo;
  wo.path = so.path;
  wo.database.synchronous_full = false;  // the memory does not depend on fsync; the run's time does
  auto writer = IngestWriter::Start(
      wo, [&hub](std::int64_t id, std::uint64_t seq) { hub.OnDurable(id, seq); });
  if (!writer.ok()) Die(writer.status().message());
  hub.Start(writer->get());

  std::vector<Session> sessions(static_cast<std::size_t>(args.sessions));
  for (std::size_t i = 0; i < sessions.size(); ++i) {
    auto player = (*store)->accounts().CreateAccount("player" + std::to_string(i), "password-1",
                                                     Role::kPlayer, "");
    if (!player.ok()) Die(player.status().message());
    auto record = (*store)->sessions().CreateSession({.patient_id = player->id,
                                                      .routine_id = "sun-salutation-waits",
                                                      .mode = SessionMode::kLive,
                                                      .started_by = player->id});
    if (!record.ok()) Die(record.status().message());
    sessions[i].agent = std::make_shared<AgentChannel>();
    auto attached = hub.AttachAgent(record->id, sessions[i].agent);
    if (!attached.ok()) Die(attached.status().message());
    sessions[i].live = attached->live;
  }
  malloc_trim(0);
  const long base_kib = ResidentKiB();
  std::printf(
      "%d live sessions at %.0f Hz in batches of %.0f ms; resident before the first "
      "frame: %.1f MiB\n",
      args.sessions, args.rate_hz, args.batch_ms, base_kib / 1024.0);
  std::printf("%8s %10s %14s %16s %10s\n", "minutes", "frames", "resident MiB", "KiB a session",
              "wall s");

  const Frame still = [] {
    auto sun = BuiltinRoutine("sun-salutation");
    if (!sun.ok()) Die(sun.status().message());
    Frame f = MakeExpertTake(*sun).frames.front();
    f.milestone = 0;
    return f;
  }();
  const auto per_batch =
      std::max<std::size_t>(1, static_cast<std::size_t>(args.rate_hz * args.batch_ms / 1000.0));
  const auto total = static_cast<std::uint64_t>(args.minutes * 60 * args.rate_hz);
  const auto every = static_cast<std::uint64_t>(args.every * 60 * args.rate_hz);
  const auto started = std::chrono::steady_clock::now();
  std::vector<IncomingFrame> batch;
  std::uint64_t next_report = every;
  for (std::uint64_t sent = 0; sent < total;) {
    const std::uint64_t n = std::min<std::uint64_t>(per_batch, total - sent);
    // Never near the writer's bound: a refused frame would need the agent's resend.
    while ((*writer)->unstored() > 200000)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    for (Session& s : sessions) {
      batch.clear();
      for (std::uint64_t k = 0; k < n; ++k) {
        IncomingFrame in{sent + k + 1, still};
        in.frame.time_s = static_cast<double>(sent + k) / args.rate_hz;
        batch.push_back(std::move(in));
      }
      if (ApiStatus st = hub.IngestFrames(s.live, *s.agent, batch); !st.ok()) Die(st.message());
      AgentMessage taken;
      while (s.agent->Next(&taken) == Pull::kItem) {
      }
    }
    sent += n;
    if (sent >= next_report || sent == total) {
      next_report += every;
      if (ApiStatus st = (*writer)->Flush(); !st.ok()) Die(st.message());
      malloc_trim(0);
      const long kib = ResidentKiB();
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      std::printf("%8.1f %10llu %14.1f %16.1f %10.1f\n", sent / args.rate_hz / 60,
                  static_cast<unsigned long long>(sent), kib / 1024.0,
                  static_cast<double>(kib - base_kib) / args.sessions, wall);
      std::fflush(stdout);
    }
  }
  hub.Shutdown();
  (*writer)->Stop();
  return 0;
}

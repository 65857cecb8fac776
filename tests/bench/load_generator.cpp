// Load generator for the session server (docs/benchmarks.md, "Server"): N concurrent live
// sessions, each with an agent streaming frames at --rate-hz and a watcher, against a real
// server started in-process on port 0 with a SQLite file in a temporary folder. Every agent and
// every watcher has its own channel and its own TCP connection, as they would from separate
// machines. The streams use gRPC's callback API, and one pacing thread sends every session's frames
// when they are due, so the generator costs the machine as little as it can: what it measures is
// the server.
//
// Reports frames lost (sent but never seen by the watcher), frames never acked as durable, and the
// frame-to-watcher latency: from the frame's time at the agent (when it was due, so a batch's
// wait is included) to the watcher's read of that player frame. Then the processor time per frame
// of the server, the generator and PostgreSQL (with --db) while the frames streamed, and how much
// of the machine other processes took meanwhile (the run's noise).
//
//   load_generator [--sessions N] [--seconds S] [--rate-hz R] [--commit-ms M]
//                  [--synchronous full|normal] [--batch-ms B] [--watch-hz W] [--db URL]
//                  [--process | --replicas N | --relay | --targets HOST:PORT,...]
// (--batch-ms: the agents send what is due every B ms in one message, as emotion-agent
//  --batch-ms does; 0, the default, one frame a message as it is due)
// (--watch-hz: the watchers ask for at most W events a second and the newest frame, as a display
//  does; 0, the default, every frame. Then "lost" counts sessions whose watcher never saw the
//  last frame, and the latency is that of the frames the watchers were sent)
// (--process: the server is the emotion-server program in a child process, not in this one)
// (--relay: instead of the server, the bare gRPC relay of bare_relay.cpp in a child process: the
//  same streams with no storage and no coach, to show what gRPC itself costs)
// (--commit-ms: the server's group-commit interval, emotion-server --commit-interval-ms)
// (--synchronous: fsync every commit, the server's default, or not, --synchronous-normal)
// (--db postgresql://USER@HOST:PORT/DB: the server on PostgreSQL, not on an SQLite file; the run
//  makes a database of its own in that cluster and drops it at the end; docs/storage.md)
// (--replicas N: N emotion-server child processes on the run's one database, each with
//  --advertise 127.0.0.1:0, so live sessions run under leases (docs/server.md, "Replicas"))
// (--targets HOST:PORT,...: servers already running; the generator starts none, and --db, if
//  given, only names their PostgreSQL cluster, whose processor time it then counts)
// With several servers session i goes to server i % count: its StartSession, then its agent's
// stream, which takes the session's lease there, then (once the agent is ready) its watcher's.
// The server's processor time is then the sum over the server processes.
#include <grpcpp/grpcpp.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>
#include <future>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "emotion/client/replica.h"
#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/mutex_checks.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "server/server.h"
#include "server/storage/database.h"
#include "server_process.h"
#include "temp_dir.h"
#include "test_database.h"

namespace {

using namespace emotion;
using Clock = std::chrono::steady_clock;

constexpr const char* kPassword = "load generator password";

constexpr const char* kUsage = R"(usage: load_generator [options]
  --sessions N            live sessions (default 200)
  --seconds S             how long the agents stream (default 10)
  --rate-hz R             each agent's frames a second (default 100)
  --commit-ms M           the server's group-commit interval (its default: 50)
  --synchronous full|normal   fsync every commit (the server's default) or not
  --batch-ms B            each agent sends what is due every B ms in one message (0: each frame)
  --watch-hz W            each watcher asks for at most W events a second (0: every frame)
  --db URL                PostgreSQL (postgresql://USER@HOST:PORT/DB): the run makes a database
                          of its own in that cluster and drops it after (default: an SQLite file)
  --process               the server is emotion-server in a child process (default: in this one)
  --replicas N            N emotion-server processes on that one database, each with
                          --advertise 127.0.0.1:0 (session leases); session i on replica i % N
  --relay                 instead of the server, bare_relay in a child process
  --targets HOST:PORT,... servers already running; the generator starts none. Their database
                          must hold the administrator "admin" with the password
                          "load generator password" (emotion-server --create-admin admin
                          --db ...); the generator registers player0, player1, ... with that
                          password (logs in to those an earlier run made) and sends session i
                          to target i % count. --db then makes no database: it names the
                          targets' cluster, whose processor time is counted
)";

std::int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

std::shared_ptr<grpc::Channel> Connect(const std::string& address) {
  grpc::ChannelArguments args;
  // A channel of its own per stream, not one shared TCP connection for all.
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
}

bool Check(const grpc::Status& s, const char* what) {
  if (!s.ok()) std::fprintf(stderr, "load_generator: %s: %s\n", what, s.error_message().c_str());
  return s.ok();
}

// One session: what its agent sent when, and what its watcher saw.
struct SessionLoad {
  std::int64_t id = 0;
  double watch_hz = 0;
  std::string token;
  std::unique_ptr<std::atomic<std::int64_t>[]> sent_ns;  // by sequence; 0: not sent
  std::size_t frames = 0;
  std::vector<double> latency_ms;  // the watcher's callbacks only (one read at a time)
  std::atomic<std::uint64_t> frames_sent{0};
  std::atomic<std::uint64_t> frames_seen{0};
  std::atomic<std::uint64_t> dropped_reported{0};
  std::atomic<std::uint64_t> acked{0};
};

// Waits for a callback stream's OnDone.
class Done {
 public:
  void Set(grpc::Status status) {
    std::lock_guard lock(mu_);
    status_ = std::move(status);
    done_ = true;
    cv_.notify_all();
  }
  grpc::Status Wait() {
    std::unique_lock lock(mu_);
    cv_.wait(lock, [&] { return done_; });
    return status_;
  }
  bool Finished() {
    std::lock_guard lock(mu_);
    return done_;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  grpc::Status status_;
};

// Why a stream ended early: its status, and the replica that runs the session when the server
// sent the stream there (emotion-replica), which should not happen: session i's streams go to
// the server that its agent's stream made the owner.
std::string Why(const grpc::ClientContext& ctx, const grpc::Status& status) {
  std::string why = status.ok() ? "ended" : status.error_message();
  const std::string replica = client::ReplicaOf(ctx, status);
  if (!replica.empty()) why += " (the session runs on " + replica + ")";
  return why;
}

class Watcher final : public grpc::ClientReadReactor<v1::WatchEvent> {
 public:
  Watcher(v1::Sessions::Stub& stub, SessionLoad& s) : s_(s) {
    ctx_.AddMetadata("authorization", "Bearer " + s.token);
    request_.set_session_id(s.id);
    request_.set_max_event_rate_hz(static_cast<float>(s.watch_hz));
    stub.async()->Watch(&ctx_, &request_, this);
    StartRead(&event_);
    StartCall();
  }
  void OnReadDone(bool ok) override {
    if (!ok) return;
    const std::int64_t now = NowNs();
    if (!first_.exchange(true)) started_.set_value();
    if (event_.has_player()) {
      const std::uint64_t seq = event_.player().sequence();
      if (seq <= s_.frames) {
        const std::int64_t sent = s_.sent_ns[seq].load(std::memory_order_acquire);
        if (sent != 0) s_.latency_ms.push_back(static_cast<double>(now - sent) / 1e6);
      }
      if (s_.watch_hz > 0) {
        // A display sees the newest frames: count up to the newest seen.
        s_.frames_seen = std::max<std::uint64_t>(s_.frames_seen, seq);
      } else {
        s_.frames_seen.fetch_add(1, std::memory_order_relaxed);
      }
    }
    s_.dropped_reported = event_.frames_dropped();
    StartRead(&event_);
  }
  void OnDone(const grpc::Status& status) override {
    if (!first_.exchange(true)) started_.set_value();
    done_.Set(status);
  }
  void WaitStarted() { started_future_.wait(); }
  // "" while the stream runs; once it ended, why.
  std::string Failure() { return done_.Finished() ? Why(ctx_, done_.Wait()) : ""; }
  void Cancel() { ctx_.TryCancel(); }
  grpc::Status Wait() { return done_.Wait(); }

 private:
  SessionLoad& s_;
  grpc::ClientContext ctx_;
  v1::WatchRequest request_;
  v1::WatchEvent event_;
  std::atomic<bool> first_{false};
  std::promise<void> started_;
  std::future<void> started_future_ = started_.get_future();
  Done done_;
};

class Agent final : public grpc::ClientBidiReactor<v1::IngestMessage, v1::IngestReply> {
 public:
  Agent(v1::Sessions::Stub& stub, SessionLoad& s) : s_(s) {
    ctx_.AddMetadata("authorization", "Bearer " + s.token);
    stub.async()->Ingest(&ctx_, this);
    v1::IngestMessage hello;
    hello.mutable_hello()->set_session_id(s.id);
    Send(std::move(hello));
    StartRead(&reply_);
    StartCall();
  }

  // Queues a message; one write is in flight at a time.
  void Send(v1::IngestMessage message) {
    std::unique_lock lock(mu_);
    if (failed_) return;
    if (writing_) {
      queued_.push_back(std::move(message));
      return;
    }
    writing_ = true;
    current_ = std::move(message);
    lock.unlock();
    StartWrite(&current_);
  }
  // Frame `seq` is due now: it goes at once, or with the next batch (Flush).
  void SendFrame(std::uint64_t seq, double rate_hz, bool batching) {
    v1::PoseFrame* f = batching ? batch_.mutable_frames()->add_frames() : batch_.mutable_frame();
    f->set_sequence(seq);
    f->set_sensor_time_s(static_cast<double>(seq) / rate_hz);
    for (int i = 0; i < 10; ++i) f->add_segments()->set_w(1.0f);
    s_.sent_ns[seq].store(NowNs(), std::memory_order_release);
    pending_ = seq;
    if (!batching) Flush();
  }
  // Sends the frames due since the last message, if any.
  void Flush() {
    if (pending_ == 0) return;
    Send(std::move(batch_));
    batch_.Clear();
    s_.frames_sent = pending_;
    pending_ = 0;
  }
  // Ends the stream once what is queued has gone.
  void Close() {
    std::unique_lock lock(mu_);
    closing_ = true;
    if (writing_ || failed_) return;
    lock.unlock();
    StartWritesDone();
  }
  bool ready() const { return ready_; }
  // "" while the stream runs; once it ended, why.
  std::string Failure() { return done_.Finished() ? Why(ctx_, done_.Wait()) : ""; }

  void OnWriteDone(bool ok) override {
    std::unique_lock lock(mu_);
    if (!ok) {
      failed_ = true;
      writing_ = false;
      return;
    }
    if (queued_.empty()) {
      writing_ = false;
      if (closing_) {
        lock.unlock();
        StartWritesDone();
      }
      return;
    }
    current_ = std::move(queued_.front());
    queued_.pop_front();
    lock.unlock();
    StartWrite(&current_);
  }
  void OnReadDone(bool ok) override {
    if (!ok) return;
    if (reply_.has_ready()) ready_ = true;
    if (reply_.has_ack()) s_.acked = reply_.ack().durable_sequence();
    StartRead(&reply_);
  }
  void OnDone(const grpc::Status& status) override { done_.Set(status); }
  grpc::Status Wait() { return done_.Wait(); }

 private:
  SessionLoad& s_;
  grpc::ClientContext ctx_;
  v1::IngestReply reply_;
  v1::IngestMessage batch_;    // the pacing thread's only
  std::uint64_t pending_ = 0;  // the newest frame in batch_, 0: none
  std::mutex mu_;
  v1::IngestMessage current_;
  std::deque<v1::IngestMessage> queued_;
  bool writing_ = false;
  bool closing_ = false;
  bool failed_ = false;
  std::atomic<bool> ready_{false};
  Done done_;
};

// Processor time (s) so far of a process: /proc/PID/stat's utime and stime, fields 14 and 15 in
// clock ticks, after the command name in parentheses (which may hold spaces).
double ProcessSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  std::getline(in, line);
  const auto close = line.rfind(')');
  if (close == std::string::npos) return 0;
  std::istringstream fields(line.substr(close + 2));
  std::string field;
  double ticks = 0;
  for (int i = 3; i <= 15 && fields >> field; ++i) {
    if (i >= 14) ticks += std::atof(field.c_str());
  }
  return ticks / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// The processor time of every process working in `folder` (PostgreSQL's postmaster and
// backends work in the data directory).
double SecondsOfProcessesIn(const std::string& folder) {
  double total = 0;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/proc", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::error_code link_ec;
    if (std::filesystem::read_symlink(entry.path() / "cwd", link_ec).string() != folder) continue;
    total += ProcessSeconds(static_cast<pid_t>(std::atoi(name.c_str())));
  }
  return total;
}

// The process listening on TCP port `port` of this machine (/proc/net/tcp and tcp6 name the
// listening socket's inode, /proc/PID/fd the process that has it open); 0 when none is found
// or its folder in /proc may not be read.
pid_t ListenerOn(int port) {
  std::vector<std::string> sockets;
  for (const char* table : {"/proc/net/tcp", "/proc/net/tcp6"}) {
    std::ifstream in(table);
    std::string line;
    std::getline(in, line);  // the heading
    while (std::getline(in, line)) {
      // sl local_address rem_address st tx_queue:rx_queue tr:tm->when retrnsmt uid timeout inode
      std::istringstream fields(line);
      std::string slot, local, remote, state, queues, timer, retransmits, uid, timeout, inode;
      if (!(fields >> slot >> local >> remote >> state >> queues >> timer >> retransmits >> uid >>
            timeout >> inode)) {
        continue;
      }
      const auto colon = local.rfind(':');
      if (state != "0A" || colon == std::string::npos) continue;  // 0A: LISTEN
      if (std::strtol(local.c_str() + colon + 1, nullptr, 16) != port) continue;
      sockets.push_back("socket:[" + inode + "]");
    }
  }
  if (sockets.empty()) return 0;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/proc", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::error_code fd_ec;
    for (const auto& fd : std::filesystem::directory_iterator(entry.path() / "fd", fd_ec)) {
      std::error_code link_ec;
      const std::string link = std::filesystem::read_symlink(fd.path(), link_ec).string();
      if (std::find(sockets.begin(), sockets.end(), link) != sockets.end()) {
        return static_cast<pid_t>(std::atoi(name.c_str()));
      }
    }
  }
  return 0;
}

// The port of a --targets HOST:PORT whose host is this machine's loopback, else 0.
int LoopbackPort(const std::string& address) {
  const auto colon = address.rfind(':');
  if (colon == std::string::npos) return 0;
  const std::string host = address.substr(0, colon);
  if (host != "localhost" && host != "[::1]" && host.rfind("127.", 0) != 0) return 0;
  return std::atoi(address.c_str() + colon + 1);
}

// Processor time (s) so far of the whole machine, all cores: /proc/stat's first line, user,
// nice, system, idle, iowait, irq, softirq, steal in clock ticks, less idle and iowait.
double MachineSeconds() {
  std::ifstream in("/proc/stat");
  std::string cpu;
  double user = 0, nice = 0, system = 0, idle = 0, iowait = 0, irq = 0, softirq = 0, steal = 0;
  if (!(in >> cpu >> user >> nice >> system >> idle >> iowait >> irq >> softirq >> steal)) return 0;
  return (user + nice + system + irq + softirq + steal) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// Processor time so far of this process, of the server processes (none: the server is in this
// one), of the PostgreSQL cluster's processes (with --db, when they run on this machine) and of
// the machine.
struct CpuTimes {
  double self_s = 0;
  double server_s = 0;                // the sum over `servers`
  std::vector<double> each_server_s;  // by server
  double database_s = 0;
  double machine_s = 0;
};
CpuTimes Sample(const std::vector<pid_t>& servers, const std::string& database_folder) {
  CpuTimes t;
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  t.self_s = static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
             static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6;
  for (const pid_t pid : servers) {
    t.each_server_s.push_back(ProcessSeconds(pid));
    t.server_s += t.each_server_s.back();
  }
  if (!database_folder.empty()) t.database_s = SecondsOfProcessesIn(database_folder);
  t.machine_s = MachineSeconds();
  return t;
}

// Starts bare_relay and waits (up to 10 s) for the port it listens on; 0 on failure.
pid_t StartRelay(const std::string& dir, int* port) {
  const std::string port_file = dir + "/relay.port";
  const pid_t pid = fork();
  if (pid < 0) return 0;
  if (pid == 0) {
    execl(BARE_RELAY_PATH, "bare_relay", "--port-file", port_file.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < deadline) {
    std::ifstream in(port_file);
    if (in >> *port && *port > 0) return pid;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return 0;
}

double Percentile(std::vector<double>& v, double p) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// Where the PostgreSQL cluster keeps its data, to count its processes' time; empty when it will
// not say (only a superuser may ask).
std::string DataDirectory(storage::Database& admin) {
  auto st = admin.Prepare("SELECT current_setting('data_directory', true)");
  if (!st.ok()) return "";
  auto row = st->Step();
  if (!row.ok() || *row != storage::Statement::StepResult::kRow) return "";
  return st->ColumnText(0);
}

}  // namespace

int main(int argc, char** argv) {
  v1::DisableMutexDeadlockDetection();  // as the agent and the client do
  int sessions = 200;
  double seconds = 10;
  double rate_hz = 100;
  double commit_ms = -1;  // the server's default
  bool synchronous_full = true;
  bool synchronous_given = false;
  bool own_process = false;
  bool relay = false;
  int replicas = 0;  // --replicas: 0, not asked for
  double batch_ms = 0;
  double watch_hz = 0;
  std::string postgres;              // --db: a PostgreSQL cluster
  std::vector<std::string> targets;  // --targets: servers already running
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::printf("%s", kUsage);
      return 0;
    }
    if (std::string(argv[i]) == "--process") {
      own_process = true;
      continue;
    }
    if (std::string(argv[i]) == "--relay") {
      relay = true;
      continue;
    }
    if (i + 1 == argc) {
      std::fprintf(stderr, "load_generator: %s needs a value\n%s", argv[i], kUsage);
      return 2;
    }
    const std::string a = argv[i++];
    if (a == "--sessions")
      sessions = std::atoi(argv[i]);
    else if (a == "--seconds")
      seconds = std::atof(argv[i]);
    else if (a == "--rate-hz")
      rate_hz = std::atof(argv[i]);
    else if (a == "--commit-ms")
      commit_ms = std::atof(argv[i]);
    else if (a == "--batch-ms")
      batch_ms = std::atof(argv[i]);
    else if (a == "--watch-hz")
      watch_hz = std::atof(argv[i]);
    else if (a == "--db")
      postgres = argv[i];
    else if (a == "--replicas")
      replicas = std::atoi(argv[i]);
    else if (a == "--targets") {
      std::istringstream list(argv[i]);
      std::string target;
      while (std::getline(list, target, ',')) {
        const auto colon = target.rfind(':');
        if (colon == std::string::npos || colon == 0 || colon + 1 == target.size() ||
            target.find_first_not_of("0123456789", colon + 1) != std::string::npos) {
          std::fprintf(stderr,
                       "load_generator: --targets takes HOST:PORT,HOST:PORT,..., not '%s'\n%s",
                       target.c_str(), kUsage);
          return 2;
        }
        targets.push_back(target);
      }
      if (targets.empty()) targets.push_back("");  // refused below
    } else if (a == "--synchronous" &&
               (std::string(argv[i]) == "full" || std::string(argv[i]) == "normal")) {
      synchronous_full = std::string(argv[i]) == "full";
      synchronous_given = true;
    } else {
      std::fprintf(stderr, "load_generator: unknown option %s\n%s", a.c_str(), kUsage);
      return 2;
    }
  }
  const bool external = !targets.empty();
  // --relay, --replicas and --targets each exclude the others; --targets, the servers' flags.
  if (sessions < 1 || sessions > 5000 || seconds <= 0 || seconds > 3600 || rate_hz <= 0 ||
      rate_hz > 1000 || (relay && own_process) || batch_ms < 0 || batch_ms > 1000 || watch_hz < 0 ||
      watch_hz > 1000 || replicas < 0 || replicas > 16 || (relay && (replicas > 0 || external)) ||
      (external && (own_process || replicas > 0 || commit_ms >= 0 || synchronous_given)) ||
      (external && std::find(targets.begin(), targets.end(), "") != targets.end())) {
    std::fprintf(stderr, "load_generator: bad arguments\n%s", kUsage);
    return 2;
  }
  emotion::testing::TempDir dir;
  server::ServerOptions options;
  options.listen = "127.0.0.1:0";
  options.db_path = dir.file("load.db");
  // --db: a database of the run's own in that cluster, dropped at the end (with --targets, the
  // targets' cluster, only to count its processes' time).
  std::unique_ptr<emotion::testing::ScratchPostgres> scratch;
  std::string database_folder;  // PostgreSQL's data directory, when it is on this machine
  if (!postgres.empty()) {
    if (storage::EngineOf(postgres) != storage::Engine::kPostgres) {
      std::fprintf(stderr, "load_generator: --db takes a PostgreSQL URL\n");
      return 2;
    }
    auto admin = storage::Database::Open(postgres, {});
    if (!admin.ok()) {
      std::fprintf(stderr, "load_generator: %s\n", admin.status().message().c_str());
      return 1;
    }
    if (!external) {
      auto made = emotion::testing::ScratchPostgres::Make(**admin, postgres,
                                                          "load_" + std::to_string(getpid()));
      if (!made.ok()) {
        std::fprintf(stderr, "load_generator: %s\n", made.status().message().c_str());
        return 1;
      }
      scratch = std::move(*made);
      options.db_path = scratch->target();
    }
    database_folder = DataDirectory(**admin);
  }
  options.accounts.password_limits = server::PasswordLimits::Minimum();
  options.database.synchronous_full = synchronous_full;
  if (commit_ms >= 0) {
    options.commit_interval = std::chrono::microseconds(static_cast<long>(commit_ms * 1000));
  }
  if (!relay && !external &&
      !server::CreateAdmin(options.db_path, "admin", kPassword, options.accounts.password_limits)
           .ok()) {
    return 1;
  }
  // In this process, or emotion-server as a child process (--process), as a clinic runs it, or
  // several of them on one database (--replicas), or servers already running (--targets).
  std::unique_ptr<server::Server> in_process;
  std::vector<std::unique_ptr<emotion::testing::ServerProcess>> children;
  pid_t relay_pid = 0;
  int relay_port = 0;
  if (relay) {
    relay_pid = StartRelay(dir.path().string(), &relay_port);
    if (relay_pid == 0) {
      std::fprintf(stderr, "load_generator: bare_relay did not start\n");
      return 1;
    }
  } else if (own_process || replicas > 0) {
    std::vector<std::string> extra;
    // Replicas take session leases, under the address each binds (port 0: its own port).
    if (replicas > 0) extra = {"--advertise", "127.0.0.1:0"};
    if (commit_ms >= 0) {
      extra.push_back("--commit-interval-ms");
      extra.push_back(std::to_string(static_cast<int>(commit_ms)));
    }
    if (!synchronous_full) extra.push_back("--synchronous-normal");
    if (replicas == 0) {
      children.push_back(std::make_unique<emotion::testing::ServerProcess>(
          options.db_path, dir.path().string(), 0, extra));
    }
    // Each in a folder of its own: its port file is <folder>/port.
    for (int k = 0; k < replicas; ++k) {
      const std::filesystem::path folder = dir.path() / ("replica" + std::to_string(k + 1));
      std::filesystem::create_directory(folder);
      children.push_back(std::make_unique<emotion::testing::ServerProcess>(
          options.db_path, folder.string(), 0, extra));
    }
  } else if (!external) {
    auto started = server::Server::Start(options);
    if (!started.ok()) {
      std::fprintf(stderr, "load_generator: %s\n", started.status().message().c_str());
      return 1;
    }
    in_process = std::move(*started);
  }
  // Where the sessions go (session i to servers[i % count]), and the processes whose processor
  // time is the server's (none: this one's).
  std::vector<std::string> servers = targets;
  std::vector<pid_t> server_pids;
  if (relay) {
    servers = {"127.0.0.1:" + std::to_string(relay_port)};
    server_pids = {relay_pid};
  } else if (in_process) {
    servers = {"127.0.0.1:" + std::to_string(in_process->port())};
  }
  for (const auto& c : children) {
    servers.push_back(c->address());
    server_pids.push_back(c->pid());
  }
  // --targets on this machine: the processes listening on their ports, if all are found.
  bool servers_measured = !external;
  if (external) {
    for (const std::string& t : servers) {
      const int port = LoopbackPort(t);
      const pid_t pid = port > 0 ? ListenerOn(port) : 0;
      if (pid > 0) server_pids.push_back(pid);
    }
    servers_measured = server_pids.size() == servers.size();
    if (!servers_measured) {
      std::fprintf(stderr,
                   "load_generator: not every target is a process on this machine that "
                   "can be seen: the servers' processor time is not counted\n");
      server_pids.clear();
    }
  }
  const std::size_t count = servers.size();
  if (count > 1 || external) {
    std::printf("servers:");
    for (std::size_t k = 0; k < count; ++k) {
      std::printf(" %s", servers[k].c_str());
      if (!server_pids.empty()) std::printf(" (pid %d)", static_cast<int>(server_pids[k]));
    }
    std::printf("; session i on server i %% %zu\n", count);
    std::fflush(stdout);
  }
  const CpuTimes run_begin = Sample(server_pids, "");  // --targets: the servers' time from here
  std::vector<std::unique_ptr<v1::Accounts::Stub>> accounts;
  std::vector<std::unique_ptr<v1::Sessions::Stub>> session_stubs;
  for (const std::string& address : servers) {
    accounts.push_back(v1::Accounts::NewStub(Connect(address)));
    session_stubs.push_back(v1::Sessions::NewStub(Connect(address)));
  }
  // Unary calls work on any server; session i's go to its own, server i % count.
  auto login = [&](std::size_t server, const std::string& name, std::string* token) {
    v1::LoginRequest req;
    req.set_name(name);
    req.set_password(kPassword);
    v1::LoginResponse resp;
    grpc::ClientContext ctx;
    if (!Check(accounts[server]->Login(&ctx, req, &resp), "login")) return false;
    *token = resp.token();
    return true;
  };
  std::string admin;
  if (!login(0, "admin", &admin)) return 1;

  const auto frames = static_cast<std::size_t>(seconds * rate_hz);
  std::vector<std::unique_ptr<SessionLoad>> loads;
  for (int i = 0; i < sessions; ++i) {
    const std::size_t server = static_cast<std::size_t>(i) % count;
    auto s = std::make_unique<SessionLoad>();
    const std::string name = "player" + std::to_string(i);
    v1::RegisterRequest reg;
    reg.set_name(name);
    reg.set_password(kPassword);
    reg.set_role(v1::ROLE_PLAYER);
    v1::Account account;
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", "Bearer " + admin);
    const grpc::Status registered = accounts[server]->Register(&ctx, reg, &account);
    // With --targets an earlier run may have made the account, with the same password.
    if (registered.error_code() != grpc::StatusCode::ALREADY_EXISTS &&
        !Check(registered, "register")) {
      return 1;
    }
    if (!login(server, name, &s->token)) return 1;
    v1::StartSessionRequest start;
    start.set_routine_id("sun-salutation");
    start.set_mode(v1::SESSION_MODE_LIVE);
    v1::Session session;
    grpc::ClientContext ctx2;
    ctx2.AddMetadata("authorization", "Bearer " + s->token);
    if (!Check(session_stubs[server]->StartSession(&ctx2, start, &session), "start")) return 1;
    s->id = session.id();
    s->watch_hz = watch_hz;
    s->frames = frames;
    s->sent_ns = std::make_unique<std::atomic<std::int64_t>[]>(frames + 1);
    s->latency_ms.reserve(frames);
    loads.push_back(std::move(s));
  }

  // Stubs (and so channels) per stream: each its own connection. The agents first: an agent's
  // stream takes its session's lease on the server it reaches; its watcher, started once the
  // agent is ready, goes to the same server and finds the session there.
  std::vector<std::unique_ptr<v1::Sessions::Stub>> stubs;
  std::vector<std::unique_ptr<Agent>> agents;
  for (std::size_t i = 0; i < loads.size(); ++i) {
    stubs.push_back(v1::Sessions::NewStub(Connect(servers[i % count])));
    agents.push_back(std::make_unique<Agent>(*stubs.back(), *loads[i]));
  }
  const auto ready_deadline = Clock::now() + std::chrono::seconds(30);
  for (std::size_t i = 0; i < agents.size(); ++i) {
    auto& a = agents[i];
    while (!a->ready() && a->Failure().empty() && Clock::now() < ready_deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    if (!a->ready()) {
      const std::string why = a->Failure();
      std::fprintf(stderr,
                   "load_generator: the agent stream of session %zu on %s was not made ready%s%s\n",
                   i, servers[i % count].c_str(), why.empty() ? "" : ": ", why.c_str());
      return 1;
    }
  }
  std::vector<std::unique_ptr<Watcher>> watchers;
  for (std::size_t i = 0; i < loads.size(); ++i) {
    stubs.push_back(v1::Sessions::NewStub(Connect(servers[i % count])));
    watchers.push_back(std::make_unique<Watcher>(*stubs.back(), *loads[i]));
  }
  for (auto& w : watchers) w->WaitStarted();
  for (std::size_t i = 0; i < watchers.size(); ++i) {
    const std::string why = watchers[i]->Failure();
    if (!why.empty()) {
      std::fprintf(stderr, "load_generator: the watcher of session %zu on %s: %s\n", i,
                   servers[i % count].c_str(), why.c_str());
      return 1;
    }
  }

  // One pacing thread: session i's frame k is due at begin + offset_i + (k-1) * period, the
  // sessions spread over one period as real agents would be. It wakes every millisecond and
  // sends what is due; batching, each agent sends its batch every batch interval (the agents
  // spread over one interval).
  const auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate_hz));
  const auto batch_period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(batch_ms / 1000.0));
  const bool batching = batch_ms > 0;
  const auto begin = Clock::now();
  const CpuTimes steady_begin = Sample(server_pids, database_folder);
  std::vector<std::uint64_t> next(loads.size(), 1);
  std::vector<Clock::time_point> next_batch(loads.size());
  for (std::size_t i = 0; i < loads.size(); ++i) {
    next_batch[i] = begin + batch_period * static_cast<long>(i) / static_cast<long>(loads.size());
  }
  std::size_t remaining = loads.size();
  while (remaining > 0) {
    const auto now = Clock::now();
    remaining = 0;
    for (std::size_t i = 0; i < loads.size(); ++i) {
      const auto offset = period * static_cast<long>(i) / static_cast<long>(loads.size());
      while (next[i] <= frames && begin + offset + period * static_cast<long>(next[i] - 1) <= now) {
        agents[i]->SendFrame(next[i]++, rate_hz, batching);
      }
      if (batching && (now >= next_batch[i] || next[i] > frames)) {
        agents[i]->Flush();
        while (next_batch[i] <= now) next_batch[i] += batch_period;
      }
      if (next[i] <= frames) ++remaining;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  const double elapsed = std::chrono::duration<double>(Clock::now() - begin).count();
  const CpuTimes steady_end = Sample(server_pids, database_folder);

  // Wait (bounded) for the last acks and the last frames to reach the watchers, then close.
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  for (auto& s : loads) {
    while ((s->acked < s->frames_sent || s->frames_seen < s->frames_sent) &&
           Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  for (auto& a : agents) a->Close();
  for (auto& a : agents) (void)a->Wait();
  for (auto& w : watchers) w->Cancel();
  for (auto& w : watchers) (void)w->Wait();
  const CpuTimes run_end = Sample(server_pids, "");
  if (in_process) in_process->Shutdown();
  for (auto& c : children) c->Kill(SIGTERM);  // all at once: they shut down side by side
  for (auto& c : children) (void)c->Wait();
  if (relay_pid > 0) {
    kill(relay_pid, SIGTERM);
    waitpid(relay_pid, nullptr, 0);
  }

  auto cpu_s = [](int who) {
    rusage u{};
    getrusage(who, &u);
    return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6;
  };
  std::vector<double> all;
  std::uint64_t sent = 0, seen = 0, unacked = 0, dropped = 0;
  for (auto& s : loads) {
    all.insert(all.end(), s->latency_ms.begin(), s->latency_ms.end());
    sent += s->frames_sent;
    seen += s->frames_seen;
    dropped += s->dropped_reported;
    unacked += s->frames_sent - std::min<std::uint64_t>(s->frames_sent, s->acked);
  }
  const double p50 = Percentile(all, 0.50);
  const double p99 = Percentile(all, 0.99);
  const double max = all.empty() ? 0 : *std::max_element(all.begin(), all.end());
  const double p99_target = batching || watch_hz > 0 ? 60.0 : 20.0;
  std::printf(
      "sessions %d  rate %.0f Hz  batch %.0f ms  watch %.0f Hz  %.1f s  frames sent %llu  "
      "lost %llu (dropped by server %llu)  unacked %llu  latency p50 %.2f ms  p99 %.2f ms  "
      "max %.2f ms  %s\n",
      sessions, rate_hz, batch_ms, watch_hz, elapsed, static_cast<unsigned long long>(sent),
      static_cast<unsigned long long>(sent - std::min(sent, seen)),
      static_cast<unsigned long long>(dropped), static_cast<unsigned long long>(unacked), p50, p99,
      max, (sent == seen && unacked == 0 && p99 < p99_target) ? "PASS" : "MISS");
  // With --process or --replicas the server's processor time is its own (setup included: the
  // accounts' log-ins), summed over the processes; with --targets from the first log-in to the
  // streams' end; in this process it is mixed with the generator's.
  const double mine = cpu_s(RUSAGE_SELF);
  if (!server_pids.empty()) {
    const double server = external ? run_end.server_s - run_begin.server_s : cpu_s(RUSAGE_CHILDREN);
    std::printf("processor time: server %.1f s (%.0f us per frame), generator %.1f s\n", server,
                sent ? server / static_cast<double>(sent) * 1e6 : 0.0, mine);
  } else if (!servers_measured) {
    std::printf("processor time: generator %.1f s (the servers' not counted)\n", mine);
  } else {
    std::printf("processor time: server and generator %.1f s\n", mine);
  }
  // While the frames streamed (set-up and log-ins left out): the cost of a frame, and how much of
  // the machine's cores the two took.
  if (sent > 0) {
    const double n = static_cast<double>(sent);
    const double server = steady_end.server_s - steady_begin.server_s;
    const double generator = steady_end.self_s - steady_begin.self_s;
    if (!server_pids.empty()) {
      std::printf("while streaming: %s", relay ? "relay " : "");
      std::printf(
          "server %.0f us per frame (%.2f cores), generator %.0f us per "
          "frame (%.2f cores)\n",
          server / n * 1e6, server / elapsed, generator / n * 1e6, generator / elapsed);
      // Several servers: each one's share (of all the frames), which the line above sums.
      if (server_pids.size() > 1) {
        std::printf("while streaming: each server");
        for (std::size_t k = 0; k < server_pids.size(); ++k) {
          const double each = steady_end.each_server_s[k] - steady_begin.each_server_s[k];
          std::printf("%s %.0f us (%.2f cores)", k == 0 ? "" : ",", each / n * 1e6, each / elapsed);
        }
        std::printf(" per frame\n");
      }
    } else if (!servers_measured) {
      std::printf("while streaming: generator %.0f us per frame (%.2f cores)\n",
                  generator / n * 1e6, generator / elapsed);
    } else {
      std::printf("while streaming: server and generator %.0f us per frame (%.2f cores)\n",
                  generator / n * 1e6, generator / elapsed);
    }
    double database = 0;
    if (!database_folder.empty()) {
      database = steady_end.database_s - steady_begin.database_s;
      std::printf("while streaming: postgresql %.0f us per frame (%.2f cores)\n",
                  database / n * 1e6, database / elapsed);
    }
    // The rest of the machine's busy time: other programs (a compiler, a test run), and kernel
    // work no process is charged with; how noisy the run was.
    const double machine = steady_end.machine_s - steady_begin.machine_s;
    const double others = std::max(0.0, machine - server - generator - database);
    std::printf("while streaming: machine %.2f cores busy, %.2f of them not these processes'\n",
                machine / elapsed, others / elapsed);
  }
  return 0;
}

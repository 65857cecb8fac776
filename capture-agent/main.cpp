// emotion-agent: reads the sensors, calibrates, spools and uploads (docs/capture-agent.md).
// main parses the command line and wires; the work is in the library.
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "capture-agent/agent.h"
#include "capture-agent/commands/devices_command.h"
#include "capture-agent/commands/map_command.h"
#include "capture-agent/source_spec.h"
#include "capture-agent/sources/spec_options.h"
#include "capture-agent/sources/xsens/usb_devices.h"
#include "emotion/client/connection.h"
#include "emotion/client/local_pose.h"
#include "emotion/client/token_file.h"
#include "emotion/mutex.h"
#include "ops/flags.h"

namespace {

using namespace emotion;
using namespace emotion::agent;

constexpr const char* kSynopsis =
    "usage: emotion-agent --source SPEC [options]\n"
    "       emotion-agent map --source SPEC --config MAPFILE [--move-s S]\n"
    "       emotion-agent devices [--watch] | devices --source SPEC [--listen-s S]";
constexpr const char* kSpecNote =
    "SPEC: xsens:/dev/ttyUSB0[?baud=115200]  slimevr[:6969]  sim[:options]  replay:FILE\n"
    "      mtb:LOG.mtb[,map=FILE][,speed=X] (MT Manager's log, played at its own rate)\n"
    "Keys while running (when standard input is a terminal): f full reset, h heading reset,\n"
    "d device heading reset (Xsens), q quit.";

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

int Fail(const std::string& what) {
  std::cerr << "emotion-agent: " << what << "\n";
  return 1;
}

std::string DefaultSpoolPath() {
  std::string base;
  if (const char* s = std::getenv("XDG_STATE_HOME"); s && *s)
    base = s;
  else if (const char* h = std::getenv("HOME"); h && *h)
    base = std::string(h) + "/.local/state";
  else
    base = ".";
  return base + "/emotion/agent-spool.take";
}

std::string Hostname() {
  char name[256] = {};
  if (gethostname(name, sizeof name - 1) != 0) return "agent";
  return name;
}

// emotion-agent devices: argv[0] is "devices".
int Devices(int argc, const char* const* argv) {
  bool watch = false;
  std::string source;
  double listen_s = 5;
  ops::Flags flags("emotion-agent devices", kSynopsis);
  flags.Switch("--watch", &watch, "list the Xsens USB devices, then each one that comes or goes")
      .Text("--source", &source, "SPEC", "list what the source's devices report instead")
      .Number("--listen-s", &listen_s, 0.5, 60, "S", "how long to listen to --source (default 5 s)")
      .Note(kSpecNote);
  if (const int exit_code = flags.Finish(flags.Parse(argc, argv)); exit_code >= 0) return exit_code;
  if (watch && !source.empty())
    return flags.Refuse(
        Status::InvalidArgument("--watch lists USB hardware; it does not go with --source"));
  if (!source.empty()) {
    Status s = ListSourceDevices(
        source, std::chrono::milliseconds(static_cast<long>(listen_s * 1000)), std::cout);
    return s.ok() ? 0 : Fail(s.message());
  }
  Result<std::vector<UsbDevice>> devices = ListXsensDevices();
  if (!devices.ok()) return Fail(devices.status().message());
  auto print = [](const UsbDevice& d, const char* prefix) {
    std::printf("%s%04x:%04x  bus %d address %d  port %s  %s  %s\n", prefix, d.vendor, d.product,
                d.bus, d.address, d.port_path.c_str(), d.model.c_str(),
                d.tty.empty() ? "(no serial port)" : d.tty.c_str());
    std::fflush(stdout);
  };
  if (devices->empty()) std::printf("no Xsens USB devices found\n");
  for (const UsbDevice& d : *devices) print(d, "");
  if (!watch) return 0;
  std::printf("watching for Xsens devices (Ctrl-C to stop)\n");
  std::fflush(stdout);
  Status s = WatchXsensDevices(
      [&](const UsbDevice& d, bool arrived) { print(d, arrived ? "+ " : "- "); }, g_stop);
  return s.ok() ? 0 : Fail(s.message());
}

// Raw single-key input while the agent runs; restored on exit.
class KeyboardMode {
 public:
  KeyboardMode() {
    if (!isatty(STDIN_FILENO) || tcgetattr(STDIN_FILENO, &saved_) != 0) return;
    termios raw = saved_;
    raw.c_lflag &= static_cast<tcflag_t>(~(ICANON | ECHO));
    raw.c_cc[VMIN] = 0;
    raw.c_cc[VTIME] = 0;
    active_ = tcsetattr(STDIN_FILENO, TCSANOW, &raw) == 0;
  }
  ~KeyboardMode() {
    if (active_) tcsetattr(STDIN_FILENO, TCSANOW, &saved_);
  }
  bool active() const { return active_; }

 private:
  termios saved_{};
  bool active_ = false;
};

// The command line of a run (and of map).
struct RunOptions {
  std::string server, source_spec, config, token_file, spool_path, ca_file, segments = "all";
  std::string local_listen = client::kDefaultLocalPoseAddress;
  bool local_listen_given = false;
  double speed = 1.0, countdown_s = 3.0, move_s = 3.0;
  double batch_ms = static_cast<double>(kDefaultBatchInterval.count());
  SegmentSet worn = SegmentSet::All();  // from `segments`, by SanitizeOptions
};

void DeclareFlags(ops::Flags& flags, RunOptions& o) {
  flags.Text("--source", &o.source_spec, "SPEC", "the sensors (below); required")
      .Text("--server", &o.server, "HOST:PORT",
            "the session server (default: the log-in file's, else 127.0.0.1:50051)")
      .Text("--ca", &o.ca_file, "FILE", "the server's CA certificate (PEM): talk to it over TLS")
      .Text("--token-file", &o.token_file, "FILE",
            "the log-in (default ~/.config/emotion/token, which emotionctl login writes)")
      .Text("--config", &o.config, "MAPFILE", "which sensor is on which segment (map writes it)")
      .Text("--spool", &o.spool_path, "FILE",
            "where frames wait until the server has them (default "
            "~/.local/state/emotion/agent-spool.take)")
      .Number("--speed", &o.speed, 0.1, 100, "X", "replay and simulation speed (default 1)")
      .Number("--countdown", &o.countdown_s, 0, 30, "S",
              "seconds before a full reset is taken (default 3)")
      .Number("--move-s", &o.move_s, 0.5, 30, "S", "map: how long each sensor is moved")
      .Number("--batch-ms", &o.batch_ms, 0, 1000, "MS",
              "frames sent together every MS (default 40; 0: each frame alone)")
      .Value(
          "--local-listen",
          [&o](const std::string& v) {
            o.local_listen = v;
            o.local_listen_given = true;
            return Status::Ok();
          },
          "HOST:PORT|off", "the local pose stream for the client beside the agent")
      .Text("--segments", &o.segments, "LIST",
            "the segments worn, comma-separated (pelvis,thigh_l,shank_l,...; default all), the "
            "pelvis among them")
      .Note(kSpecNote);
}

// What no single flag checks: a source, and the segments worn.
Status SanitizeOptions(RunOptions& o) {
  if (o.source_spec.empty()) return Status::InvalidArgument("--source is required");
  std::string bad_segment;
  const std::optional<SegmentSet> worn = ParseSegmentSet(o.segments, &bad_segment);
  if (!worn)
    return Status::InvalidArgument("--segments: '" + bad_segment +
                                   "' is not a segment, or comes twice");
  if (!worn->Has(Segment::kPelvis)) {
    return Status::InvalidArgument(
        "--segments must include the pelvis: every other segment is measured from it");
  }
  o.worn = *worn;
  return Status::Ok();
}

// Notices on their own lines, the status line redrawn in place on a terminal.
void PrintTo(AgentOptions& options, Mutex& print_mu, bool tty) {
  options.notice = [&print_mu, tty](const std::string& text) {
    MutexLock lock(print_mu);
    std::fprintf(stderr, tty ? "\r\033[K%s\n" : "%s\n", text.c_str());
  };
  if (tty) {
    options.status_line = [&print_mu](const std::string& line) {
      MutexLock lock(print_mu);
      std::fprintf(stderr, "\r\033[K%s", line.c_str());
    };
  }
}

// The log-in: the token file gives server and token; --server overrides the address. With one,
// the upload and the local pose stream; without, recording only, and a notice that says why.
Status AddLogIn(const RunOptions& f, AgentOptions& options) {
  client::ConnectOptions connect;
  connect.server = f.server;
  connect.token_file = f.token_file;
  connect.ca_file = f.ca_file;
  Result<client::Connection> login = client::Connect(connect);
  std::string login_problem;
  if (!login.ok() && f.token_file.empty()) {
    // The default log-in file does not read: record anyway, and say why nothing is uploaded.
    login_problem = login.status().message();
    connect.read_token = false;
    login = client::Connect(connect);
  }
  if (!login.ok()) return login.status();
  const bool local = f.local_listen != "off";
  if (login->token.empty()) {
    const std::string why = !login_problem.empty() ? login_problem
                            : login->token_file.empty()
                                ? std::string("no log-in (no HOME to find it in)")
                                : "no log-in in " + login->token_file + " (emotionctl login)";
    options.notice(
        why + "; recording only, nothing is uploaded" +
        (f.local_listen_given && local ? "; no local pose stream without a log-in" : ""));
    return Status::Ok();
  }
  UploaderOptions up;
  up.server = login->server;
  up.token = login->token;
  up.token_file = login->token_file;  // a refused log-in waits for the next `emotionctl login`
  up.agent_id = Hostname();
  up.batch_interval = std::chrono::milliseconds(static_cast<int>(f.batch_ms));
  up.ca_pem = login->ca_pem;
  options.upload = up;
  options.player = "";
  if (local) {
    // The client beside the agent reads the same log-in file: the token in it now (after an
    // `emotionctl login` too; after a logout, none).
    LocalPoseOptions pose;
    pose.listen = f.local_listen;
    pose.token = [path = login->token_file]() -> std::optional<std::string> {
      Result<client::Login> now = client::ReadTokenFile(path);
      if (!now.ok()) return std::nullopt;
      return now->token;
    };
    options.local_pose = std::move(pose);
    options.local_pose_optional = !f.local_listen_given;
  }
  return Status::Ok();
}

// The keys while running, until q or a signal.
void ReadKeys(Agent& agent, double countdown_s) {
  KeyboardMode keys;
  while (!g_stop) {
    pollfd p{STDIN_FILENO, POLLIN, 0};
    const int r = keys.active() ? poll(&p, 1, 200) : (usleep(200000), 0);
    if (r <= 0 || !(p.revents & POLLIN)) continue;
    char c = 0;
    if (read(STDIN_FILENO, &c, 1) != 1) continue;
    if (c == 'f')
      agent.Calibrate({false, countdown_s});
    else if (c == 'h')
      agent.Calibrate({true, countdown_s});
    else if (c == 'd') {
      Status s = agent.ResetDeviceHeading();
      std::fprintf(stderr, "\r\033[K%s\n",
                   s.ok() ? "device heading reset sent" : s.message().c_str());
    } else if (c == 'q') {
      return;
    }
  }
}

// Records (and uploads) with the source until q or a signal.
int Run(const RunOptions& f, std::unique_ptr<Source> source) {
  SensorMap map;
  if (!f.config.empty()) {
    Result<SensorMap> loaded = SensorMap::Load(f.config);
    if (!loaded.ok()) return Fail(loaded.status().message());
    map = std::move(*loaded);
  }
  Mutex print_mu;
  const bool tty = isatty(STDERR_FILENO);
  AgentOptions options;
  options.spool_path = f.spool_path.empty() ? DefaultSpoolPath() : f.spool_path;
  options.worn = f.worn;
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(options.spool_path).parent_path(), ec);
  PrintTo(options, print_mu, tty);
  if (Status s = AddLogIn(f, options); !s.ok()) return Fail(s.message());
  const bool uploading = options.upload.has_value();
  Result<std::unique_ptr<Agent>> agent =
      Agent::Create(std::move(options), std::move(source), std::move(map));
  if (!agent.ok()) return Fail(agent.status().message());
  if (Status s = (*agent)->Start(); !s.ok()) return Fail(s.message());
  ReadKeys(**agent, f.countdown_s);
  // Give the upload a moment to finish; what it does not send stays in the spool for next time.
  if (!(*agent)->Drain(std::chrono::seconds(5)) && uploading) {
    std::fprintf(stderr,
                 "\r\033[K%llu frames not yet uploaded stay in the spool for the next run\n",
                 static_cast<unsigned long long>((*agent)->spool().unacknowledged()));
  }
  (*agent)->Stop();
  if (tty) std::fprintf(stderr, "\n");
  std::fprintf(stderr, "emotion-agent: stopped; %llu frames recorded this run, spool %s\n",
               static_cast<unsigned long long>((*agent)->frames_recorded()),
               (*agent)->spool().path().c_str());
  return 0;
}

int Main(int argc, char** argv) {
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGPIPE, SIG_IGN);
  const std::string command = argc > 1 ? argv[1] : "";
  if (command == "devices") return Devices(argc - 1, argv + 1);
  const bool map_mode = command == "map";
  RunOptions options;
  ops::Flags flags(map_mode ? "emotion-agent map" : "emotion-agent", kSynopsis);
  DeclareFlags(flags, options);
  // map's flags follow the word map, which then stands where the program's name was.
  const int shift = map_mode ? 1 : 0;
  if (const int exit_code = flags.Finish(flags.Parse(argc - shift, argv + shift)); exit_code >= 0)
    return exit_code;
  if (Status s = SanitizeOptions(options); !s.ok()) return flags.Refuse(s);
  if (map_mode && options.config.empty())
    return flags.Refuse(Status::InvalidArgument("map needs --config FILE to write"));
  Result<std::unique_ptr<Source>> source = MakeSource(options.source_spec, options.speed);
  if (!source.ok()) return Fail(source.status().message());
  if (map_mode) {
    Status s = RunMapDialogue(**source, options.config, options.move_s, std::cin, std::cout);
    return s.ok() ? 0 : Fail(s.message());
  }
  return Run(options, std::move(*source));
}

}  // namespace

int main(int argc, char** argv) {
  // Nothing the agent throws is meant to end it this way; if something does, it says so.
  try {
    return Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "emotion-agent: stopped by an unexpected error: %s\n", e.what());
  } catch (...) {
    std::fputs("emotion-agent: stopped by an unexpected error\n", stderr);
  }
  return 1;
}

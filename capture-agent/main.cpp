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

namespace {

using namespace emotion;
using namespace emotion::agent;

constexpr const char* kUsage =
    "usage: emotion-agent --source SPEC [--server HOST:PORT] [--ca FILE] [--config MAPFILE]\n"
    "                     [--token-file F] [--spool FILE] [--speed X] [--countdown S]\n"
    "                     [--batch-ms MS] [--local-listen HOST:PORT|off] [--segments LIST]\n"
    "       emotion-agent devices [--watch] | devices --source SPEC [--listen-s S]\n"
    "       emotion-agent map --source SPEC --config MAPFILE [--move-s S]\n"
    "SPEC: xsens:/dev/ttyUSB0[?baud=115200]  slimevr[:6969]  sim[:options]  replay:FILE\n"
    "LIST: the segments worn, comma-separated (pelvis,thigh_l,shank_l,...; default all), the "
    "pelvis among them\n"
    "Keys while running (when standard input is a terminal): f full reset, h heading reset,\n"
    "d device heading reset (Xsens), q quit.\n";

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

int Usage(const std::string& what) {
  std::cerr << "emotion-agent: " << what << "\n" << kUsage;
  return 2;
}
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

int Devices(const std::vector<std::string>& args) {
  bool watch = false;
  std::string source;
  double listen_s = 5;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--watch") {
      watch = true;
    } else if (args[i] == "--source" && i + 1 < args.size()) {
      source = args[++i];
    } else if (args[i] == "--listen-s" && i + 1 < args.size()) {
      Result<double> s = ParseDoubleOption("--listen-s", args[++i]);
      if (!s.ok() || *s < 0.5 || *s > 60) return Usage("--listen-s needs seconds from 0.5 to 60");
      listen_s = *s;
    } else {
      return Usage("devices: unknown argument '" + args[i] + "'");
    }
  }
  if (!source.empty()) {
    if (watch) return Usage("devices: --watch lists USB hardware; it does not go with --source");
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
struct Flags {
  std::string server, source_spec, config, token_file, spool_path, ca_file, segments = "all";
  std::string local_listen = client::kDefaultLocalPoseAddress;
  bool local_listen_given = false;
  double speed = 1.0, countdown_s = 3.0, move_s = 3.0;
  double batch_ms = static_cast<double>(kDefaultBatchInterval.count());
  SegmentSet worn = SegmentSet::All();
};

// The flags in `args`; what was wrong otherwise, for Usage.
Result<Flags> ParseFlags(const std::vector<std::string>& args) {
  Flags f;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& out) {
      if (i + 1 >= args.size()) return false;
      out = args[++i];
      return true;
    };
    auto number = [&](double& out, double lo, double hi) {
      std::string v;
      if (!value(v)) return false;
      Result<double> d = ParseDoubleOption(a, v);
      if (!d.ok() || *d < lo || *d > hi) return false;
      out = *d;
      return true;
    };
    bool ok = true;
    if (a == "--server")
      ok = value(f.server);
    else if (a == "--source")
      ok = value(f.source_spec);
    else if (a == "--config")
      ok = value(f.config);
    else if (a == "--token-file")
      ok = value(f.token_file);
    else if (a == "--ca")
      ok = value(f.ca_file);
    else if (a == "--spool")
      ok = value(f.spool_path);
    else if (a == "--speed")
      ok = number(f.speed, 0.1, 100);
    else if (a == "--countdown")
      ok = number(f.countdown_s, 0, 30);
    else if (a == "--move-s")
      ok = number(f.move_s, 0.5, 30);
    else if (a == "--batch-ms")
      ok = number(f.batch_ms, 0, 1000);
    else if (a == "--local-listen")
      ok = f.local_listen_given = value(f.local_listen);
    else if (a == "--segments")
      ok = value(f.segments);
    else
      return Status::InvalidArgument("unknown argument '" + a + "'");
    if (!ok) return Status::InvalidArgument(a + " needs a valid value");
  }
  if (f.source_spec.empty()) return Status::InvalidArgument("--source is required");
  std::string bad_segment;
  const std::optional<SegmentSet> worn = ParseSegmentSet(f.segments, &bad_segment);
  if (!worn)
    return Status::InvalidArgument("--segments: '" + bad_segment +
                                   "' is not a segment, or comes twice");
  if (!worn->Has(Segment::kPelvis)) {
    return Status::InvalidArgument(
        "--segments must include the pelvis: every other segment is measured from it");
  }
  f.worn = *worn;
  return f;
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
Status AddLogIn(const Flags& f, AgentOptions& options) {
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
int Run(const Flags& f, std::unique_ptr<Source> source) {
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

}  // namespace

int main(int argc, char** argv) {
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGPIPE, SIG_IGN);
  std::vector<std::string> args(argv + 1, argv + argc);
  if (!args.empty() && (args[0] == "--help" || args[0] == "-h")) {
    std::cout << kUsage;
    return 0;
  }
  if (!args.empty() && args[0] == "devices") return Devices({args.begin() + 1, args.end()});
  const bool map_mode = !args.empty() && args[0] == "map";
  if (map_mode) args.erase(args.begin());
  Result<Flags> flags = ParseFlags(args);
  if (!flags.ok()) return Usage(flags.status().message());
  Result<std::unique_ptr<Source>> source = MakeSource(flags->source_spec, flags->speed);
  if (!source.ok()) return Fail(source.status().message());
  if (map_mode) {
    if (flags->config.empty()) return Usage("map needs --config FILE to write");
    Status s = RunMapDialogue(**source, flags->config, flags->move_s, std::cin, std::cout);
    return s.ok() ? 0 : Fail(s.message());
  }
  return Run(*flags, std::move(*source));
}

#include "app/options.h"

#include <charconv>
#include <functional>
#include <limits>

namespace emotion::render {
namespace {

// A value that is one of a set of names: `parse` maps a name to its value or nullopt.
template <typename Parse, typename Into>
std::function<Status(const std::string&)> OneOf(const std::string& flag, Parse parse, Into* into,
                                                const std::string& expected) {
  return [flag, parse, into, expected](const std::string& v) {
    auto parsed = parse(v);
    if (!parsed) return Status::InvalidArgument(flag + ": '" + v + "' is not one of " + expected);
    *into = *parsed;
    return Status::Ok();
  };
}

// --size WIDTHxHEIGHT, each from 64 to 4096.
Status ReadSize(const std::string& v, ClientOptions& o) {
  int w = 0, h = 0;
  const char* end = v.data() + v.size();
  const auto [x, ew] = std::from_chars(v.data(), end, w);
  bool read = ew == std::errc() && x != end && *x == 'x';
  if (read) {
    const auto [last, eh] = std::from_chars(x + 1, end, h);
    read = eh == std::errc() && last == end;
  }
  if (!read) return Status::InvalidArgument("--size: '" + v + "' is not WIDTHxHEIGHT");
  if (w < 64 || h < 64 || w > 4096 || h > 4096)
    return Status::InvalidArgument("--size: " + v + " is outside 64x64 to 4096x4096");
  o.width = w;
  o.height = h;
  return Status::Ok();
}

}  // namespace

void DeclareFlags(ops::Flags& flags, ClientOptions& o) {
  constexpr std::int64_t kMaxId = std::numeric_limits<std::int64_t>::max();
  flags
      .Text("--server", &o.remote.server, "HOST:PORT",
            "the session server (default: the log-in file's)")
      .Integer("--session", &o.remote.session, 1, kMaxId, "ID", "watch this live session")
      .Text("--token-file", &o.remote.token_file, "FILE",
            "the log-in (default $XDG_CONFIG_HOME/emotion/token)")
      .Text("--ca", &o.remote.ca_file, "FILE",
            "the server's CA certificate (PEM): talk to it over TLS")
      .Text("--agent", &o.remote.agent, "HOST:PORT|off",
            "the capture agent on this PC whose avatar is shown while it streams the session "
            "(default 127.0.0.1:50052)")
      .Text("--take", &o.take, "FILE", "a player's take, offline")
      .Text("--expert", &o.expert, "FILE", "the expert's take (default: the routine's)")
      .Text("--routine", &o.routine, "ID", "the routine when no take names one (sun-salutation)")
      .Switch("--history", &o.remote.history,
              "the logged-in player's sessions (needs --server or the token file)")
      .Text("--record", &o.record, "ROUTINE",
            "record yourself as the routine's expert (a therapist: Record expert and Stop in the "
            "calibration panel)")
      .Switch("--today", &o.today,
              "open on the logged-in patient's programme: what is due, the week, a Start button "
              "per routine, the rating after the session")
      .Value("--mode",
             OneOf("--mode", ModeFromName, &o.mode, "calibrate, expert, live, playback, results"),
             "MODE", "calibrate, expert, live, playback or results")
      .Value("--camera",
             OneOf("--camera", CameraPresetFromName, &o.camera, "front, side, three-quarter"),
             "VIEW", "front, side or three-quarter")
      .Value("--guide", OneOf("--guide", GuideLayoutFromName, &o.guide, "beside, overlay, off"),
             "LAYOUT", "the expert guide: beside, overlay or off")
      .Switch("--mute", &o.mute, "no spoken prompts")
      .Switch("--headless", &o.headless, "draw off screen, with --screenshot")
      .Text("--screenshot", &o.screenshot, "OUT.png",
            "headless: the picture; with --bench: its last frame, as the window drew it")
      .Number("--at", &o.at_s, 0, 24 * 3600, "SECONDS", "headless: the session time to show")
      .Value(
          "--size", [&o](const std::string& v) { return ReadSize(v, o); }, "WxH",
          "the picture's or hidden window's size (default 1280x720)")
      .Text("--wav", &o.wav, "OUT.wav", "headless: where the spoken prompts go")
      .Switch("--bench", &o.bench, "print frame times (a hidden window, --size)")
      .Integer("--frames", &o.bench_frames, 1, 100000, "N", "bench: how many (default 300)")
      .Number("--orbit", &o.orbit_deg, 0, 45, "DEG", "bench: turn the camera DEG degrees a frame")
      .Switch("--sweep", &o.sweep_mouse, "bench: move the pointer across the panels every frame")
      .Integer("--samples", &o.samples, 0, 16, "N",
               "multisampling (default: 4 for --screenshot, else 0)");
}

Status SanitizeOptions(ClientOptions& o) {
  if (o.samples < 0) o.samples = o.screenshot.empty() || o.bench ? 0 : 4;
  if (o.headless && o.screenshot.empty() && !o.bench) {
    return Status::InvalidArgument("--headless needs --screenshot OUT.png (or --bench)");
  }
  if (!o.screenshot.empty() && !o.headless && !o.bench) {
    return Status::InvalidArgument("--screenshot needs --headless (or --bench: its last frame)");
  }
  if (!o.wav.empty() && !o.headless) return Status::InvalidArgument("--wav needs --headless");
  if (o.orbit_deg > 0 && !o.bench) return Status::InvalidArgument("--orbit needs --bench");
  if (o.sweep_mouse && !o.bench) return Status::InvalidArgument("--sweep needs --bench");
  if (!o.expert.empty() && o.take.empty() && o.mode != Mode::kExpert) {
    // An expert take alone is still worth showing: as expert playback.
    o.mode = Mode::kExpert;
  }
  if (o.remote.session != 0 && !o.take.empty())
    return Status::InvalidArgument("--session and --take exclude each other");
  if (!o.record.empty() && (o.remote.session != 0 || o.remote.history || !o.take.empty())) {
    return Status::InvalidArgument(
        "--record starts a session of its own: not with --session, --history or --take");
  }
  if (o.today && (o.remote.session != 0 || o.remote.history || !o.take.empty() ||
                  !o.record.empty() || o.bench)) {
    return Status::InvalidArgument(
        "--today starts its own sessions: not with --session, --history, --take, --record or "
        "--bench");
  }
  return Status::Ok();
}

}  // namespace emotion::render

#include "app/options.h"

#include <charconv>
#include <cmath>
#include <limits>

namespace emotion::render {
namespace {

Result<double> ParseDouble(const std::string& option, const std::string& text) {
  double v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(v)) {
    return Status::InvalidArgument(option + ": '" + text + "' is not a number");
  }
  return v;
}

Result<std::int64_t> ParseInt(const std::string& option, const std::string& text) {
  std::int64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size()) {
    return Status::InvalidArgument(option + ": '" + text + "' is not a whole number");
  }
  return v;
}

}  // namespace

const char* ClientUsage() {
  return "usage: emotion-client [source] [view] [headless]\n"
         "sources:\n"
         "  --server HOST:PORT --session ID   watch a live session (token: --token-file,\n"
         "                                    default $XDG_CONFIG_HOME/emotion/token;\n"
         "                                    --ca FILE for TLS; the avatar comes from the\n"
         "                                    agent on this PC, --agent HOST:PORT or off,\n"
         "                                    default 127.0.0.1:50052, while it streams the\n"
         "                                    session)\n"
         "  --take FILE [--expert FILE]       a player's take offline (expert: the routine's)\n"
         "  --routine ID                      routine when no take names one (sun-salutation)\n"
         "  --history                         the logged-in player's sessions (needs --server\n"
         "                                    or the token file)\n"
         "  --record ROUTINE                  record yourself as the routine's expert (a "
         "therapist:\n"
         "                                    Record expert and Stop in the calibration panel)\n"
         "view:\n"
         "  --mode calibrate|expert|live|playback|results\n"
         "  --camera front|side|three-quarter --guide beside|overlay|off\n"
         "  --mute                            no spoken prompts\n"
         "headless:\n"
         "  --headless --screenshot OUT.png [--at SECONDS] [--size 1280x720] [--wav OUT.wav]\n"
         "  --bench [--frames N] [--orbit DEG] [--sweep]\n"
         "                                    print frame times (hidden window, --size);\n"
         "                                    --orbit turns the camera DEG degrees a frame,\n"
         "                                    --sweep moves the pointer across the panels,\n"
         "                                    --screenshot OUT.png [--at SECONDS] keeps a last\n"
         "                                    frame, as the window drew it\n"
         "  --samples N                       multisampling (default: 4 for --screenshot, else "
         "0)\n";
}

Result<ClientOptions> ParseClientOptions(const std::vector<std::string>& args) {
  ClientOptions o;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    // The option's value, which must follow it.
    auto value = [&]() -> Result<std::string> {
      if (i + 1 >= args.size()) return Status::InvalidArgument(a + " needs a value");
      return args[++i];
    };
    auto integer = [&](std::int64_t lo, std::int64_t hi) -> Result<std::int64_t> {
      Result<std::string> v = value();
      if (!v.ok()) return v.status();
      Result<std::int64_t> n = ParseInt(a, *v);
      if (n.ok() && (*n < lo || *n > hi)) {
        return Status::InvalidArgument(a + ": " + *v + " is not within " + std::to_string(lo) +
                                       ".." + std::to_string(hi));
      }
      return n;
    };
    // One of a set of names: `parse` maps a name to its value or nullopt.
    auto named = [&](auto parse,
                     const char* expected) -> Result<typename decltype(parse(""))::value_type> {
      Result<std::string> v = value();
      if (!v.ok()) return v.status();
      auto parsed = parse(*v);
      if (!parsed) return Status::InvalidArgument(a + ": '" + *v + "' is not one of " + expected);
      return *parsed;
    };
    Status s;
    auto store = [&](auto result, auto& into) {
      if (result.ok()) {
        into = *result;
      } else {
        s = result.status();
      }
    };
    if (a == "--help" || a == "-h") {
      o.help = true;
    } else if (a == "--server") {
      store(value(), o.server);
    } else if (a == "--session") {
      store(integer(1, std::numeric_limits<std::int64_t>::max()), o.session);
    } else if (a == "--token-file") {
      store(value(), o.token_file);
    } else if (a == "--ca") {
      store(value(), o.ca_file);
    } else if (a == "--agent") {
      store(value(), o.agent);
    } else if (a == "--take") {
      store(value(), o.take);
    } else if (a == "--expert") {
      store(value(), o.expert);
    } else if (a == "--routine") {
      store(value(), o.routine);
    } else if (a == "--history") {
      o.history = true;
    } else if (a == "--record") {
      store(value(), o.record);
    } else if (a == "--mode") {
      store(named(ModeFromName, "calibrate, expert, live, playback, results"), o.mode);
    } else if (a == "--camera") {
      store(named(CameraPresetFromName, "front, side, three-quarter"), o.camera);
    } else if (a == "--guide") {
      store(named(GuideLayoutFromName, "beside, overlay, off"), o.guide);
    } else if (a == "--headless") {
      o.headless = true;
    } else if (a == "--screenshot") {
      store(value(), o.screenshot);
    } else if (a == "--at") {
      Result<std::string> v = value();
      Result<double> t = v.ok() ? ParseDouble(a, *v) : Result<double>(v.status());
      if (t.ok() && (*t < 0 || *t > 24 * 3600))
        t = Status::InvalidArgument("--at: " + *v + " is not within 0..86400 seconds");
      store(t, o.at_s);
    } else if (a == "--size") {
      Result<std::string> v = value();
      if (!v.ok()) return v.status();
      const auto x = v->find('x');
      if (x == std::string::npos)
        return Status::InvalidArgument("--size: '" + *v + "' is not WIDTHxHEIGHT");
      Result<std::int64_t> w = ParseInt(a, v->substr(0, x));
      Result<std::int64_t> h = ParseInt(a, v->substr(x + 1));
      if (!w.ok()) return w.status();
      if (!h.ok()) return h.status();
      if (*w < 64 || *h < 64 || *w > 4096 || *h > 4096) {
        return Status::InvalidArgument("--size: " + *v + " is outside 64x64..4096x4096");
      }
      o.width = static_cast<int>(*w);
      o.height = static_cast<int>(*h);
    } else if (a == "--bench") {
      o.bench = true;
    } else if (a == "--frames") {
      store(integer(1, 100000), o.bench_frames);
    } else if (a == "--orbit") {
      Result<std::string> v = value();
      Result<double> d = v.ok() ? ParseDouble(a, *v) : Result<double>(v.status());
      if (d.ok() && (*d < 0 || *d > 45))
        d = Status::InvalidArgument("--orbit: " + *v + " is not within 0..45 degrees");
      store(d, o.orbit_deg);
    } else if (a == "--sweep") {
      o.sweep_mouse = true;
    } else if (a == "--samples") {
      store(integer(0, 16), o.samples);
    } else if (a == "--mute") {
      o.mute = true;
    } else if (a == "--wav") {
      store(value(), o.wav);
    } else {
      return Status::InvalidArgument("unknown option '" + a + "'");
    }
    if (!s.ok()) return s;
  }
  if (o.help) return o;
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
  if (o.session != 0 && !o.take.empty())
    return Status::InvalidArgument("--session and --take exclude each other");
  if (!o.record.empty() && (o.session != 0 || o.history || !o.take.empty())) {
    return Status::InvalidArgument(
        "--record starts a session of its own: not with --session, --history or --take");
  }
  return o;
}

}  // namespace emotion::render

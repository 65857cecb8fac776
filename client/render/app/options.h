// emotion-client's command line (docs/client.md lists every option).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "emotion/status.h"
#include "model/view.h"
#include "ops/flags.h"
#include "remote/watch_session.h"
#include "scene/camera.h"

namespace emotion::render {

struct ClientOptions {
  // Sources: a live session or the player's history (the server, the log-in, the capture agent
  // beside the client), takes on disk.
  RemoteOptions remote;
  std::string take;     // the player's take file
  std::string expert;   // the expert's take file; default: the routine's generated expert
  std::string routine;  // default: the take's routine, else sun-salutation
  // --record ROUTINE: the therapist records themself as an expert of the routine, with Record
  // expert and Stop in the calibration panel (docs/client.md, "Recording an expert").
  std::string record;
  // --today: opens on the logged-in patient's programme (docs/client.md, "Today"); each Start
  // runs a live session of a routine, and the rating follows it.
  bool today = false;

  std::optional<Mode> mode;  // default: by source (live session's mode, playback for a take)
  CameraPreset camera = CameraPreset::kThreeQuarter;
  GuideLayout guide = GuideLayout::kBeside;

  bool headless = false;
  std::string screenshot;  // headless: where the PNG goes
  double at_s = -1;        // headless: session time to show; < 0: default for the mode
  int width = 1280, height = 720;
  bool bench = false;
  int bench_frames = 300;
  double orbit_deg = 0;      // bench: camera azimuth turned per frame, as a mouse drag would
  bool sweep_mouse = false;  // bench: the pointer moves across the panels every frame
  // Multisampling: -1 for the default, 4 for a screenshot, none for the window and the bench
  // (on Mesa's software renderer 4x costs two to three times the frame time).
  int samples = -1;

  bool mute = false;
  std::string wav;  // headless: where the spoken prompts go
};

// Every flag of emotion-client, into `options` (ops/flags.h; docs/client.md lists them).
void DeclareFlags(ops::Flags& flags, ClientOptions& options);
inline constexpr const char* kClientSynopsis =
    "usage: emotion-client [source] [view] [headless]\n"
    "  a live session: --server HOST:PORT --session ID; a take: --take FILE [--expert FILE];\n"
    "  the player's sessions: --history; recording an expert: --record ROUTINE";
// What no single flag checks (--headless needs --screenshot or --bench, --orbit needs --bench,
// --session and --take exclude each other, ...), and the defaults that follow from the rest: the
// multisampling, expert playback for an expert take alone. The error names the flags.
Status SanitizeOptions(ClientOptions& options);

}  // namespace emotion::render

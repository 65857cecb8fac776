#include "app/client_app.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <iomanip>
#include <iostream>
#include <optional>
#include <vector>

#include "gl/renderer.h"
#include "model/offline.h"
#include "remote/recording.h"
#include "remote/today.h"
#include "remote/watch_session.h"
#include "speech/speech.h"
#include "ui/imgui_layer.h"
#include "ui/panels.h"
#include "window/window.h"

namespace emotion::render {
namespace {

constexpr const char* kFontPath = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
constexpr float kFontPx = 17.0f;

int Fail(const std::string& what) {
  std::cerr << "emotion-client: " << what << "\n";
  return kExitFailure;
}

Result<std::unique_ptr<ViewSource>> OpenSource(const ClientOptions& o) {
  if (o.remote.session != 0 || o.remote.history) {
    Result<std::unique_ptr<WatchSession>> remote = OpenWatchSession(o.remote);
    if (!remote.ok()) return remote.status();
    // A screenshot of a live session wants the first pose in it.
    if (o.headless) (*remote)->AwaitPose(std::chrono::seconds(3));
    return std::unique_ptr<ViewSource>(std::move(remote).value());
  }
  // --record: the routine's expert until the recording starts.
  Result<std::unique_ptr<OfflineSession>> offline =
      OfflineSession::Open(o.take, o.expert, o.record.empty() ? o.routine : o.record);
  if (!offline.ok()) return offline.status();
  return std::unique_ptr<ViewSource>(std::move(offline).value());
}

// What every run (window, screenshot, bench) holds: the graphics and the view settings.
struct Graphics {
  BodyDimensions body = BodyDimensions::ForHeight(1.75);
  std::unique_ptr<Window> window;
  std::unique_ptr<Renderer> renderer;
  std::unique_ptr<ImGuiLayer> imgui;
  UiState ui;
  SceneSettings settings;
  // The previous frame, to tell whether the next one is the same (DrawFrame).
  std::optional<SceneFrame> last_scene;
  int last_fb_w = 0, last_fb_h = 0;
  bool scene_kept = false, frame_kept = false;  // the renderer holds a copy of it
};

Result<Graphics> OpenGraphics(const ClientOptions& o, const ViewSource& source, Mode mode) {
  Graphics g;
  g.ui.mode = mode;
  g.ui.guide = o.guide;
  g.ui.mute = o.mute;
  g.ui.can_calibrate = source.CanCalibrate();
  g.settings.guide = o.guide;
  g.settings.camera = OrbitCamera::ForPreset(o.camera);
  WindowOptions wo;
  wo.width = o.width;
  wo.height = o.height;
  wo.visible = !o.headless && !o.bench;
  wo.samples = o.samples;
  if (o.headless && !o.bench) {
    // Only the context is needed: the picture goes to an offscreen target of its own.
    wo.width = wo.height = 64;
    wo.samples = 0;
  }
  Result<std::unique_ptr<Window>> window = OpenWindow(wo);
  if (!window.ok()) return window.status();
  g.window = std::move(window).value();
  Result<std::unique_ptr<Renderer>> renderer = Renderer::Create(g.body);
  if (!renderer.ok()) return renderer.status();
  g.renderer = std::move(renderer).value();
  Result<std::unique_ptr<ImGuiLayer>> imgui = ImGuiLayer::Create(kFontPath, kFontPx);
  if (!imgui.ok()) return imgui.status();
  g.imgui = std::move(imgui).value();
  return g;
}

// One complete frame into the bound framebuffer: the scene, then the panels over it. What is
// the same as in the frame before is the kept copy of it: the whole frame (the results, a paused
// playback, a held pose), or the scene under panels that change (the pointer over the results).
// A copy is kept from the second frame alike, so frames that change every time pay nothing.
UiActions DrawFrame(Graphics& g, const ViewState& view, const InputState& input, int win_w,
                    int win_h, int fb_w, int fb_h, double now_s, double dt_s) {
  SceneFrame scene = BuildSceneFrame(view, g.settings, g.body);
  UiActions actions;
  g.imgui->BeginFrame(input, win_w, win_h, fb_w, fb_h, dt_s);
  DrawPanels(view, g.ui, actions, now_s, win_w, win_h);
  const bool panels_changed = g.imgui->EndFrame();
  const bool same_scene =
      g.last_scene && SameScene(*g.last_scene, scene) && fb_w == g.last_fb_w && fb_h == g.last_fb_h;
  const bool same_frame = same_scene && !panels_changed;
  if (!same_scene) g.scene_kept = false;
  if (!same_frame) g.frame_kept = false;
  using Kept = Renderer::Kept;
  if (!g.frame_kept || !g.renderer->ShowKept(Kept::kFrame, fb_w, fb_h)) {
    if (!g.scene_kept || !g.renderer->ShowKept(Kept::kScene, fb_w, fb_h)) {
      g.renderer->Draw(scene, fb_w, fb_h);
      if (same_scene) g.scene_kept = g.renderer->Keep(Kept::kScene, fb_w, fb_h);
    }
    g.imgui->Draw();
    if (same_frame) g.frame_kept = g.renderer->Keep(Kept::kFrame, fb_w, fb_h);
  }
  g.last_scene = std::move(scene);
  g.last_fb_w = fb_w;
  g.last_fb_h = fb_h;
  return actions;
}

// Headless and bench: a hidden window and an offscreen target of the requested size.
struct Offscreen {
  Graphics g;
  std::unique_ptr<OffscreenTarget> target;
};

Result<Offscreen> OpenOffscreen(const ClientOptions& o, const ViewSource& source, Mode mode) {
  Result<Graphics> g = OpenGraphics(o, source, mode);
  if (!g.ok()) return g.status();
  Result<std::unique_ptr<OffscreenTarget>> target =
      OffscreenTarget::Create(o.width, o.height, o.samples);
  if (!target.ok()) return target.status();
  return Offscreen{std::move(g).value(), std::move(target).value()};
}

// One offscreen frame at the requested size, without input.
void DrawOffscreen(Offscreen& off, const ClientOptions& o, const ViewState& view, double now_s) {
  off.target->Bind();
  DrawFrame(off.g, view, InputState{}, o.width, o.height, o.width, o.height, now_s, 1.0 / 60.0);
}

// The today screen's lines on stdout, as the headless picture shows them.
void PrintToday(const TodayView& v) {
  std::cout << "today " << v.today << ": " << DueLine(v) << "\n";
  for (const std::string& line : {WeekLine(v), StreakLine(v), OwnSummary(v)}) {
    if (!line.empty()) std::cout << "  " << line << "\n";
  }
  for (const TodayRoutine& r : v.routines) {
    std::cout << "  start: " << r.routine_id << " (" << r.title << ")";
    if (r.tolerance_deg > 0) std::cout << " within " << r.tolerance_deg << " degrees";
    std::cout << "\n";
  }
}

int Screenshot(const ClientOptions& o, ViewSource& source, Mode mode,
               const std::optional<TodayState>& today) {
  Result<Offscreen> off = OpenOffscreen(o, source, mode);
  if (!off.ok()) return Fail(off.status().message());
  off->g.ui.today = today;
  if (today) PrintToday(today->view);
  const double t = o.at_s >= 0 ? o.at_s : source.TypicalTime(mode);
  std::vector<Prompt> prompts;
  const ViewState view = source.View(mode, t, &prompts);
  if (today) prompts.clear();  // the expert behind the programme plays without a word
  // ImGui sizes auto-fitting windows from the previous frame, so the third frame is the one kept.
  for (int frame = 0; frame < 3; ++frame) DrawOffscreen(*off, o, view, 0.0);
  const Image image = off->target->Read();
  if (Status s = WritePng(o.screenshot, image); !s.ok()) return Fail(s.message());
  std::cout << "screenshot " << o.screenshot << ": mode " << ModeName(mode) << " at " << view.time_s
            << " s, " << o.width << "x" << o.height << "\n";

  if (!o.wav.empty()) {
    Audio audio;
    if (!o.mute && !prompts.empty()) {
      Result<std::unique_ptr<SpeechSynthesiser>> synth = SpeechSynthesiser::Create();
      if (!synth.ok()) return Fail(synth.status().message());
      for (const Prompt& p : prompts) {
        if (Status s = (*synth)->Speak(p.text, audio); !s.ok()) return Fail(s.message());
        AppendSilence(audio, 0.3);
      }
    }
    if (Status s = WriteWav(o.wav, audio); !s.ok()) return Fail(s.message());
    std::cout << "wav " << o.wav << ": " << prompts.size() << " prompts, " << std::fixed
              << std::setprecision(2) << audio.DurationS() << " s\n";
    for (const Prompt& p : prompts) std::cout << "  " << p.time_s << " s: " << p.text << "\n";
  }
  return kExitOk;
}

// Frames drawn as the window draws them: into the (hidden) window's framebuffer, which is then
// swapped (the swap waits for Mesa to finish the frame and hands it to the X server), the view
// advancing 1/60 s a frame.
int Bench(const ClientOptions& o, ViewSource& source, Mode mode) {
  Result<Graphics> opened = OpenGraphics(o, source, mode);
  if (!opened.ok()) return Fail(opened.status().message());
  Graphics& g = *opened;
  int fb_w = 0, fb_h = 0;
  g.window->FramebufferSize(fb_w, fb_h);
  if (fb_w != o.width || fb_h != o.height) {
    return Fail("the benchmark's window is " + std::to_string(fb_w) + "x" + std::to_string(fb_h) +
                ", not the requested " + std::to_string(o.width) + "x" + std::to_string(o.height));
  }
  const double duration = source.Duration(mode);
  auto view_at = [&](int i) {
    const double t = duration > 0 ? std::fmod(static_cast<double>(i) / 60.0, duration) : 0.0;
    g.settings.camera.Orbit(static_cast<float>(o.orbit_deg), 0.0f);
    return source.View(mode, t, nullptr);
  };
  std::vector<double> ms;
  const int warmup = 10;
  std::clock_t cpu_start = 0;
  for (int i = 0; i < o.bench_frames + warmup; ++i) {
    if (i == warmup) cpu_start = std::clock();
    const auto start = std::chrono::steady_clock::now();
    const ViewState view = view_at(i);
    InputState input;
    if (o.sweep_mouse) {
      // Across the middle of the window, 9 pixels a frame: hover highlights and the charts'
      // tooltips come and go.
      input.mouse_x = std::fmod(9.0 * static_cast<double>(i), static_cast<double>(o.width));
      input.mouse_y = 0.45 * static_cast<double>(o.height);
    }
    DrawFrame(g, view, input, o.width, o.height, o.width, o.height, static_cast<double>(i) / 60.0,
              1.0 / 60.0);
    g.window->SwapBuffers();
    const auto end = std::chrono::steady_clock::now();
    if (i >= warmup) ms.push_back(std::chrono::duration<double, std::milli>(end - start).count());
  }
  // Processor time of every thread (Mesa's rasteriser threads included): what a frame costs on
  // an idle machine, whatever else is running.
  const double cpu_ms = 1000.0 * static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC /
                        static_cast<double>(ms.size());
  // The 3-D scene alone, without the panels, to tell the two costs apart.
  const std::clock_t scene_start = std::clock();
  const int scene_frames = std::max(1, o.bench_frames / 3);
  for (int i = 0; i < scene_frames; ++i) {
    const ViewState view = view_at(i);
    g.renderer->Draw(BuildSceneFrame(view, g.settings, g.body), o.width, o.height);
    g.window->SwapBuffers();
  }
  const double scene_cpu_ms = 1000.0 * static_cast<double>(std::clock() - scene_start) /
                              CLOCKS_PER_SEC / static_cast<double>(scene_frames);
  if (!o.screenshot.empty()) {
    // What the window shows: one more frame (at --at if given), read from its back buffer
    // before the swap. Three times, as for --headless, so that ImGui's panels have their size;
    // the first with the pointer on the top bar's first button, so that the second keeps the
    // scene and the third is drawn over the kept scene: every way of making a frame is used.
    const ViewState view =
        o.at_s >= 0 ? source.View(mode, o.at_s, nullptr) : view_at(o.bench_frames + warmup);
    Image image;
    for (int frame = 0; frame < 3; ++frame) {
      InputState input;
      if (frame == 0) {
        input.mouse_x = 40;
        input.mouse_y = 57;
      }
      DrawFrame(g, view, input, o.width, o.height, o.width, o.height, 0.0, 1.0 / 60.0);
      if (frame == 2) image = ReadFramebuffer(o.width, o.height);
      g.window->SwapBuffers();
    }
    if (Status s = WritePng(o.screenshot, image); !s.ok()) return Fail(s.message());
  }
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  double sum = 0;
  for (double v : ms) sum += v;
  const double mean = sum / static_cast<double>(ms.size());
  auto pct = [&](double p) {
    return sorted[std::min(sorted.size() - 1,
                           static_cast<std::size_t>(p * static_cast<double>(sorted.size())))];
  };
  std::cout << std::fixed << std::setprecision(2) << "bench: mode " << ModeName(mode) << ", "
            << o.width << "x" << o.height << ", " << ms.size() << " frames (after " << warmup
            << " warm-up), each drawn into the hidden window and swapped, " << o.samples
            << "x multisampling, camera turning " << o.orbit_deg << " degrees a frame"
            << (o.sweep_mouse ? ", the mouse sweeping across" : "") << "\n"
            << "  renderer: " << Renderer::DeviceName() << "\n"
            << "  mean " << mean << " ms, median " << pct(0.5) << " ms, p95 " << pct(0.95)
            << " ms, max " << sorted.back() << " ms, " << 1000.0 / mean << " frames per second\n"
            << "  processor time " << cpu_ms
            << " ms per frame (all threads), of which the 3-D scene " << scene_cpu_ms << " ms\n";
  return kExitOk;
}

// The remote options of a session to watch, from the command line's log-in.
RemoteOptions RemoteOf(const ClientOptions& o, std::int64_t session) {
  RemoteOptions r = o.remote;
  r.session = session;
  return r;
}

// --today: one step of the today screen (remote/today.h) and what follows from it: the session
// started is watched in live mode, the rating asked over its results, and back on the programme
// the routine's expert plays behind it again. `background`: that expert while a session runs.
void StepTodayScreen(const ClientOptions& o, HomeProgramme& home, UiState& ui,
                     const UiActions& actions, const ViewState& view, double now,
                     std::unique_ptr<ViewSource>& source, std::unique_ptr<ViewSource>& background,
                     Speaker* speaker) {
  TodayState& today = *ui.today;
  const TodayPhase before = today.phase;
  const TodayStep step = StepToday(today, home, actions.today, view.finished, now);
  if (step.watch) {
    Result<std::unique_ptr<WatchSession>> watch = OpenWatchSession(RemoteOf(o, *step.watch));
    if (watch.ok()) {
      background = std::move(source);
      source = std::move(watch).value();
      ui.can_calibrate = source->CanCalibrate();
      ui.mode = Mode::kLive;
      today.watching = true;
    } else {
      today.result += " (not shown: " + watch.status().message() + ")";
    }
  }
  if (before == TodayPhase::kSession && today.phase == TodayPhase::kRating)
    ui.mode = Mode::kResults;
  if (step.home) {
    // Back on the programme: its expert again behind it (when a watch had taken its place).
    if (background) {
      source = std::move(background);
      ui.can_calibrate = false;
    }
    ui.mode = Mode::kExpert;
  }
  if (!step.say.empty() && speaker && !ui.mute) speaker->Say(step.say);
}

int Interactive(const ClientOptions& o, std::unique_ptr<ViewSource> source, Mode mode,
                HomeProgramme* home, std::optional<TodayState> today) {
  Result<Graphics> opened = OpenGraphics(o, *source, mode);
  if (!opened.ok()) return Fail(opened.status().message());
  Graphics& g = *opened;
  UiState& ui = g.ui;
  ui.today = std::move(today);
  std::unique_ptr<ViewSource> background;
  SceneSettings& settings = g.settings;
  std::unique_ptr<Speaker> speaker;
  if (Result<std::unique_ptr<SpeechSynthesiser>> synth = SpeechSynthesiser::Create(); synth.ok()) {
    speaker = OpenAlsaSpeaker(std::move(synth).value());
  } else {
    std::cerr << "emotion-client: no speech: " << synth.status().message() << "\n";
  }
  double t = o.at_s >= 0 ? o.at_s : 0.0;
  double last = g.window->Now();
  double drag_x = 0, drag_y = 0;
  bool dragging = false;
  std::vector<Prompt> prompts;
  // --record: the expert recording's steps (remote/recording.h).
  std::unique_ptr<ExpertRecorder> recorder;
  RecordingState recording;
  if (!o.record.empty()) {
    Result<std::unique_ptr<ExpertRecorder>> connected = ExpertRecorder::Connect(RemoteOf(o, 0));
    if (!connected.ok()) return Fail(connected.status().message());
    recorder = std::move(connected).value();
    ui.can_record = true;
    ui.mode = Mode::kCalibrate;
  }
  while (!g.window->ShouldClose()) {
    g.window->PollEvents();
    const InputState& in = g.window->input();
    const double now = g.window->Now();
    const double dt = now - last;
    last = now;
    auto pressed = [&](Key k) { return in.keys_pressed[static_cast<std::size_t>(k)]; };
    const double duration = source->Duration(ui.mode);
    if (pressed(Key::kEscape)) g.window->RequestClose();
    if (pressed(Key::kSpace)) ui.playing = !ui.playing;
    if (pressed(Key::kM)) ui.mute = !ui.mute;
    if (pressed(Key::k1)) settings.camera = OrbitCamera::ForPreset(CameraPreset::kFront);
    if (pressed(Key::k2)) settings.camera = OrbitCamera::ForPreset(CameraPreset::kSide);
    if (pressed(Key::k3)) settings.camera = OrbitCamera::ForPreset(CameraPreset::kThreeQuarter);
    if (pressed(Key::kLeft)) t = std::max(0.0, t - 2.0);
    if (pressed(Key::kRight)) t += 2.0;
    if (ui.playing && duration > 0) t = std::min(t + dt, duration);
    if (!g.imgui->WantsMouse()) {
      if (in.mouse_down[0]) {
        if (dragging) {
          settings.camera.Orbit(-static_cast<float>(in.mouse_x - drag_x) * 0.3f,
                                static_cast<float>(in.mouse_y - drag_y) * 0.3f);
        }
        dragging = true;
      }
      if (in.scroll_y != 0) settings.camera.Zoom(std::pow(0.9f, static_cast<float>(in.scroll_y)));
    }
    if (!in.mouse_down[0]) dragging = false;
    drag_x = in.mouse_x;
    drag_y = in.mouse_y;
    settings.guide = ui.guide;

    prompts.clear();
    const ViewState view = source->View(ui.mode, t, &prompts);
    // On the programme the expert behind it plays without a word: only a session speaks.
    if (ui.today && ui.today->phase == TodayPhase::kToday) prompts.clear();
    if (speaker && !ui.mute) {
      for (const Prompt& p : prompts) speaker->Say(p.text);
    }
    int fb_w = 0, fb_h = 0, win_w = 0, win_h = 0;
    g.window->FramebufferSize(fb_w, fb_h);
    g.window->WindowSize(win_w, win_h);
    if (fb_w > 0 && fb_h > 0) {
      const UiActions actions = DrawFrame(g, view, in, win_w, win_h, fb_w, fb_h, now, dt);
      if (actions.mode) {
        ui.mode = *actions.mode;
        t = 0;
      }
      if (actions.seek_s) t = *actions.seek_s;
      if (actions.open_session) {
        const std::string problem = source->OpenSession(*actions.open_session);
        if (!problem.empty()) std::cerr << "emotion-client: " << problem << "\n";
        t = 0;
      }
      if (actions.camera) settings.camera = OrbitCamera::ForPreset(*actions.camera);
      if (actions.reset) {
        ui.countdown_kind = *actions.reset;
        ui.countdown_ends_at = now + ui.countdown_s;
        ui.calibration_result = source->RequestReset(*actions.reset, ui.countdown_s);
      }
      if (recorder) {
        const std::optional<std::int64_t> started =
            StepRecording(recording, *recorder, o.record, ui.countdown_s, now, actions.record);
        if (started) {
          // Watch the recording: the live avatar from the agent beside the client, the resets.
          Result<std::unique_ptr<WatchSession>> watch = OpenWatchSession(RemoteOf(o, *started));
          if (watch.ok()) {
            source = std::move(watch).value();
            ui.can_calibrate = source->CanCalibrate();
            ui.mode = Mode::kCalibrate;
          } else {
            recording.result += " (not shown: " + watch.status().message() + ")";
          }
        }
        ui.record_counting = recording.phase == RecordPhase::kCountdown;
        ui.record_starts_at = recording.starts_at;
        ui.recording = recording.phase == RecordPhase::kRecording;
        ui.record_result = recording.result;
      }
      if (home)
        StepTodayScreen(o, *home, ui, actions, view, now, source, background, speaker.get());
    }
    g.window->SwapBuffers();
  }
  return kExitOk;
}

}  // namespace

int RunClient(const ClientOptions& o) {
  Result<std::unique_ptr<ViewSource>> source = OpenSource(o);
  if (!source.ok()) return Fail(source.status().message());
  const Mode mode = o.mode.value_or((*source)->DefaultMode());
  if (o.bench) return Bench(o, **source, mode);
  // --today: the patient's programme, read before the first frame.
  std::unique_ptr<HomeProgramme> home;
  std::optional<TodayState> today;
  if (o.today) {
    Result<std::unique_ptr<HomeProgramme>> connected = HomeProgramme::Connect(RemoteOf(o, 0));
    if (!connected.ok()) return Fail(connected.status().message());
    home = std::move(connected).value();
    Result<TodayView> view = home->Fetch();
    if (!view.ok()) return Fail(view.status().message());
    today.emplace();
    today->view = std::move(view).value();
  }
  if (o.headless) return Screenshot(o, **source, mode, today);
  return Interactive(o, std::move(source).value(), mode, home.get(), std::move(today));
}

}  // namespace emotion::render

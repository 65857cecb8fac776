// emotion-client itself, run headless under Xvfb with Mesa's software renderer: the pictures it
// writes are checked where the same camera puts the avatar's joints, and its WAV file is heard.
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <sstream>

#include "emotion/routine.h"
#include "emotion/take_file.h"
#include "image/png.h"
#include "model/offline.h"
#include "model/timeline.h"
#include "speech/speech.h"
#include "temp_dir.h"

using namespace emotion;
using namespace emotion::render;

namespace {

constexpr int kWidth = 960;
constexpr int kHeight = 540;

struct RunResult {
  int exit_code = -1;
  std::string output;
};

// Runs emotion-client with `args`; with `display`, inside its own Xvfb server. Tests run in
// parallel, so each asks xvfb-run to search for a free display from a number of its own, and a
// server that lost the race for one is started again.
RunResult RunClient(const testing::TempDir& dir, const std::string& args, bool display = true) {
  const std::string out = dir.file("output.txt");
  std::string cmd;
  if (display) {
    cmd = "xvfb-run -a -n " + std::to_string(100 + getpid() % 800) + " -s '-screen 0 1024x768x24' ";
  }
  cmd += std::string(EMOTION_CLIENT_PATH) + " " + args + " > " + out + " 2>&1";
  RunResult r;
  for (int attempt = 0; attempt < 3; ++attempt) {
    const int rc = std::system(cmd.c_str());
    r.exit_code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    std::ifstream f(out);
    std::stringstream ss;
    ss << f.rdbuf();
    r.output = ss.str();
    if (r.output.find("xvfb-run: error") == std::string::npos) break;
  }
  return r;
}

std::string SizeArg() {
  return " --size " + std::to_string(kWidth) + "x" + std::to_string(kHeight);
}

std::size_t DistinctColours(const Image& img) {
  std::vector<std::uint32_t> colours;
  for (int y = 0; y < img.height; y += 4) {
    for (int x = 0; x < img.width; x += 4) {
      const Image::Rgb p = img.At(x, y);
      colours.push_back(static_cast<std::uint32_t>(p.r) << 16 |
                        static_cast<std::uint32_t>(p.g) << 8 | p.b);
    }
  }
  std::sort(colours.begin(), colours.end());
  return static_cast<std::size_t>(std::unique(colours.begin(), colours.end()) - colours.begin());
}

// Where the client draws a segment's midpoint: the same scene frame, the same camera.
glm::vec2 SegmentPixel(const ViewState& view, const SceneSettings& settings, std::size_t avatar,
                       Segment s) {
  const SceneFrame frame = BuildSceneFrame(view, settings, BodyDimensions::ForHeight(1.75));
  REQUIRE(frame.avatars.size() > avatar);
  const auto px = ProjectToPixel(frame.camera, SegmentMidpoint(frame.avatars[avatar].placement, s),
                                 kWidth, kHeight);
  REQUIRE(px);
  return *px;
}

Image::Rgb PixelAt(const Image& img, glm::vec2 p) {
  return img.At(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
}

Take ExpertTake() {
  Result<Routine> routine = BuiltinRoutine("sun-salutation");
  REQUIRE(routine.ok());
  return MakeExpertTake(*routine);
}

// The expert's take with the left forearm turned 45 degrees about its parent's X axis throughout.
Take ForearmFaultTake() {
  Take p = ExpertTake();
  p.info.player = "test";
  for (Frame& f : p.frames) {
    f.pose[Index(Segment::kForearmL)] = RotXDeg(45) * f.pose[Index(Segment::kForearmL)];
  }
  return p;
}

}  // namespace

TEST_CASE("expert playback: a picture with the expert where the camera puts them", "[headless]") {
  testing::TempDir dir;
  Result<std::unique_ptr<OfflineSession>> session = OfflineSession::Open("", "", "sun-salutation");
  REQUIRE(session.ok());
  const double at = MilestoneTimes((*session)->expert())[0];
  const RunResult r =
      RunClient(dir, "--headless --screenshot " + dir.file("expert.png") +
                         " --mode expert --camera front --at " + std::to_string(at) + SizeArg());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  Result<Image> img = ReadPng(dir.file("expert.png"));
  REQUIRE(img.ok());
  REQUIRE(img->width == kWidth);
  REQUIRE(img->height == kHeight);
  CHECK(DistinctColours(*img) > 200);

  SceneSettings settings;
  settings.camera = OrbitCamera::ForPreset(CameraPreset::kFront);
  const ViewState view = (*session)->View(Mode::kExpert, at, nullptr);
  for (Segment s : {Segment::kChest, Segment::kThighL, Segment::kShankR}) {
    const Image::Rgb p = PixelAt(*img, SegmentPixel(view, settings, 0, s));
    INFO(SegmentName(s) << ": " << int(p.r) << "," << int(p.g) << "," << int(p.b));
    CHECK(p.b > p.r + 60);  // the expert's blue, far bluer than sky or floor
  }
  // Beside the body there is only sky and floor.
  const glm::vec2 chest = SegmentPixel(view, settings, 0, Segment::kChest);
  const Image::Rgb beside = PixelAt(*img, chest + glm::vec2(200, 0));
  CHECK(beside.b < beside.r + 50);
}

TEST_CASE("live offline: the off forearm is red, a segment within tolerance green", "[headless]") {
  testing::TempDir dir;
  const Take player = ForearmFaultTake();
  REQUIRE(WriteTakeFile(dir.file("player.take"), player).ok());
  Result<std::unique_ptr<OfflineSession>> session =
      OfflineSession::Open(dir.file("player.take"), "", "");
  REQUIRE(session.ok());
  const double at = MilestoneTimes(player)[0] + 1.0;
  const RunResult r =
      RunClient(dir, "--headless --screenshot " + dir.file("live.png") + " --take " +
                         dir.file("player.take") + " --mode live --guide off --camera front --at " +
                         std::to_string(at) + " --wav " + dir.file("live.wav") + SizeArg());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  Result<Image> img = ReadPng(dir.file("live.png"));
  REQUIRE(img.ok());

  SceneSettings settings;
  settings.guide = GuideLayout::kOff;
  settings.camera = OrbitCamera::ForPreset(CameraPreset::kFront);
  const ViewState view = (*session)->View(Mode::kLive, at, nullptr);
  REQUIRE(view.errors);
  REQUIRE_FALSE((*view.errors)[Index(Segment::kForearmL)].within);
  const Image::Rgb off = PixelAt(*img, SegmentPixel(view, settings, 0, Segment::kForearmL));
  INFO("forearm " << int(off.r) << "," << int(off.g) << "," << int(off.b));
  CHECK(off.r > 120);
  CHECK(off.r > off.g + 60);
  CHECK(off.r > off.b + 60);
  const Image::Rgb good = PixelAt(*img, SegmentPixel(view, settings, 0, Segment::kThighL));
  INFO("thigh " << int(good.r) << "," << int(good.g) << "," << int(good.b));
  CHECK(good.g > good.r + 30);
  CHECK(good.g > good.b + 20);

  // The first milestone's name and instruction were spoken into the WAV file.
  Result<Audio> wav = ReadWav(dir.file("live.wav"));
  REQUIRE(wav.ok());
  CHECK(wav->DurationS() > 2.0);
  CHECK(wav->DurationS() < 30.0);
  double energy = 0;
  for (std::int16_t s : wav->samples) energy += static_cast<double>(s) * s;
  CHECK(std::sqrt(energy / static_cast<double>(wav->samples.size())) > 300.0);
  CHECK(r.output.find("1 prompts") != std::string::npos);
}

TEST_CASE("the bench draws into the window what a screenshot shows, and prints frame times",
          "[headless]") {
  testing::TempDir dir;
  const Take player = ForearmFaultTake();
  REQUIRE(WriteTakeFile(dir.file("player.take"), player).ok());
  const std::string view = " --take " + dir.file("player.take") +
                           " --mode live --guide off --camera front --at " +
                           std::to_string(MilestoneTimes(player)[0] + 1.0) + SizeArg();
  // The bench's kept frame comes from the window's own framebuffer (the environment copied in
  // upside down and back, the last of three frames the kept copy); the screenshot's from an
  // offscreen one without multisampling, drawn the plain way.
  const RunResult bench =
      RunClient(dir, "--bench --frames 5 --screenshot " + dir.file("bench.png") + view);
  INFO(bench.output);
  REQUIRE(bench.exit_code == 0);
  CHECK(bench.output.find("5 frames") != std::string::npos);
  CHECK(bench.output.find("frames per second") != std::string::npos);
  const RunResult shot =
      RunClient(dir, "--headless --samples 0 --screenshot " + dir.file("shot.png") + view);
  INFO(shot.output);
  REQUIRE(shot.exit_code == 0);
  Result<Image> a = ReadPng(dir.file("bench.png"));
  Result<Image> b = ReadPng(dir.file("shot.png"));
  REQUIRE(a.ok());
  REQUIRE(b.ok());
  REQUIRE(a->width == b->width);
  REQUIRE(a->height == b->height);
  // Mesa rasterises the window top row first, so edge pixels may fall the other way.
  std::size_t differ = 0;
  for (int y = 0; y < a->height; ++y) {
    for (int x = 0; x < a->width; ++x) {
      const Image::Rgb p = a->At(x, y), q = b->At(x, y);
      if (std::abs(p.r - q.r) > 16 || std::abs(p.g - q.g) > 16 || std::abs(p.b - q.b) > 16)
        ++differ;
    }
  }
  CHECK(differ < static_cast<std::size_t>(a->width * a->height / 200));
  // The floor below, the sky's horizon colour above, the way up.
  const Image::Rgb floor = a->At(100, kHeight - 80);
  CHECK(floor.r > floor.b + 10);
  const Image::Rgb horizon = a->At(kWidth / 2 + 200, 125);
  CHECK(horizon.b > horizon.r + 10);
}

TEST_CASE("every mode renders a picture", "[headless]") {
  testing::TempDir dir;
  REQUIRE(WriteTakeFile(dir.file("player.take"), ForearmFaultTake()).ok());
  for (const char* mode : {"calibrate", "expert", "live", "playback", "results"}) {
    const std::string png = dir.file(std::string(mode) + ".png");
    const RunResult r =
        RunClient(dir, "--headless --screenshot " + png + " --take " + dir.file("player.take") +
                           " --mode " + mode + " --size 640x360");
    INFO(mode << ": " << r.output);
    REQUIRE(r.exit_code == 0);
    Result<Image> img = ReadPng(png);
    REQUIRE(img.ok());
    CHECK(DistinctColours(*img) > 100);
  }
}

TEST_CASE("bad command lines are refused with the option named", "[headless]") {
  testing::TempDir dir;
  RunResult r = RunClient(dir, "--mode dance", false);
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("--mode: 'dance'") != std::string::npos);
  r = RunClient(dir, "--headless", false);
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("--screenshot") != std::string::npos);
  r = RunClient(dir, "--headless --screenshot x.png --size 10x10", false);
  CHECK(r.exit_code == 2);
  r = RunClient(dir, "--orbit 2", false);
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("--orbit needs --bench") != std::string::npos);
  r = RunClient(dir, "--sweep", false);
  CHECK(r.output.find("--sweep needs --bench") != std::string::npos);
  r = RunClient(dir, "--headless --screenshot x.png --at soon", false);
  CHECK(r.output.find("--at needs a number from 0 to 86400, not 'soon'") != std::string::npos);
  r = RunClient(
      dir, "--headless --screenshot " + dir.file("x.png") + " --take " + dir.file("missing.take"),
      false);
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("missing.take") != std::string::npos);
}

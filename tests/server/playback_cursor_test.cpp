// Playback pacing on its own (server/live/playback_cursor.h): when each frame of a take is due, the
// milestone event after the frame that completes it, and how a rate thins the frames out without
// ever skipping a milestone.
#include "server/live/playback_cursor.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <vector>

namespace emotion::server {
namespace {

using Kind = PlaybackCursor::Step::Kind;

// `n` frames at `rate_hz` from time 5 s on (a take's clock need not start at 0), milestone k on
// each frame listed.
Take MakeTake(std::size_t n, double rate_hz,
              std::vector<std::pair<std::size_t, std::uint32_t>> marks) {
  Take take;
  for (std::size_t i = 0; i < n; ++i) {
    Frame f;
    f.time_s = 5.0 + static_cast<double>(i) / rate_hz;
    take.frames.push_back(f);
  }
  for (auto [frame, milestone] : marks) take.frames[frame].milestone = milestone;
  return take;
}

TEST_CASE("playback cursor: unpaced, every frame at its own time, each milestone after its frame") {
  const Take take = MakeTake(5, 10, {{2, 1}});
  PlaybackCursor cursor(take, 0);

  auto step = cursor.Next(0);
  REQUIRE(step.kind == Kind::kFrame);
  CHECK(step.frame == 0);
  CHECK(step.time_s == Approx(0));
  // Frame 1 is due 0.1 s in: before that, wait until then.
  step = cursor.Next(0.05);
  REQUIRE(step.kind == Kind::kWait);
  CHECK(step.time_s == Approx(0.1));
  step = cursor.Next(0.1);
  REQUIRE(step.kind == Kind::kFrame);
  CHECK(step.frame == 1);
  // Late (the writer was slow): the frames come one by one all the same.
  step = cursor.Next(0.35);
  REQUIRE(step.kind == Kind::kFrame);
  CHECK(step.frame == 2);
  step = cursor.Next(0.35);
  REQUIRE(step.kind == Kind::kMilestone);
  CHECK(step.milestone == 1);
  CHECK(step.time_s == Approx(0.2));
  CHECK(cursor.Next(0.35).frame == 3);
  CHECK(cursor.Next(0.35).kind == Kind::kWait);
  CHECK(cursor.Next(0.41).frame == 4);
  CHECK(cursor.Next(10).kind == Kind::kDone);
  CHECK(cursor.sent() == 5);
}

TEST_CASE("playback cursor: at a display's rate, the newest due frame, never past a milestone") {
  // 100 Hz for 2 s; milestones on frames 57 and 58 (back to back) and the last frame.
  const Take take = MakeTake(200, 100, {{57, 1}, {58, 2}, {199, 3}});
  PlaybackCursor cursor(take, 20);
  std::vector<std::size_t> frames;
  std::vector<std::uint32_t> milestones;
  std::vector<double> sent_at;
  double now = 0;
  for (;;) {
    auto step = cursor.Next(now);
    if (step.kind == Kind::kDone) break;
    if (step.kind == Kind::kWait) {
      REQUIRE(step.time_s > now);
      now = step.time_s;
      continue;
    }
    if (step.kind == Kind::kMilestone) {
      milestones.push_back(step.milestone);
      continue;
    }
    frames.push_back(step.frame);
    sent_at.push_back(now);
  }
  CHECK(milestones == std::vector<std::uint32_t>{1, 2, 3});
  // Every milestone's frame went out, and the last frame.
  for (std::size_t f : {std::size_t{57}, std::size_t{58}, std::size_t{199}}) {
    CHECK(std::find(frames.begin(), frames.end(), f) != frames.end());
  }
  // At most 20 a second: 0.05 s apart at least, and about 2 s * 20 of them, not 200.
  for (std::size_t i = 1; i < sent_at.size(); ++i)
    CHECK(sent_at[i] - sent_at[i - 1] >= 0.05 - 1e-9);
  CHECK(frames.size() <= 2 * 20 + 3);
  CHECK(frames.size() >= 2 * 20 - 2);
  // In order, and each the newest due when it went out, or one that completes a milestone.
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (i > 0) CHECK(frames[i] > frames[i - 1]);
    const std::size_t f = frames[i];
    const bool newest = f + 1 == take.frames.size() ||
                        take.frames[f + 1].time_s - take.frames[0].time_s > sent_at[i];
    CHECK((newest || take.frames[f].milestone != 0));
  }
}

TEST_CASE("playback cursor: an empty take is done at once") {
  const Take take;
  PlaybackCursor cursor(take, 30);
  CHECK(cursor.Next(0).kind == Kind::kDone);
}

}  // namespace
}  // namespace emotion::server

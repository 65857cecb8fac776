#include "emotion/playback.h"

#include <catch2/catch.hpp>
#include <vector>

#include "emotion/routine.h"
#include "sun_salutation.h"

using namespace emotion;
using namespace emotion::testing;
using Catch::Detail::Approx;
using Kind = CoachEvent::Kind;

namespace {

// Runs a playback at 100 Hz of session time with a player who mirrors whatever expert frame is
// shown (a perfect, instant follower), and returns every event.
std::vector<CoachEvent> FollowToTheEnd(double max_s) {
  auto p = GatedPlayback::Create(SunExpert(), Sun());
  REQUIRE(p.ok());
  std::vector<CoachEvent> events;
  std::size_t shown = 0;
  for (int i = 0; i <= static_cast<int>(max_s * 100) && !p->finished(); ++i) {
    const PlaybackStep step = p->Advance(i * 0.01, SunExpert().frames[shown].pose);
    shown = step.expert_frame;
    events.insert(events.end(), step.events.begin(), step.events.end());
  }
  return events;
}

}  // namespace

TEST_CASE("FrameAtTime finds the frame shown at any time") {
  Take t;
  for (double s : {0.0, 0.01, 0.02, 0.05}) {
    Frame f;
    f.time_s = s;
    t.frames.push_back(f);
  }
  CHECK(FrameAtTime(t, -1.0) == 0);
  CHECK(FrameAtTime(t, 0.0) == 0);
  CHECK(FrameAtTime(t, 0.015) == 1);
  CHECK(FrameAtTime(t, 0.02) == 2);
  CHECK(FrameAtTime(t, 0.049) == 2);
  CHECK(FrameAtTime(t, 0.05) == 3);
  CHECK(FrameAtTime(t, 99.0) == 3);
  CHECK(FrameAtTime(Take{}, 1.0) == 0);
}

TEST_CASE("A player who follows completes every milestone, events in order") {
  const std::vector<CoachEvent> events = FollowToTheEnd(200);
  const std::size_t n = Sun().milestones.size();
  REQUIRE(events.size() == 2 * n + 1);
  const auto markers = Markers(SunExpert());
  double last = -1;
  for (std::size_t k = 1; k <= n; ++k) {
    const CoachEvent& reached = events[2 * (k - 1)];
    const CoachEvent& completed = events[2 * (k - 1) + 1];
    CAPTURE(k);
    CHECK(reached.kind == Kind::kMilestoneReached);
    CHECK(reached.milestone == k);
    CHECK(completed.kind == Kind::kMilestoneCompleted);
    CHECK(completed.milestone == k);
    CHECK(reached.time_s >= last);
    CHECK(completed.time_s >= reached.time_s);
    // The player was already in the pose: the wait is the gate's hold time (1 s), give or take
    // the part of the 10 ms step in which the expert arrived.
    CHECK(completed.waited_s == Approx(Sun().milestones[k - 1].gate.hold_s).margin(0.011));
    last = completed.time_s;
  }
  CHECK(events.back().kind == Kind::kFinished);
  // Milestone 1 is reached when the expert's own clock gets there: no waiting before it.
  CHECK(events[0].time_s == Approx(SunExpert().frames[markers[0]].time_s).margin(1e-9));
  // In all, the session took the expert take's length plus one gate hold per milestone.
  CHECK(events.back().time_s ==
        Approx(SunExpert().DurationS() + static_cast<double>(n) * 1.0).margin(0.02 * n));
}

TEST_CASE("Playback is deterministic under the injected clock") {
  const auto a = FollowToTheEnd(200);
  const auto b = FollowToTheEnd(200);
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i].kind == b[i].kind);
    CHECK(a[i].milestone == b[i].milestone);
    CHECK(a[i].time_s == b[i].time_s);
    CHECK(a[i].waited_s == b[i].waited_s);
  }
}

// The sun salutation with the gate's policy off: the expert waits for ever, silently.
const Routine& SunWaiting() {
  static const Routine r = [] {
    Routine w = Sun();
    for (Milestone& m : w.milestones) {
      m.gate.assist_after_s = 0;
      m.gate.skip_after_s = 0;
    }
    return w;
  }();
  return r;
}

TEST_CASE("The expert waits at a milestone until the player holds the pose") {
  auto p = GatedPlayback::Create(SunExpert(), SunWaiting());
  REQUIRE(p.ok());
  const auto markers = Markers(SunExpert());
  const Pose start = SunExpert().frames.front().pose;
  const Pose prayer = SunExpert().frames[markers[0]].pose;
  double reached_at = -1;
  // The player stays in the start pose for 20 s: the expert stops at milestone 1 and waits.
  for (int i = 0; i <= 2000; ++i) {
    const PlaybackStep step = p->Advance(i * 0.01, start);
    for (const CoachEvent& e : step.events) {
      REQUIRE(e.kind == Kind::kMilestoneReached);
      reached_at = e.time_s;
    }
    if (reached_at >= 0) {
      CHECK(step.waiting);
      CHECK(step.expert_frame == markers[0]);
      REQUIRE(step.gate.has_value());
      CHECK_FALSE(step.gate->all_within);
    }
  }
  REQUIRE(reached_at > 0);
  CHECK(p->waiting_for() == 1);
  CHECK(p->completed() == 0);
  // Then takes the pose at 20.01 s and holds it: completed 1 s later, having kept the expert
  // waiting all that time.
  std::vector<CoachEvent> events;
  for (int i = 2001; i <= 2101; ++i) {
    const PlaybackStep step = p->Advance(i * 0.01, prayer);
    events.insert(events.end(), step.events.begin(), step.events.end());
  }
  REQUIRE(events.size() == 1);
  CHECK(events[0].kind == Kind::kMilestoneCompleted);
  CHECK(events[0].time_s == Approx(21.01));
  CHECK(events[0].waited_s == Approx(21.01 - reached_at));
  CHECK(p->completed() == 1);
  CHECK(p->waiting_for() == 0);
  // The expert's clock runs again from there.
  const PlaybackStep next = p->Advance(21.51, prayer);
  CHECK_FALSE(next.waiting);
  CHECK(p->expert_time_s() == Approx(SunExpert().frames[markers[0]].time_s + 0.5));
  CHECK(next.expert_frame == FrameAtTime(SunExpert(), p->expert_time_s()));
}

TEST_CASE("A long step stops at the milestone, stamped when the expert got there") {
  auto p = GatedPlayback::Create(SunExpert(), Sun());
  REQUIRE(p.ok());
  const auto markers = Markers(SunExpert());
  const Pose start = SunExpert().frames.front().pose;
  p->Advance(100.0, start);  // the session starts at 100 s
  const PlaybackStep step = p->Advance(1000.0, start);
  REQUIRE(step.events.size() == 1);
  CHECK(step.events[0].kind == Kind::kMilestoneReached);
  CHECK(step.events[0].milestone == 1);
  CHECK(step.events[0].time_s == Approx(100.0 + SunExpert().frames[markers[0]].time_s));
  CHECK(step.waiting);
  CHECK(p->expert_time_s() == SunExpert().frames[markers[0]].time_s);
}

TEST_CASE("Playback refuses an expert that does not match the routine") {
  Take no_markers = SunExpert();
  for (Frame& f : no_markers.frames) f.milestone = 0;
  auto a = GatedPlayback::Create(no_markers, Sun());
  REQUIRE_FALSE(a.ok());
  CHECK(a.status().message().find("0 milestones") != std::string::npos);

  Take out_of_order = SunExpert();
  const auto markers = Markers(SunExpert());
  std::swap(out_of_order.frames[markers[1]].milestone, out_of_order.frames[markers[2]].milestone);
  auto b = GatedPlayback::Create(out_of_order, Sun());
  REQUIRE_FALSE(b.ok());
  CHECK(b.status().message().find("expert take: milestone 3") != std::string::npos);

  auto c = GatedPlayback::Create(Take{}, Sun());
  REQUIRE_FALSE(c.ok());
  CHECK(c.status().message().find("no frames") != std::string::npos);
}

TEST_CASE("A player who cannot hold a pose hears hints and goes on after the policy's time") {
  auto p = GatedPlayback::Create(SunExpert(), Sun());
  REQUIRE(p.ok());
  const Pose start = SunExpert().frames.front().pose;
  std::vector<CoachEvent> events;
  for (int i = 0; i <= 6000 && p->completed() < 1; ++i) {
    const PlaybackStep step = p->Advance(i * 0.01, start);
    events.insert(events.end(), step.events.begin(), step.events.end());
  }
  REQUIRE(p->completed() == 1);
  REQUIRE(events.size() == 6);
  CHECK(events[0].kind == Kind::kMilestoneReached);
  const double reached = events[0].time_s;
  for (std::size_t k = 1; k <= 4; ++k) {
    CAPTURE(k);
    CHECK(events[k].kind == Kind::kAssist);
    CHECK(events[k].milestone == 1);
    CHECK_FALSE(events[k].hint.empty());
    CHECK(events[k].time_s - reached == Approx(8.0 * k).margin(0.011));
  }
  CHECK(events[5].kind == Kind::kMilestoneCompleted);
  CHECK(events[5].skipped);
  CHECK(events[5].waited_s == Approx(40).margin(0.011));
  // The expert goes on from there.
  CHECK(p->waiting_for() == 0);
}

TEST_CASE("A held milestone says when its hold began") {
  auto p = GatedPlayback::Create(SunExpert(), Sun());
  REQUIRE(p.ok());
  const auto markers = Markers(SunExpert());
  const Pose prayer = SunExpert().frames[markers[0]].pose;
  const Pose start = SunExpert().frames.front().pose;
  CoachEvent completed{};
  for (int i = 0; i <= 2000 && p->completed() < 1; ++i) {
    // Into the pose at 7.5 s, after the expert got there.
    const PlaybackStep step = p->Advance(i * 0.01, i * 0.01 >= 7.5 ? prayer : start);
    for (const CoachEvent& e : step.events) {
      if (e.kind == Kind::kMilestoneCompleted) completed = e;
    }
  }
  CHECK_FALSE(completed.skipped);
  CHECK(completed.hold_start_s == Approx(7.5).margin(0.011));
  CHECK(completed.time_s == Approx(8.5).margin(0.011));
}

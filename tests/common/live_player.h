// A simulated live session for the coach's tests: a player who follows the gated expert frame by
// frame, as a person copying the guide on the screen would, with the imperfections of a real
// person and real sensors: a reaction time (or a lead: moving before the expert does), natural
// deviations from each pose, sensor noise, and heading drift of every sensor; optionally the
// drift correction at every passed hold, applied as the capture agent applies it.
#pragma once

#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <deque>
#include <random>
#include <vector>

#include "emotion/drift.h"
#include "emotion/playback.h"
#include "emotion/routine.h"

namespace emotion::testing {

struct LivePlayerOptions {
  // Positive: the player copies what the expert showed this long ago. Negative: the player moves
  // this far ahead of the expert along its timeline (never past the pose the expert will wait
  // in next), leaving every milestone early.
  double reaction_s = 0.3;
  double deviation_deg = 0;  // per milestone and segment, a global rotation of up to this much
  double noise_deg = 0;      // per axis, on every sensor
  std::array<double, kSegmentCount> drift_deg_per_min{};  // about world Z, per sensor
  bool correct_drift = false;
  double max_s = 3600;
  std::uint64_t seed = 7;
  // The take whose frames the player acts out, on the expert's timeline (the expert with the
  // player's own way of holding some poses); null: the expert's.
  const Take* acted = nullptr;
};

struct LiveRun {
  Take take;  // what the agent recorded, corrections applied
  std::vector<CoachEvent> events;
  std::vector<double> wait_s;  // per milestone
  bool finished = false;
  // The last frame's heading error of every segment against the true pose, after removing
  // their median (a turn of the whole body is the player's own heading), in degrees.
  std::array<double, kSegmentCount> final_heading_error_deg{};
  HeadingCorrection correction{};  // in effect at the end
};

// Rotation of `deg` about a random axis; a horizontal one for the pelvis, whose turn about the
// vertical is the direction the player faces, not a deviation.
inline Quat RandomTilt(std::mt19937_64& rng, double max_deg, bool horizontal) {
  std::normal_distribution<double> n;
  Vec3 axis(n(rng), n(rng), horizontal ? 0.0 : n(rng));
  if (glm::length(axis) < 1e-9) axis = Vec3(1, 0, 0);
  std::uniform_real_distribution<double> u(0, max_deg);
  return AxisAngleDeg(glm::normalize(axis), u(rng));
}

inline LiveRun RunLive(const Take& expert, const Routine& routine, const LivePlayerOptions& o) {
  auto playback = GatedPlayback::Create(expert, routine);
  REQUIRE(playback.ok());
  auto marks = MilestoneFrames(expert);
  REQUIRE(marks.ok());
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> noise(0, o.noise_deg);
  const double rate = routine.rate_hz;
  LiveRun run;
  run.take.info = expert.info;
  run.take.info.player = "live";
  run.wait_s.assign(routine.milestones.size(), 0.0);
  HeadingDriftEstimator estimator(0.0);
  std::deque<std::size_t> shown;  // expert frames shown, newest last
  std::size_t frame_shown = 0;
  std::array<Quat, kSegmentCount> deviation;
  deviation.fill(Identity());
  std::uint32_t deviation_for = 0;
  Pose truth = expert.frames.front().pose;
  for (std::uint64_t i = 0; static_cast<double>(i) / rate <= o.max_s && !playback->finished();
       ++i) {
    const double t = static_cast<double>(i) / rate;
    // What the player is doing: the pose of the expert frame they follow.
    std::size_t follow = frame_shown;
    if (o.reaction_s >= 0) {
      shown.push_back(frame_shown);
      const auto lag = static_cast<std::size_t>(std::llround(o.reaction_s * rate));
      while (shown.size() > lag + 1) shown.pop_front();
      follow = shown.front();
    } else {
      const std::uint32_t next = playback->completed() + 1;
      const double limit = next <= marks->size() ? expert.frames[(*marks)[next - 1]].time_s
                                                 : expert.frames.back().time_s;
      follow = FrameAtTime(expert, std::min(playback->expert_time_s() - o.reaction_s, limit));
    }
    // A new set of natural deviations for each pose the player goes to.
    const std::uint32_t pose_no = playback->completed() + 1;
    if (pose_no != deviation_for && o.deviation_deg > 0) {
      deviation_for = pose_no;
      for (std::size_t s = 0; s < kSegmentCount; ++s)
        deviation[s] = RandomTilt(rng, o.deviation_deg, s == 0);
    }
    Pose global = ToGlobal((o.acted ? *o.acted : expert).frames[follow].pose);
    for (std::size_t s = 0; s < kSegmentCount; ++s) global[s] = deviation[s] * global[s];
    truth = ToRelative(global);
    // The sensors: drift, noise, and the correction the agent applies.
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      Quat q = RotZDeg(o.drift_deg_per_min[s] * t / 60.0) * global[s];
      if (o.noise_deg > 0) q = q * QuatFromEuler({noise(rng), noise(rng), noise(rng)});
      global[s] = glm::normalize(RotZDeg(run.correction[s]) * q);
    }
    Frame frame;
    frame.time_s = t;
    frame.pose = ToRelative(global);
    const PlaybackStep step = playback->Advance(t, frame.pose);
    frame_shown = step.expert_frame;
    for (const CoachEvent& e : step.events) {
      run.events.push_back(e);
      if (e.kind != CoachEvent::Kind::kMilestoneCompleted) continue;
      frame.milestone = e.milestone;
      run.wait_s[e.milestone - 1] = e.waited_s;
      if (e.skipped) run.take.info.skipped_milestones.push_back(e.milestone);
      if (o.correct_drift && !e.skipped) {
        std::vector<Pose> held;
        for (const Frame& f : run.take.frames) {
          if (f.time_s >= e.hold_start_s) held.push_back(f.pose);
        }
        held.push_back(frame.pose);
        const Milestone& m = routine.milestones[e.milestone - 1];
        const HeadingCorrection c =
            estimator.Update(held, expert.frames[(*marks)[e.milestone - 1]].pose, m.gate, t);
        for (std::size_t s = 0; s < kSegmentCount; ++s) run.correction[s] += c[s];
      }
    }
    run.take.frames.push_back(frame);
  }
  run.finished = playback->finished();
  // The heading error left at the end, less the body's common turn.
  const Pose measured = ToGlobal(run.take.frames.back().pose);
  const Pose real = ToGlobal(truth);
  std::array<double, kSegmentCount> heading{};
  std::vector<double> sorted;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    heading[s] = AligningHeadingDeg(real[s], measured[s]);
    sorted.push_back(heading[s]);
  }
  std::sort(sorted.begin(), sorted.end());
  const double median = 0.5 * (sorted[4] + sorted[5]);
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    run.final_heading_error_deg[s] = AngleDifferenceDeg(heading[s], median);
  }
  return run;
}

// The routine repeated `times` times over, as one routine (milestones renumbered), for long
// sessions.
inline Routine Repeated(const Routine& routine, std::size_t times) {
  Routine r = routine;
  r.milestones.clear();
  for (std::size_t k = 0; k < times; ++k) {
    for (Milestone m : routine.milestones) {
      m.number = static_cast<std::uint32_t>(r.milestones.size() + 1);
      r.milestones.push_back(m);
    }
  }
  return r;
}

}  // namespace emotion::testing

// The simulated player: a person doing the routine, for the demo and for tests. It follows the
// expert as the server's milestone events tell it: after a human delay it moves when the expert
// does (the expert's start hold, then each completed milestone's hold), into each pose with
// minimum-jerk timing, and holds it; on a calibration countdown it stands in the origin pose.
// Faults make it a less perfect player: a joint held off in chosen milestones, slower tempo,
// tremor, sensor noise, yaw drift of the sensors' world and of each sensor. Its output is sensor
// orientations, hidden mounting and heading included, so the agent's calibration path treats it
// exactly like real sensors; each frame's source time is its simulated time.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <deque>
#include <random>
#include <string>
#include <vector>

#include "capture-agent/sources/paced_thread.h"
#include "capture-agent/sources/source.h"
#include "emotion/mutex.h"
#include "emotion/routine.h"
#include "emotion/synthetic.h"

namespace emotion::agent {

struct SimOptions {
  std::string routine = "sun-salutation";
  double rate_hz = 100;
  double reaction_s = 0.4;  // from a milestone event to the first movement
  double tempo = 1.0;       // movement duration factor: 1.5 is half again as slow as the expert
  std::vector<JointFault> faults;  // JointFault::in_segments holds milestone numbers here
  double tremor_deg = 0, tremor_hz = 5;
  double noise_deg = 0;          // per axis, standard deviation, on every sensor
  double drift_deg_per_min = 0;  // heading drift of the whole sensors' world
  // Heading drift of each sensor on its own: this magnitude times a factor in [0.8, 1.2], with a
  // random sign, per sensor, drawn from the seed.
  double sensor_drift_deg_per_min = 0;
  bool random_mounting = false;  // sensors strapped on at random angles and a random world heading
  bool autonomous = false;       // play the expert's timeline without waiting for the server
  double speed = 1.0;            // simulated seconds per real second
  std::uint64_t seed = 1;
};

// Parses what follows "sim:": comma-separated options, e.g.
// "fault=upper_arm_l:25@3+4,tempo=1.3,tremor=1.5,noise=0.5,drift=2,sensor_drift=3,mount=random,
// auto,seed=7".
// A fault is segment:degrees[:axis x|y|z][@milestone+milestone...], or joint.angle:degrees[@...]
// in the routine file's words (shoulder_l.elevation:-12: the left arm 12 degrees low); without @
// it holds everywhere.
Result<SimOptions> ParseSimOptions(const std::string& rest);

class SimSource final : public Source {
 public:
  // Fails when the routine is not built in.
  static Result<std::unique_ptr<SimSource>> Create(SimOptions options);
  ~SimSource() override;

  std::string Describe() const override { return "sim"; }
  Status Start(SampleSink& sink) override;
  void Stop() override;
  void OnCoachEvent(const CoachEvent& event) override;
  double clock_speed() const override { return options_.speed; }

  // The relative pose the simulated body has at simulated time t (after the last Tick), for tests.
  Pose body_pose() const;
  // What the hidden mounting and heading are, so a test can check calibration undoes them.
  const Pose& mounting() const { return mounting_; }
  double world_heading_deg() const { return world_heading_deg_; }
  // Each sensor's own heading drift in degrees per minute, canonical order: at simulated time t
  // sensor i is turned by Rz(rate_i * t / 60) about world Z. All 0 without sensor_drift.
  const std::array<double, kSegmentCount>& sensor_drift_deg_per_min() const {
    return sensor_drift_;
  }

  // One step of the simulation at simulated time `t` (the thread calls it at rate_hz; tests may
  // drive it directly without Start). Returns the sensor orientations in canonical order.
  Pose Tick(double t);

 private:
  SimOptions options_;
  Routine routine_;
  // A recording's frames from one milestone to the next, which a move follows (relative poses).
  using Path = std::vector<Pose>;
  Pose mounting_ = IdentityPose();
  double world_heading_deg_ = 0;
  std::array<double, kSegmentCount> sensor_drift_{};
  std::mt19937_64 rng_;
  // For a routine recorded from a person (BuiltinRecording), the recording's way into each
  // milestone k (index k-1): a person copying the expert moves as the expert did, not along the
  // shortest way from pose to pose. Empty for a routine written as poses.
  std::vector<Path> paths_;

  struct Move {
    double start_t = 0;
    double duration_s = 0;
    Pose from = IdentityPose();
    Pose to = IdentityPose();
    const Path* path = nullptr;  // null: a minimum-jerk slerp from `from` to `to`
  };
  struct Pending {
    double at_t;
    Pose target;
    double duration_s;
    bool to_milestone = false;  // a move into a milestone's pose (a newer one replaces it)
    const Path* path = nullptr;
  };
  SimSource(SimOptions options, Routine routine, std::vector<Path> paths);
  Pose TargetFor(std::uint32_t milestone) const;
  // Sets off for the milestone's pose after `delay_s` (caller holds mu_).
  void HeadFor(std::uint32_t milestone, double delay_s) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Schedule(double delay_s, Pose target, double duration_s) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Insert(Pending p) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);  // keeps pending_ ordered by time
  Pose PoseAt(double t) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  mutable Mutex mu_;
  double now_t_ ABSL_GUARDED_BY(mu_) = 0;
  Move move_ ABSL_GUARDED_BY(mu_);
  std::deque<Pending> pending_ ABSL_GUARDED_BY(mu_);
  // Where to go back to after a calibration countdown.
  Pose resting_ ABSL_GUARDED_BY(mu_) = IdentityPose();
  double resting_move_s_ ABSL_GUARDED_BY(mu_) = 1.5;
  Pose body_ ABSL_GUARDED_BY(mu_) = IdentityPose();
  // Autonomous mode: when the expert reaches each milestone.
  std::vector<double> auto_reach_t_ ABSL_GUARDED_BY(mu_);
  std::size_t auto_next_ ABSL_GUARDED_BY(mu_) = 0;
  // The milestone whose pose the player is moving to or holds.
  std::uint32_t heading_for_ ABSL_GUARDED_BY(mu_) = 0;

  PacedThread player_;
};

}  // namespace emotion::agent

// The simulated player: a person doing the routine, for the demo and for tests. It waits for the
// server's milestone events, reacts after a human delay, moves into each pose with minimum-jerk
// timing and holds it; on a calibration countdown it stands in the origin pose. Faults make it a
// less perfect player: a joint held off in chosen milestones, slower tempo, tremor, sensor noise,
// yaw drift. Its output is sensor orientations, hidden mounting and heading included, so the
// agent's calibration path treats it exactly like real sensors.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "emotion/routine.h"
#include "emotion/synthetic.h"
#include "source.h"

namespace emotion::agent {

struct SimOptions {
  std::string routine = "sun-salutation";
  double rate_hz = 100;
  double reaction_s = 0.4;     // from a milestone event to the first movement
  double tempo = 1.0;          // movement duration factor: 1.5 is half again as slow as the expert
  std::vector<JointFault> faults;  // JointFault::in_segments holds milestone numbers here
  double tremor_deg = 0, tremor_hz = 5;
  double noise_deg = 0;        // per axis, standard deviation, on every sensor
  double drift_deg_per_min = 0;
  bool random_mounting = false;  // sensors strapped on at random angles and a random world heading
  bool autonomous = false;       // play the expert's timeline without waiting for the server
  double speed = 1.0;            // simulated seconds per real second
  std::uint64_t seed = 1;
};

// Parses what follows "sim:": comma-separated options, e.g.
// "fault=upper_arm_l:25@3+4,tempo=1.3,tremor=1.5,noise=0.5,drift=2,mount=random,auto,seed=7".
// A fault is segment:degrees[:axis x|y|z][@milestone+milestone...]; without @ it holds everywhere.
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

  // The relative pose the simulated body has at simulated time t (after the last Tick), for tests.
  Pose body_pose() const;
  // What the hidden mounting and heading are, so a test can check calibration undoes them.
  const Pose& mounting() const { return mounting_; }
  double world_heading_deg() const { return world_heading_deg_; }

  // One step of the simulation at simulated time `t` (the thread calls it at rate_hz; tests may
  // drive it directly without Start). Returns the sensor orientations in canonical order.
  Pose Tick(double t);

 private:
  SimOptions options_;
  Routine routine_;
  Pose mounting_ = IdentityPose();
  double world_heading_deg_ = 0;
  std::mt19937_64 rng_;

  struct Move {
    double start_t = 0;
    double duration_s = 0;
    Pose from = IdentityPose();
    Pose to = IdentityPose();
  };
  struct Pending {
    double at_t;
    Pose target;
    double duration_s;
  };
  explicit SimSource(SimOptions options, Routine routine);
  Pose TargetFor(std::uint32_t milestone) const;
  void Schedule(double delay_s, Pose target, double duration_s);
  void Insert(Pending p);  // keeps pending_ ordered by time
  Pose PoseAt(double t) const;

  mutable std::mutex mu_;
  double now_t_ = 0;
  Move move_;
  std::deque<Pending> pending_;
  Pose resting_ = IdentityPose();   // where to go back to after a calibration countdown
  double resting_move_s_ = 1.5;
  Pose body_ = IdentityPose();
  std::vector<double> auto_reach_t_;  // autonomous mode: when the expert reaches each milestone
  std::size_t auto_next_ = 0;

  std::thread thread_;
  std::mutex stop_mu_;
  std::condition_variable stop_cv_;
  bool stop_ = false;
};

}  // namespace emotion::agent

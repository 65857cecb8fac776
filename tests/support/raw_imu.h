// Raw inertial samples of a known motion, as a sensor without its own fusion (an Xsens MTw) would
// measure them on each segment of a take: the orientation increment over each frame, the velocity
// increment (the specific force, the segment's acceleration less gravity's, integrated over the
// frame, at the segment's middle) and the magnetic field, all in the sensor frame, with the noise
// and the constant gyroscope bias a MEMS sensor has. The sensor frame is the segment's, and the
// world's X is magnetic north (docs/conventions.md §12), so a filter fed these samples should
// give back the take's global orientations.
#pragma once

#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "emotion/quat.h"
#include "emotion/skeleton.h"
#include "emotion/take.h"

namespace emotion::testing {

struct RawImuSample {
  double time_s = 0;
  Quat dq = Identity();  // from the frame before to this one, in the earlier frame
  Vec3 dv{0, 0, 0};      // m/s
  Vec3 field{0, 0, 0};   // uT
};

struct RawImuNoise {
  double gyro_rad_per_s = 0.005;                      // white noise, standard deviation per sample
  Vec3 gyro_bias_rad_per_s{0.0105, -0.0087, 0.0122};  // 0.6, -0.5 and 0.7 deg/s
  double accel_m_per_s2 = 0.05;
  double field_ut = 0.5;
  unsigned seed = 7;
};

// The Earth's field where the tests pretend to be: 50 uT, dipping 65 degrees (central Europe),
// its horizontal part along world X.
inline Vec3 TestEarthField() {
  const double dip = 65 * kRadPerDeg;
  return Vec3(50 * std::cos(dip), 0, -50 * std::sin(dip));
}

// For segment `s` of every frame of `take` but the first: the samples a sensor on it measures.
inline std::vector<RawImuSample> RawImuOf(const Take& take, Segment s, const RawImuNoise& noise) {
  std::mt19937 rng(noise.seed + static_cast<unsigned>(Index(s)));
  std::normal_distribution<double> unit(0, 1);
  auto jitter = [&](double sd) { return Vec3(sd * unit(rng), sd * unit(rng), sd * unit(rng)); };
  const BodyDimensions body = BodyDimensions::ForHeight(1.75);
  std::vector<Vec3> middle;  // the segment's middle, world, each frame
  std::vector<Quat> global;
  for (const Frame& f : take.frames) {
    const Pose g = ToGlobal(f.pose);
    // A take has no root position: the pelvis is held still where it stands, so the accelerations
    // are those the turning of the segments makes (grounding each frame would add jumps).
    const BodyPoints p = ForwardKinematics(g, body, Vec3(0, 0, 1));
    middle.push_back((p.proximal[Index(s)] + p.distal[Index(s)]) / 2.0);
    global.push_back(g[Index(s)]);
  }
  const Vec3 gravity(0, 0, -9.80665);
  std::vector<RawImuSample> out;
  for (std::size_t k = 1; k < take.frames.size(); ++k) {
    const double dt = take.frames[k].time_s - take.frames[k - 1].time_s;
    RawImuSample sample;
    sample.time_s = take.frames[k].time_s;
    // The true increment, then the bias and the noise as a rotation vector added to it.
    const Quat truth = glm::conjugate(global[k - 1]) * global[k];
    const Vec3 extra = (noise.gyro_bias_rad_per_s + jitter(noise.gyro_rad_per_s)) * dt;
    const double angle = glm::length(extra);
    const Quat error = angle > 0 ? glm::angleAxis(angle, extra / angle) : Identity();
    sample.dq = glm::normalize(truth * error);
    // The acceleration by central differences (one-sided at the ends).
    const std::size_t a = k - 1, b = std::min(k + 1, take.frames.size() - 1);
    const Vec3 acceleration =
        b > k ? (middle[b] - 2.0 * middle[k] + middle[a]) / (dt * dt) : Vec3(0, 0, 0);
    const Vec3 specific_world = acceleration - gravity;
    sample.dv =
        Rotate(glm::conjugate(global[k]), specific_world) * dt + jitter(noise.accel_m_per_s2) * dt;
    sample.field = Rotate(glm::conjugate(global[k]), TestEarthField()) + jitter(noise.field_ut);
    out.push_back(sample);
  }
  return out;
}

}  // namespace emotion::testing

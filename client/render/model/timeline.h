// Looking up a take by time, and routine progress: milestone k sits at progress k / N, the take's
// start at 0, so that takes of different tempo line up for comparison.
#pragma once

#include <vector>

#include "emotion/take.h"
#include "model/view.h"

namespace emotion::render {

// The pose at time t (seconds from the take's first frame's time), slerped between the two
// frames around it and clamped to the take's ends. Requires a take with at least one frame.
Pose PoseAt(const Take& take, double t);

// Times of the milestone markers, in order (frames with milestone != 0).
std::vector<double> MilestoneTimes(const Take& take);

// Routine progress at time t in [0, 1] (1 from the last marker on); the inverse maps back.
double ProgressAt(const std::vector<double>& marker_times, double start_s, double t);
double TimeAtProgress(const std::vector<double>& marker_times, double start_s, double progress);

// Joint angle curves (view.h JointCurves) of a take with markers.
JointCurves JointAngleCurves(const Take& take);

}  // namespace emotion::render

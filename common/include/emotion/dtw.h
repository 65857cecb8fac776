// Multivariate dynamic time warping of two runs of poses (docs/coach.md, "Alignment"): one
// warping path for the whole body, local cost the weighted sum of per-body-segment geodesic
// angles between global orientations, a's turned about world Z by the heading that best aligns
// its pelvis with b's in that pair of frames (AligningHeadingDeg, docs/conventions.md §9), inside
// a Sakoe-Chiba band.
#pragma once

#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "emotion/skeleton.h"

namespace emotion {

// Orientations of consecutive frames in float, one contiguous array per body segment and
// quaternion component, so that the cost of one frame against a run of frames is a loop over
// contiguous memory. Built once per take; DTW calls then address frame ranges of it.
class OrientationSequence {
 public:
  OrientationSequence() = default;
  // `poses` are the global orientations to compare (pelvis first, canonical order).
  explicit OrientationSequence(const std::vector<Pose>& poses);
  // `frames` identity orientations, to be filled with Set().
  explicit OrientationSequence(std::size_t frames);

  std::size_t frames() const { return frames_; }
  void Set(std::size_t frame, const Pose& pose);
  // Segment s of a frame, back in double (for reporting; exact to float precision).
  Quat Get(std::size_t frame, std::size_t segment) const;
  // Component c (0 w, 1 x, 2 y, 3 z) of segment s, for every frame.
  const float* component(std::size_t segment, std::size_t c) const {
    return data_[segment][c].data();
  }

 private:
  std::size_t frames_ = 0;
  std::array<std::array<std::vector<float>, 4>, kSegmentCount> data_;
};

struct FrameRange {
  std::size_t begin = 0;  // first frame
  std::size_t end = 0;    // one past the last frame
  std::size_t size() const { return end - begin; }
};

struct DtwOptions {
  // Band half-width as a fraction of the longer range, around the straight line joining the two
  // ranges' first and last frames; widened where needed so that a path always exists. 1 or more
  // allows every cell.
  double band_fraction = 0.25;
  // At least this half-width in frames, whatever the fraction gives.
  std::size_t min_half_width = 0;
  // The last `end_hold_rows` frames of a are expected to hold b's last frame (a live player holds
  // the pose while the expert waits at the gate): the band then also covers, with the same
  // half-width, the line that runs from the first cells straight to b's last frame that many rows
  // before a's end, and along b's last frame from there. 0: the straight line alone.
  std::size_t end_hold_rows = 0;
  std::array<double, kSegmentCount> weights = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1};
  // Coarse to fine (docs/coach.md, "Coarse to fine"): the path is first found through the band
  // with both runs at 1/coarse_factor of their rate (groups of frames averaged), then at the
  // full rate only within refine_radius frames (columns of b) of the cells that coarse path
  // covers, and inside the band; when both runs have at least 4 * coarse_factor frames. 1 (the
  // default): the whole band at the full rate. 4 with a radius of 24 is several times faster on
  // wide bands and found the whole band's path on a real person's takes, but not always: on one
  // synthetic take, built by clang, it missed it by 5 degrees of the reported error
  // (docs/coach.md).
  std::size_t coarse_factor = 1;
  std::size_t refine_radius = 24;
  // Memory bound: the band is narrowed (never below what a path needs) so that it holds at most
  // this many cells, one byte each.
  std::size_t max_cells = std::size_t{1} << 26;
};

struct DtwPath {
  // (a frame, b frame) pairs relative to the ranges' begins, from (0, 0) to (na - 1, nb - 1);
  // each step moves one frame in a, in b, or in both.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> steps;
  double cost = 0;  // sum of local costs along the path, radians times weight
  // Cells whose accumulated cost was computed at the full rate: the band's, or coarse to fine the
  // corridor's (the coarse pass adds 1/coarse_factor^2 of the band to the work, not counted).
  std::size_t cells = 0;
};

// The local cost used by Align: sum over segments of weight * geodesic angle (radians) between
// frame i of a, heading-aligned to frame j of b by their pelvises, and frame j of b, in float with
// an approximation of acos good to 1e-4 rad. For alignment only; reported angles are recomputed
// in double (GeodesicAngleRad).
float LocalCost(const OrientationSequence& a, std::size_t i, const OrientationSequence& b,
                std::size_t j, const std::array<float, kSegmentCount>& weights);

// Buffers that Align reuses from one call to the next (the band's step directions and the cost
// rows), so that aligning many segments allocates and faults in memory once.
struct DtwWorkspace {
  std::vector<std::uint8_t> steps;  // only Align reads and writes these
  std::vector<float> cost, turn_cos, turn_sin;
  std::vector<double> prev, cur;
};

// Aligns range `ra` of `a` with range `rb` of `b`. Memory O(na * band) bytes for the path
// directions plus O(nb) for the cost rows; time O(na * band * weighed segments). Both ranges must
// be non-empty and inside their sequences.
// `workspace` may be null (buffers are then allocated for this call).
DtwPath Align(const OrientationSequence& a, FrameRange ra, const OrientationSequence& b,
              FrameRange rb, const DtwOptions& options, DtwWorkspace* workspace = nullptr);

}  // namespace emotion

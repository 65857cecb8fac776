#include "emotion/dtw.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace emotion {
namespace {

// acos(x) for x in [0, 1] as sqrt(1 - x) (a0 + a1 x + a2 x^2 + a3 x^3), absolute error at most
// 5e-5 rad (Abramowitz & Stegun, Handbook of Mathematical Functions, 4.4.45). Exact at x = 1.
constexpr float kAcos0 = 1.5707288f;
constexpr float kAcos1 = -0.2121144f;
constexpr float kAcos2 = 0.0742610f;
constexpr float kAcos3 = -0.0187293f;

inline float HalfAngle(float dot) {
  float d = std::abs(dot);
  d = d < 1.0f ? d : 1.0f;
  return std::sqrt(1.0f - d) * (kAcos0 + d * (kAcos1 + d * (kAcos2 + d * kAcos3)));
}

// out[j] += weight * HalfAngle(a . b[j]) for j < width: the alignment's hot loop. Compiled twice,
// for AVX2 and for plain x86-64, the loader picking the one this processor runs
// (GCC function multi-versioning); elsewhere just once.
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
void AccumulateCost(float* __restrict out, std::size_t width, float weight, float aw, float ax,
                    float ay, float az, const float* __restrict bw, const float* __restrict bx,
                    const float* __restrict by, const float* __restrict bz) {
  // HalfAngle written out: a call to it would not be inlined into the AVX2 clone.
  for (std::size_t j = 0; j < width; ++j) {
    float d = std::abs(aw * bw[j] + ax * bx[j] + ay * by[j] + az * bz[j]);
    d = d < 1.0f ? d : 1.0f;
    out[j] += weight * std::sqrt(1.0f - d) * (kAcos0 + d * (kAcos1 + d * (kAcos2 + d * kAcos3)));
  }
}

enum Step : std::uint8_t { kDiagonal = 0, kFromA = 1, kFromB = 2 };

// The band of row i: columns [lo, hi] of nb.
struct Band {
  std::size_t lo, hi;
};

std::vector<Band> MakeBands(std::size_t na, std::size_t nb, double fraction,
                            std::size_t max_cells) {
  std::vector<Band> bands(na);
  if (na == 1) {
    bands[0] = {0, nb - 1};
    return bands;
  }
  if (!(fraction > 0)) fraction = 0;  // also NaN
  if (fraction >= 1 && na * nb <= max_cells) {
    std::fill(bands.begin(), bands.end(), Band{0, nb - 1});
    return bands;
  }
  const double slope = static_cast<double>(nb - 1) / static_cast<double>(na - 1);
  const double longer = static_cast<double>(std::max(na, nb));
  double r = std::ceil(std::min(fraction, 1.0) * longer);
  // At most max_cells cells in all: na rows of at most 2 r + 1.
  r = std::min(r, std::floor((static_cast<double>(max_cells) / static_cast<double>(na) - 1) / 2));
  // Rows must overlap (lo of a row at most hi of the one before), which a half-width of
  // slope / 2 + 1 guarantees after rounding.
  r = std::max({r, std::ceil(slope / 2.0) + 1.0, 1.0});
  const double last = static_cast<double>(nb - 1);
  for (std::size_t i = 0; i < na; ++i) {
    const double c = static_cast<double>(i) * slope;
    bands[i].lo = static_cast<std::size_t>(std::max(0.0, std::ceil(c - r)));
    bands[i].hi = static_cast<std::size_t>(std::min(last, std::floor(c + r)));
  }
  bands.back().hi = nb - 1;
  return bands;
}

}  // namespace

OrientationSequence::OrientationSequence(std::size_t frames) : frames_(frames) {
  for (auto& segment : data_) {
    segment[0].assign(frames_, 1.0f);
    for (std::size_t c = 1; c < 4; ++c) segment[c].assign(frames_, 0.0f);
  }
}

OrientationSequence::OrientationSequence(const std::vector<Pose>& poses)
    : OrientationSequence(poses.size()) {
  for (std::size_t f = 0; f < frames_; ++f) Set(f, poses[f]);
}

void OrientationSequence::Set(std::size_t frame, const Pose& pose) {
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    data_[s][0][frame] = static_cast<float>(pose[s].w);
    data_[s][1][frame] = static_cast<float>(pose[s].x);
    data_[s][2][frame] = static_cast<float>(pose[s].y);
    data_[s][3][frame] = static_cast<float>(pose[s].z);
  }
}

Quat OrientationSequence::Get(std::size_t frame, std::size_t s) const {
  return Quat(data_[s][0][frame], data_[s][1][frame], data_[s][2][frame], data_[s][3][frame]);
}

float LocalCost(const OrientationSequence& a, std::size_t i, const OrientationSequence& b,
                std::size_t j, const std::array<float, kSegmentCount>& weights) {
  float cost = 0;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    if (weights[s] == 0) continue;
    float dot = 0;
    for (std::size_t c = 0; c < 4; ++c) dot += a.component(s, c)[i] * b.component(s, c)[j];
    cost += weights[s] * 2.0f * HalfAngle(dot);
  }
  return cost;
}

DtwPath Align(const OrientationSequence& a, FrameRange ra, const OrientationSequence& b,
              FrameRange rb, const DtwOptions& options, DtwWorkspace* workspace) {
  DtwWorkspace own;
  DtwWorkspace& ws = workspace != nullptr ? *workspace : own;
  const std::size_t na = ra.size(), nb = rb.size();
  assert(na > 0 && nb > 0 && ra.end <= a.frames() && rb.end <= b.frames());

  const std::vector<Band> bands = MakeBands(na, nb, options.band_fraction, options.max_cells);
  std::vector<std::size_t> row_start(na + 1, 0);
  std::size_t widest = 0;
  for (std::size_t i = 0; i < na; ++i) {
    const std::size_t w = bands[i].hi - bands[i].lo + 1;
    row_start[i + 1] = row_start[i] + w;
    widest = std::max(widest, w);
  }

  // Weighed segments only; the factor 2 of the geodesic angle folded into the weight.
  std::array<std::size_t, kSegmentCount> segs{};
  std::array<float, kSegmentCount> seg_weight{};
  std::size_t nsegs = 0;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    if (options.weights[s] > 0) {
      segs[nsegs] = s;
      seg_weight[nsegs++] = static_cast<float>(2.0 * options.weights[s]);
    }
  }

  // Every cell of the band is written before it is read: no need to clear old contents.
  std::vector<std::uint8_t>& steps = ws.steps;
  if (steps.size() < row_start[na]) steps.resize(row_start[na]);
  std::vector<float>& cost = ws.cost;
  if (cost.size() < widest) cost.resize(widest);
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // Row -1: only the virtual cell before (0, 0) is reachable, so (0, 0) starts the path.
  std::vector<double>& prev = ws.prev;
  std::vector<double>& cur = ws.cur;
  prev.assign(nb + 1, kInf);
  cur.assign(nb + 1, kInf);
  prev[0] = 0;

  for (std::size_t i = 0; i < na; ++i) {
    const Band band = bands[i];
    const std::size_t width = band.hi - band.lo + 1;
    std::fill(cost.begin(), cost.begin() + static_cast<std::ptrdiff_t>(width), 0.0f);
    for (std::size_t k = 0; k < nsegs; ++k) {
      const std::size_t s = segs[k];
      const float w = seg_weight[k];
      const std::size_t ai = ra.begin + i;
      const float aw = a.component(s, 0)[ai], ax = a.component(s, 1)[ai];
      const float ay = a.component(s, 2)[ai], az = a.component(s, 3)[ai];
      const std::size_t off = rb.begin + band.lo;
      AccumulateCost(cost.data(), width, w, aw, ax, ay, az, b.component(s, 0) + off,
                     b.component(s, 1) + off, b.component(s, 2) + off, b.component(s, 3) + off);
    }

    // prev and cur hold columns -1 .. nb-1 at indices 0 .. nb. Column lo - 1 of this row and
    // the columns the next row reads beyond this row's hi are set to infinity, so the loop
    // needs no bounds checks.
    std::uint8_t* row_steps = steps.data() + row_start[i];
    const double* up = prev.data();
    double* here = cur.data();
    double left = kInf;
    here[band.lo] = kInf;
    for (std::size_t j = band.lo; j <= band.hi; ++j) {
      const double diag = up[j], from_a = up[j + 1];
      double best = diag;
      std::uint8_t step = kDiagonal;
      if (from_a < best) {
        best = from_a;
        step = kFromA;
      }
      if (left < best) {
        best = left;
        step = kFromB;
      }
      left = best + static_cast<double>(cost[j - band.lo]);
      here[j + 1] = left;
      row_steps[j - band.lo] = step;
    }
    if (i + 1 < na) {
      for (std::size_t j = band.hi + 1; j <= bands[i + 1].hi; ++j) here[j + 1] = kInf;
    }
    std::swap(prev, cur);
  }

  DtwPath path;
  path.cost = prev[nb];
  path.steps.reserve(na + nb);
  std::size_t i = na - 1, j = nb - 1;
  for (;;) {
    path.steps.emplace_back(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j));
    if (i == 0 && j == 0) break;
    const std::uint8_t step = steps[row_start[i] + (j - bands[i].lo)];
    if (step == kDiagonal) {
      --i;
      --j;
    } else if (step == kFromA) {
      --i;
    } else {
      --j;
    }
  }
  std::reverse(path.steps.begin(), path.steps.end());
  return path;
}

}  // namespace emotion

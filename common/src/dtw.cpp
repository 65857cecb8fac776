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

// Always inlined: GCC does not inline an ordinary function into the target clones below.
[[gnu::always_inline]] inline float HalfAngle(float dot) {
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
  for (std::size_t j = 0; j < width; ++j) {
    out[j] += weight * HalfAngle(aw * bw[j] + ax * bx[j] + ay * by[j] + az * bz[j]);
  }
}

// The same for four rows at once (four frames of a against the same run of b), so that b is
// read from memory once for four rows: the loop is bound by loads, not arithmetic.
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
void AccumulateCost4(float* __restrict out, std::size_t stride, std::size_t width, float weight,
                     const float* __restrict a, const float* __restrict bw,
                     const float* __restrict bx, const float* __restrict by,
                     const float* __restrict bz) {
  // a: w, x, y, z of each of the four rows; out: four rows of `stride` floats.
  const float a0w = a[0], a0x = a[1], a0y = a[2], a0z = a[3];
  const float a1w = a[4], a1x = a[5], a1y = a[6], a1z = a[7];
  const float a2w = a[8], a2x = a[9], a2y = a[10], a2z = a[11];
  const float a3w = a[12], a3x = a[13], a3y = a[14], a3z = a[15];
  float* __restrict o0 = out;
  float* __restrict o1 = out + stride;
  float* __restrict o2 = out + 2 * stride;
  float* __restrict o3 = out + 3 * stride;
  for (std::size_t j = 0; j < width; ++j) {
    const float w = bw[j], x = bx[j], y = by[j], z = bz[j];
    o0[j] += weight * HalfAngle(a0w * w + a0x * x + a0y * y + a0z * z);
    o1[j] += weight * HalfAngle(a1w * w + a1x * x + a1y * y + a1z * z);
    o2[j] += weight * HalfAngle(a2w * w + a2x * x + a2y * y + a2z * z);
    o3[j] += weight * HalfAngle(a3w * w + a3x * x + a3y * y + a3z * z);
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
  for (std::size_t i = 0; i < na; ++i) row_start[i + 1] = row_start[i] + bands[i].hi - bands[i].lo + 1;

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
  constexpr std::size_t kBlock = 4;
  std::vector<float>& cost = ws.cost;  // kBlock rows of local costs
  std::size_t widest_block = 0;
  for (std::size_t i = 0; i < na; i += kBlock) {
    widest_block = std::max(widest_block, bands[std::min(na, i + kBlock) - 1].hi - bands[i].lo + 1);
  }
  if (cost.size() < kBlock * widest_block) cost.resize(kBlock * widest_block);
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // Row -1: only the virtual cell before (0, 0) is reachable, so (0, 0) starts the path.
  std::vector<double>& prev = ws.prev;
  std::vector<double>& cur = ws.cur;
  prev.assign(nb + 1, kInf);
  cur.assign(nb + 1, kInf);
  prev[0] = 0;

  std::size_t block_lo = 0, block_stride = 0, block_end = 0;
  for (std::size_t i = 0; i < na; ++i) {
    const Band band = bands[i];
    if (i == block_end) {
      // The local costs of rows i .. i+3 over the union of their bands.
      block_end = std::min(na, i + kBlock);
      block_lo = band.lo;
      block_stride = bands[block_end - 1].hi - block_lo + 1;
      const std::size_t rows = block_end - i;
      std::fill(cost.begin(), cost.begin() + static_cast<std::ptrdiff_t>(kBlock * block_stride), 0.0f);
      for (std::size_t k = 0; k < nsegs; ++k) {
        const std::size_t s = segs[k];
        const std::size_t off = rb.begin + block_lo;
        const float* bw = b.component(s, 0) + off;
        const float* bx = b.component(s, 1) + off;
        const float* by = b.component(s, 2) + off;
        const float* bz = b.component(s, 3) + off;
        float rows_a[4 * kBlock];
        for (std::size_t r = 0; r < rows; ++r) {
          for (std::size_t c = 0; c < 4; ++c) rows_a[4 * r + c] = a.component(s, c)[ra.begin + i + r];
        }
        if (rows == kBlock) {
          AccumulateCost4(cost.data(), block_stride, block_stride, seg_weight[k], rows_a, bw, bx, by, bz);
        } else {
          for (std::size_t r = 0; r < rows; ++r) {
            AccumulateCost(cost.data() + r * block_stride, block_stride, seg_weight[k],
                           rows_a[4 * r], rows_a[4 * r + 1], rows_a[4 * r + 2], rows_a[4 * r + 3],
                           bw, bx, by, bz);
          }
        }
      }
    }
    // Blocks start at multiples of kBlock.
    const float* row_cost = cost.data() + (i % kBlock) * block_stride + (band.lo - block_lo);

    // prev and cur hold columns -1 .. nb-1 at indices 0 .. nb. Column lo - 1 of this row and
    // the columns the next row reads beyond this row's hi are set to infinity, so the loop
    // needs no bounds checks.
    std::uint8_t* row_steps = steps.data() + row_start[i];
    const double* up = prev.data();
    double* here = cur.data();
    double left = kInf;
    here[band.lo] = kInf;
    for (std::size_t j = band.lo; j <= band.hi; ++j) {
      // Written as selects, not branches: which step wins is data-dependent and mispredicts.
      const double diag = up[j], from_a = up[j + 1];
      const bool a_wins = from_a < diag;
      double best = a_wins ? from_a : diag;
      std::uint8_t step = a_wins ? kFromA : kDiagonal;
      const bool b_wins = left < best;
      best = b_wins ? left : best;
      step = b_wins ? static_cast<std::uint8_t>(kFromB) : step;
      left = best + static_cast<double>(row_cost[j - band.lo]);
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

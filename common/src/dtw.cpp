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

constexpr std::size_t kBlock = 4;  // rows of local costs computed together

// The heading alignment of four rows (four frames of a) against a run of b, by the pelvis: for
// each cell, cos and sin of half the turn about world Z that best aligns a's pelvis with b's
// (AligningHeadingDeg in closed form: they are <a, b> and <k a, b> over their norm), and the
// pelvis's own cost, which is that norm's angle: the first cost written to `out`. Reading b once
// for four rows: the loop is bound by loads, not arithmetic. Compiled twice, for AVX2 and for plain
// x86-64, the loader picking the one this processor runs (GCC function multi-versioning); elsewhere
// just once.
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
void PelvisAlignment4(float* __restrict out, float* __restrict turn_cos, float* __restrict turn_sin,
                      std::size_t stride, std::size_t width, float weight, const float* __restrict a,
                      const float* __restrict bw, const float* __restrict bx,
                      const float* __restrict by, const float* __restrict bz) {
  // Row by row: the pelvis is one segment of ten, and b's run stays in the L1 cache.
  for (std::size_t r = 0; r < kBlock; ++r) {
    const float aw = a[4 * r], ax = a[4 * r + 1], ay = a[4 * r + 2], az = a[4 * r + 3];
    float* __restrict o = out + r * stride;
    float* __restrict c = turn_cos + r * stride;
    float* __restrict sn = turn_sin + r * stride;
    for (std::size_t j = 0; j < width; ++j) {
      const float dot = aw * bw[j] + ax * bx[j] + ay * by[j] + az * bz[j];
      const float kdot = -az * bw[j] - ay * bx[j] + ax * by[j] + aw * bz[j];
      const float squared = dot * dot + kdot * kdot;
      const float inv = 1.0f / std::sqrt(squared + 1e-30f);
      // Without any turn that aligns better than another (both dot products 0): no turn.
      c[j] = squared > 1e-24f ? dot * inv : 1.0f;
      sn[j] = kdot * inv;
      o[j] = weight * HalfAngle(squared * inv);
    }
  }
}

// out += weight * HalfAngle(<Rz a, b[j]>) for one non-root segment, Rz the pelvis's aligning turn
// of the cell: <Rz a, b> = cos <a, b> + sin <k a, b>.
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
void AlignedCost4(float* __restrict out, const float* __restrict turn_cos,
                  const float* __restrict turn_sin, std::size_t stride, std::size_t width,
                  float weight, const float* __restrict a, const float* __restrict bw,
                  const float* __restrict bx, const float* __restrict by,
                  const float* __restrict bz) {
  for (std::size_t j = 0; j < width; ++j) {
    const float w = bw[j], x = bx[j], y = by[j], z = bz[j];
#pragma GCC unroll 4
    for (std::size_t r = 0; r < kBlock; ++r) {
      const float aw = a[4 * r], ax = a[4 * r + 1], ay = a[4 * r + 2], az = a[4 * r + 3];
      const float dot = aw * w + ax * x + ay * y + az * z;
      const float kdot = -az * w - ay * x + ax * y + aw * z;
      out[r * stride + j] +=
          weight * HalfAngle(turn_cos[r * stride + j] * dot + turn_sin[r * stride + j] * kdot);
    }
  }
}

enum Step : std::uint8_t { kDiagonal = 0, kFromA = 1, kFromB = 2 };

// The band of row i: columns [lo, hi] of nb.
struct Band {
  std::size_t lo, hi;
};

std::vector<Band> MakeBands(std::size_t na, std::size_t nb, const DtwOptions& options) {
  std::vector<Band> bands(na);
  if (na == 1) {
    bands[0] = {0, nb - 1};
    return bands;
  }
  double fraction = options.band_fraction;
  if (!(fraction > 0)) fraction = 0;  // also NaN
  if (fraction >= 1 && na * nb <= options.max_cells) {
    std::fill(bands.begin(), bands.end(), Band{0, nb - 1});
    return bands;
  }
  const double last = static_cast<double>(nb - 1);
  const double slope = last / static_cast<double>(na - 1);
  const double longer = static_cast<double>(std::max(na, nb));
  const double cells_per_row = static_cast<double>(options.max_cells) / static_cast<double>(na);
  // The second centre line: straight to b's last frame at row `knee`, then along it. Where the two
  // lines are furthest apart (row knee) they are hold * slope apart: a row's band spans that too.
  std::size_t hold = std::min(options.end_hold_rows, na - 1);
  double knee = 0, knee_slope = 0, spread = 0, needed = 0;
  for (;;) {
    knee = static_cast<double>(na - 1 - hold);
    knee_slope = knee > 0 ? last / knee : 0.0;
    // Rows must overlap (lo of a row at most hi of the one before), which a half-width of the
    // steepest slope / 2 + 1 guarantees after rounding.
    needed = std::ceil(std::max(slope, knee_slope) / 2.0) + 1.0;
    spread = static_cast<double>(hold) * slope;
    // Within max_cells even at the narrowest, or else the straight line alone.
    if (hold == 0 || (cells_per_row - 1.0 - spread) / 2.0 >= needed) break;
    hold = 0;
  }
  double r = std::max(std::ceil(std::min(fraction, 1.0) * longer),
                      static_cast<double>(options.min_half_width));
  r = std::min(r, std::floor((cells_per_row - 1.0 - spread) / 2.0));
  r = std::max(r, needed);
  for (std::size_t i = 0; i < na; ++i) {
    const double row = static_cast<double>(i);
    double lo_c = row * slope, hi_c = lo_c;
    if (hold > 0) {
      const double c2 = row >= knee ? last : row * knee_slope;
      lo_c = std::min(lo_c, c2);
      hi_c = std::max(hi_c, c2);
    }
    bands[i].lo = static_cast<std::size_t>(std::max(0.0, std::ceil(lo_c - r)));
    bands[i].hi = static_cast<std::size_t>(std::min(last, std::floor(hi_c + r)));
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
  auto dots = [&](std::size_t s) {
    const float aw = a.component(s, 0)[i], ax = a.component(s, 1)[i];
    const float ay = a.component(s, 2)[i], az = a.component(s, 3)[i];
    const float w = b.component(s, 0)[j], x = b.component(s, 1)[j];
    const float y = b.component(s, 2)[j], z = b.component(s, 3)[j];
    return std::pair<float, float>(aw * w + ax * x + ay * y + az * z,
                                   -az * w - ay * x + ax * y + aw * z);
  };
  const auto [pd, pk] = dots(0);
  const float norm = std::sqrt(pd * pd + pk * pk);
  const float c = norm > 1e-12f ? pd / norm : 1.0f, sn = norm > 1e-12f ? pk / norm : 0.0f;
  float cost = weights[0] * 2.0f * HalfAngle(norm);
  for (std::size_t s = 1; s < kSegmentCount; ++s) {
    if (weights[s] == 0) continue;
    const auto [d, k] = dots(s);
    cost += weights[s] * 2.0f * HalfAngle(c * d + sn * k);
  }
  return cost;
}

namespace {

// The optimal path through the cells of `bands` (one per row of ra; lo and hi never decrease
// from a row to the next, consecutive rows overlap or touch, the first starts at column 0 and
// the last ends at nb - 1).
DtwPath AlignInBands(const OrientationSequence& a, FrameRange ra, const OrientationSequence& b,
                     FrameRange rb, const std::vector<Band>& bands, const DtwOptions& options,
                     DtwWorkspace& ws) {
  const std::size_t na = ra.size(), nb = rb.size();
  std::vector<std::size_t> row_start(na + 1, 0);
  for (std::size_t i = 0; i < na; ++i)
    row_start[i + 1] = row_start[i] + bands[i].hi - bands[i].lo + 1;

  // Weighed segments other than the pelvis, which is always used for the heading; the factor 2
  // of the geodesic angle folded into the weight.
  std::array<std::size_t, kSegmentCount> segs{};
  std::array<float, kSegmentCount> seg_weight{};
  std::size_t nsegs = 0;
  for (std::size_t s = 1; s < kSegmentCount; ++s) {
    if (options.weights[s] > 0) {
      segs[nsegs] = s;
      seg_weight[nsegs++] = static_cast<float>(2.0 * options.weights[s]);
    }
  }
  const float pelvis_weight =
      options.weights[0] > 0 ? static_cast<float>(2.0 * options.weights[0]) : 0.0f;

  // Every cell of the band is written before it is read: no need to clear old contents.
  std::vector<std::uint8_t>& steps = ws.steps;
  if (steps.size() < row_start[na]) steps.resize(row_start[na]);
  std::size_t widest_block = 0;
  for (std::size_t i = 0; i < na; i += kBlock) {
    widest_block = std::max(widest_block, bands[std::min(na, i + kBlock) - 1].hi - bands[i].lo + 1);
  }
  for (std::vector<float>* buffer : {&ws.cost, &ws.turn_cos, &ws.turn_sin}) {
    if (buffer->size() < kBlock * widest_block) buffer->resize(kBlock * widest_block);
  }
  std::vector<float>& cost = ws.cost;  // kBlock rows of local costs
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
      // The local costs of rows i .. i+3 over the union of their bands. A last block of fewer
      // rows repeats its last row; those rows' costs are not read.
      block_end = std::min(na, i + kBlock);
      block_lo = band.lo;
      block_stride = bands[block_end - 1].hi - block_lo + 1;
      const std::size_t rows = block_end - i;
      auto rows_of = [&](std::size_t s, float* out) {
        for (std::size_t r = 0; r < kBlock; ++r) {
          const std::size_t frame = ra.begin + i + std::min(r, rows - 1);
          for (std::size_t c = 0; c < 4; ++c) out[4 * r + c] = a.component(s, c)[frame];
        }
      };
      const std::size_t off = rb.begin + block_lo;
      float rows_a[4 * kBlock];
      rows_of(0, rows_a);
      PelvisAlignment4(cost.data(), ws.turn_cos.data(), ws.turn_sin.data(), block_stride,
                       block_stride, pelvis_weight, rows_a, b.component(0, 0) + off,
                       b.component(0, 1) + off, b.component(0, 2) + off, b.component(0, 3) + off);
      for (std::size_t k = 0; k < nsegs; ++k) {
        const std::size_t s = segs[k];
        rows_of(s, rows_a);
        AlignedCost4(cost.data(), ws.turn_cos.data(), ws.turn_sin.data(), block_stride,
                     block_stride, seg_weight[k], rows_a, b.component(s, 0) + off,
                     b.component(s, 1) + off, b.component(s, 2) + off, b.component(s, 3) + off);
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
  path.cells = row_start[na];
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

// Range r of s in groups of `factor` consecutive frames (the last group may be shorter), each
// group's orientation per body segment the normalised sum of its frames' (signs chosen to agree
// with the group's first frame): a quaternion mean, good for the small spread within a group.
OrientationSequence Coarsened(const OrientationSequence& s, FrameRange r, std::size_t factor) {
  const std::size_t groups = (r.size() + factor - 1) / factor;
  OrientationSequence out(groups);
  Pose pose;
  for (std::size_t g = 0; g < groups; ++g) {
    const std::size_t begin = r.begin + g * factor, end = std::min(r.end, begin + factor);
    for (std::size_t seg = 0; seg < kSegmentCount; ++seg) {
      const Quat first = s.Get(begin, seg);
      Quat sum(0, 0, 0, 0);
      for (std::size_t f = begin; f < end; ++f) {
        const Quat q = s.Get(f, seg);
        sum += glm::dot(q, first) < 0 ? -q : q;
      }
      pose[seg] = glm::normalize(sum);
    }
    out.Set(g, pose);
  }
  return out;
}

// The cells within `radius` columns of the fine cells that a coarse path's cells cover (each
// coarse cell is factor x factor fine ones), inside `limit`. Empty if that corridor is not a
// band a path can cross (it would leave `limit` somewhere).
std::vector<Band> Corridor(const DtwPath& coarse, std::size_t factor, std::size_t radius,
                           const std::vector<Band>& limit, std::size_t nb) {
  const std::size_t na = limit.size();
  std::vector<Band> bands(na, Band{nb, 0});
  for (const auto& [ci, cj] : coarse.steps) {
    const std::size_t lo_col = std::size_t{cj} * factor;
    const std::size_t hi_col = std::min(nb, lo_col + factor) - 1;
    const std::size_t lo = lo_col > radius ? lo_col - radius : 0;
    const std::size_t hi = std::min(nb - 1, hi_col + radius);
    for (std::size_t i = std::size_t{ci} * factor; i < std::min(na, (std::size_t{ci} + 1) * factor);
         ++i) {
      bands[i].lo = std::min(bands[i].lo, lo);
      bands[i].hi = std::max(bands[i].hi, hi);
    }
  }
  for (std::size_t i = 0; i < na; ++i) {
    bands[i].lo = std::max(bands[i].lo, limit[i].lo);
    bands[i].hi = std::min(bands[i].hi, limit[i].hi);
    const bool connects =
        i == 0 || (bands[i].lo >= bands[i - 1].lo && bands[i].hi >= bands[i - 1].hi &&
                   bands[i].lo <= bands[i - 1].hi + 1);
    if (bands[i].lo > bands[i].hi || !connects) return {};
  }
  if (bands.front().lo != 0 || bands.back().hi != nb - 1) return {};
  return bands;
}

std::size_t Cells(const std::vector<Band>& bands) {
  std::size_t cells = 0;
  for (const Band& band : bands) cells += band.hi - band.lo + 1;
  return cells;
}

}  // namespace

DtwPath Align(const OrientationSequence& a, FrameRange ra, const OrientationSequence& b,
              FrameRange rb, const DtwOptions& options, DtwWorkspace* workspace) {
  DtwWorkspace own;
  DtwWorkspace& ws = workspace != nullptr ? *workspace : own;
  const std::size_t na = ra.size(), nb = rb.size();
  assert(na > 0 && nb > 0 && ra.end <= a.frames() && rb.end <= b.frames());
  std::vector<Band> bands = MakeBands(na, nb, options);

  const std::size_t factor = options.coarse_factor;
  if (factor > 1 && na >= 4 * factor && nb >= 4 * factor) {
    // Coarse to fine: the path through the band at 1/factor of the rate, then the full rate
    // within refine_radius of where it went. Worth it when the band is much wider than that.
    DtwOptions coarse_options = options;
    // One coarse level only: a second (1/16 of the rate) made the worst case 15% faster but
    // missed a real person's path by 0.08% of its cost (dtw_test.cpp).
    coarse_options.coarse_factor = 1;
    coarse_options.min_half_width = (options.min_half_width + factor - 1) / factor;
    coarse_options.end_hold_rows = (options.end_hold_rows + factor / 2) / factor;
    const OrientationSequence ca = Coarsened(a, ra, factor), cb = Coarsened(b, rb, factor);
    const FrameRange cra{0, ca.frames()}, crb{0, cb.frames()};
    const DtwPath coarse = AlignInBands(
        ca, cra, cb, crb, MakeBands(cra.size(), crb.size(), coarse_options), coarse_options, ws);
    std::vector<Band> corridor = Corridor(coarse, factor, options.refine_radius, bands, nb);
    if (!corridor.empty() && Cells(corridor) < Cells(bands)) bands = std::move(corridor);
  }
  return AlignInBands(a, ra, b, rb, bands, options, ws);
}

}  // namespace emotion

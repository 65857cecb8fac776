// Offline feedback: a finished player take against the expert take, per segment between
// milestones: pose, timing, smoothness, and the body segments that were off (docs/coach.md).
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "emotion/correction.h"
#include "emotion/dtw.h"
#include "emotion/routine.h"

namespace emotion {

struct FeedbackOptions {
  // Sakoe-Chiba band half-width as a fraction of the longer of the two segment lengths, around
  // the line joining both segments' ends; widened where needed so a path always exists, and
  // narrowed to at most 2^26 cells per segment (DtwOptions in dtw.h).
  double band_fraction = 0.25;
  // The band's half-width is at least this long: a live player who leaves a pose before the
  // expert does, or arrives late, is off the straight line by that much. In live takes the band
  // also covers the line on which the player keeps the expert's clock and then holds the pose
  // while the expert waits (wait_s).
  double band_min_s = 2.0;
  // The alignment coarse to fine (DtwOptions::coarse_factor, refine_radius): the path at
  // 1/coarse_factor of the rate first, then at the full rate within refine_radius frames of it.
  // 1, the default, aligns through the whole band at the full rate: coarse to fine is faster but
  // can miss the best path (DtwOptions).
  std::size_t coarse_factor = DtwOptions{}.coarse_factor;
  std::size_t refine_radius = DtwOptions{}.refine_radius;
  // Smoothness: the cut-off of the zero-phase low-pass filter applied to every orientation before
  // its angular speed is taken (docs/coach.md, "Smoothness"); 0 takes the speed from frame to
  // frame, unfiltered.
  double speed_cutoff_hz = 3.0;
  std::array<double, kSegmentCount> weights = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1};
  // Seconds the expert waited at the gate for each milestone k (index k-1); empty if unknown.
  std::vector<double> wait_s;
  // Seconds the gate made the player hold milestone k (index k-1: the routine milestone's
  // GateConfig::hold_s). In a live session the player's segment k ends when the gate completes,
  // so it includes this hold, which is no fault of the player's: the timing score leaves out
  // min(wait_s, gate_hold_s). Empty: nothing is left out.
  std::vector<double> gate_hold_s;
  // The tolerance the gate had in effect when milestone k completed (index k-1), the policy's
  // widening included; reported, not scored. Empty: not known.
  std::vector<double> gate_tolerance_deg;
  std::size_t worst_bones = 3;  // how many body segments to name per segment
  // Longer takes are refused: memory is about 250 bytes a frame for each take (2.8 hours of a
  // 100 Hz take at the default).
  std::size_t max_frames = 1'000'000;
};

struct BoneFeedback {
  double geodesic_deg = 0;  // mean along the warping path, heading-aligned global orientation
  double error_deg = 0;     // the same of SegmentErrorDeg (gate.h: the twist weighed): scored
  double euler_deg = 0;     // the seed's metric: mean |d yaw|, |d pitch|, |d roll| of relative
  double player_sparc = 0, expert_sparc = 0;
  double player_ldlj = 0, expert_ldlj = 0;
};

struct SegmentFeedback {
  std::uint32_t index = 0;  // k: from milestone k-1 (start) to milestone k
  double expert_start_s = 0, expert_end_s = 0;
  double player_start_s = 0, player_end_s = 0;
  struct {
    // Weighted means over the body segments; error_deg is the cubic mean of their error_deg, the
    // one the score uses (docs/coach.md, "Scores").
    double euler_deg = 0, geodesic_deg = 0, error_deg = 0, score = 0;
  } pose;
  struct {
    double tempo_ratio = 1, wait_s = 0, score = 0;
  } timing;
  struct {
    double player_sparc = 0, expert_sparc = 0, player_ldlj = 0, expert_ldlj = 0, score = 0;
  } smoothness;
  double score = 0;  // combined
  std::array<BoneFeedback, kSegmentCount> bones{};
  std::vector<Segment> worst_bones;  // worst first
  // The player did not hold milestone k: the gate's policy let them go on (the take's
  // skipped_milestones).
  bool skipped = false;
  double gate_tolerance_deg = 0;  // options.gate_tolerance_deg[k-1]; NaN when not known
  // The weighed joints off by at least kDeviationDeg as the player reached milestone k, averaged
  // over the player's hold at the gate (a live take: options.wait_s and gate_hold_s) or else
  // along the warping path over the expert's last half second of the segment; largest first, at
  // most three: what the report says in words ("left arm 12 degrees low").
  std::vector<JointDeviation> deviations;
};

// The least deviation of a joint angle named in SegmentFeedback::deviations.
inline constexpr double kDeviationDeg = 5.0;

struct Feedback {
  struct {
    double score = 0, pose_score = 0, timing_score = 0, smoothness_score = 0;
  } overall;
  std::uint32_t worst_segment = 0;
  std::vector<SegmentFeedback> segments;
};

// Fails with a clear message for takes whose milestone counts differ, milestones out of order,
// empty takes, frames with invalid values (named by take and frame), takes of different
// routines, or invalid options. Values that are undefined (the smoothness of a body segment
// that does not move) are NaN; FeedbackToJson writes them as null. Thread-safe: calls on several
// threads at once share nothing (SPARC keeps scratch buffers per thread).
Result<Feedback> ComputeFeedback(const Take& expert, const Take& player,
                                 const FeedbackOptions& options = {});

// JSON with the shape documented in docs/coach.md; a readable table for the terminal.
std::string FeedbackToJson(const Feedback& feedback);
std::string FeedbackTable(const Feedback& feedback);
// `text` as a quoted JSON string: quotes, backslashes and control characters escaped (RFC 8259
// §7); other bytes, UTF-8 included, as they are.
std::string JsonString(std::string_view text);

// Smoothness of a speed profile sampled at rate_hz (docs/coach.md cites the definitions). Both
// are NaN for profiles that are too short (SPARC: 2 samples, LDLJ: 3), not finite, or all zero.
double Sparc(const std::vector<double>& speed, double rate_hz);
double Ldlj(const std::vector<double>& speed, double rate_hz);

}  // namespace emotion

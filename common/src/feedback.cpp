// Offline feedback. Definitions and score mappings: docs/coach.md, "Feedback".
#include "emotion/feedback.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <string>

#include "emotion/dtw.h"
#include "emotion/gate.h"

namespace emotion {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Score mappings (docs/coach.md, "Scores"): 50 points at these values.
constexpr double kPoseHalfScoreDeg = 15.0;     // mean geodesic error of a body segment
constexpr double kTempoHalfScoreRatio = 1.5;   // player duration / expert duration, or inverse
constexpr double kSmoothnessScaleSparc = 3.0;  // SPARC deficit for 100 e^-1 points
// A body segment whose expert rotates less than this in a routine segment does not move there;
// its smoothness is not rated (the SPARC of a still segment is that of its sensor noise).
constexpr double kMovingDeg = 10.0;
constexpr double kPoseShare = 0.5, kTimingShare = 0.25, kSmoothnessShare = 0.25;

// One take, prepared once: per frame the heading-normalised global pose in float (for the
// alignment and, back in double, the pose error), and per body segment the angular speed of its
// global orientation between consecutive frames (what a gyroscope sees), in rad/s.
struct PreparedTake {
  const Take* take = nullptr;
  OrientationSequence sequence;
  std::array<std::vector<double>, kSegmentCount> speed;  // frames - 1 values
  std::vector<double> time_s;
  std::vector<std::size_t> milestones;
  double rate_hz = 100;
};

Result<PreparedTake> Prepare(const Take& take, const char* which, std::size_t max_frames) {
  const std::string where = std::string(which) + " take";
  if (take.frames.empty()) return Status::InvalidArgument("the " + where + " has no frames");
  if (take.frames.size() > max_frames) {
    return Status::InvalidArgument("the " + where + " has " + std::to_string(take.frames.size()) +
                                   " frames; feedback takes at most " + std::to_string(max_frames));
  }
  if (Status s = ValidateInfo(take.info); !s.ok()) return s.WithContext(where);
  auto milestones = MilestoneFrames(take);
  if (!milestones.ok()) return milestones.status().WithContext(where);

  PreparedTake p;
  p.take = &take;
  p.milestones = std::move(milestones.value());
  p.rate_hz = take.info.rate_hz;
  const std::size_t n = take.frames.size();
  p.sequence = OrientationSequence(n);
  p.time_s.resize(n);
  for (auto& s : p.speed) s.resize(n - 1);
  Pose previous_global{};
  double previous_time = 0;
  for (std::size_t f = 0; f < n; ++f) {
    Frame frame = take.frames[f];
    if (Status s = ValidateFrame(frame, previous_time); !s.ok()) {
      return s.WithContext(where + ": frame " + std::to_string(f));
    }
    previous_time = frame.time_s;
    p.time_s[f] = frame.time_s;
    const Pose global = ToGlobal(frame.pose);
    p.sequence.Set(f, HeadingNormalisedGlobal(frame.pose));
    if (f > 0) {
      const double dt = p.time_s[f] - p.time_s[f - 1];
      const double step = dt > 0 ? dt : 1.0 / p.rate_hz;
      for (Segment s : kAllSegments) {
        p.speed[Index(s)][f - 1] = GeodesicAngleRad(previous_global[Index(s)], global[Index(s)]) / step;
      }
    }
    previous_global = global;
  }
  return p;
}

// The seed's metric compares Euler angles of relative orientations; the pelvis's is taken with
// its heading removed, so that the direction the player faces does not count.
std::array<EulerDeg, kSegmentCount> SeedEuler(const PreparedTake& p, std::size_t frame) {
  std::array<EulerDeg, kSegmentCount> e;
  const Pose& relative = p.take->frames[frame].pose;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    e[s] = EulerFromQuat(s == Index(Segment::kPelvis) ? p.sequence.Get(frame, s) : relative[s]);
  }
  return e;
}

// Frames of routine segment k (1-based): milestone k-1 (the first frame for k = 1) to milestone
// k inclusive; the whole take when it has no milestones.
FrameRange SegmentRange(const PreparedTake& p, std::size_t k) {
  if (p.milestones.empty()) return {0, p.time_s.size()};
  const std::size_t begin = k == 1 ? 0 : p.milestones[k - 2];
  return {begin, p.milestones[k - 1] + 1};
}

double HalfScore(double x, double half) { return 100.0 / (1.0 + (x / half) * (x / half)); }

double PoseScore(double geodesic_deg) { return HalfScore(geodesic_deg, kPoseHalfScoreDeg); }

double TimingScore(double tempo_ratio) {
  if (!std::isfinite(tempo_ratio) || tempo_ratio <= 0) return 0.0;
  return HalfScore(std::log(tempo_ratio), std::log(kTempoHalfScoreRatio));
}

double SmoothnessScore(double player_sparc, double expert_sparc) {
  if (!std::isfinite(player_sparc) || !std::isfinite(expert_sparc)) return 100.0;
  const double deficit = std::max(0.0, expert_sparc - player_sparc);
  return 100.0 * std::exp(-deficit / kSmoothnessScaleSparc);
}

std::vector<double> Slice(const std::vector<double>& speed, FrameRange r) {
  // Speeds between consecutive frames of the range: r.size() - 1 values.
  if (r.size() < 2) return {};
  return {speed.begin() + static_cast<std::ptrdiff_t>(r.begin),
          speed.begin() + static_cast<std::ptrdiff_t>(r.end - 1)};
}

// Mean of the finite values, NaN if there are none.
double FiniteMean(const std::vector<double>& v) {
  double sum = 0;
  std::size_t n = 0;
  for (double x : v) {
    if (std::isfinite(x)) {
      sum += x;
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<double>(n) : kNaN;
}

// Pose per body segment along the warping path, and the segment's weighted means and score.
void RatePose(SegmentFeedback& seg, const DtwPath& path, const PreparedTake& expert, FrameRange re,
              const PreparedTake& player, FrameRange rp, const FeedbackOptions& options,
              double weight_sum) {
  std::array<double, kSegmentCount> geodesic{}, euler{};
  for (const auto& [pi, ei] : path.steps) {
    const std::size_t pf = rp.begin + pi, ef = re.begin + ei;
    const auto pe = SeedEuler(player, pf);
    const auto ee = SeedEuler(expert, ef);
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      // In double from the float orientations: exact to float precision.
      geodesic[s] += GeodesicAngleDeg(expert.sequence.Get(ef, s), player.sequence.Get(pf, s));
      euler[s] += (std::abs(AngleDifferenceDeg(pe[s].yaw, ee[s].yaw)) +
                   std::abs(AngleDifferenceDeg(pe[s].pitch, ee[s].pitch)) +
                   std::abs(AngleDifferenceDeg(pe[s].roll, ee[s].roll))) / 3.0;
    }
  }
  const double steps = static_cast<double>(path.steps.size());
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    BoneFeedback& b = seg.bones[i];
    b.geodesic_deg = geodesic[i] / steps;
    b.euler_deg = euler[i] / steps;
    const double w = options.weights[i] / weight_sum;
    seg.pose.geodesic_deg += w * b.geodesic_deg;
    seg.pose.euler_deg += w * b.euler_deg;
    seg.pose.score += w * PoseScore(b.geodesic_deg);
  }

  std::vector<Segment> order;
  for (Segment s : kAllSegments) {
    if (options.weights[Index(s)] > 0) order.push_back(s);
  }
  std::stable_sort(order.begin(), order.end(), [&](Segment a, Segment b) {
    return seg.bones[Index(a)].geodesic_deg > seg.bones[Index(b)].geodesic_deg;
  });
  order.resize(std::min(order.size(), options.worst_bones));
  seg.worst_bones = std::move(order);
}

// SPARC and LDLJ of every body segment that moves, and the segment's means and score.
void RateSmoothness(SegmentFeedback& seg, const PreparedTake& expert, FrameRange re,
                    const PreparedTake& player, FrameRange rp, const FeedbackOptions& options) {
  std::vector<double> p_sparc, e_sparc, p_ldlj, e_ldlj, scores;
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    BoneFeedback& b = seg.bones[i];
    b.player_sparc = b.expert_sparc = b.player_ldlj = b.expert_ldlj = kNaN;
    const std::vector<double> es = Slice(expert.speed[i], re);
    const double expert_travel_deg =
        std::accumulate(es.begin(), es.end(), 0.0) / expert.rate_hz * kDegPerRad;
    if (!(options.weights[i] > 0) || expert_travel_deg < kMovingDeg) continue;
    const std::vector<double> ps = Slice(player.speed[i], rp);
    b.player_sparc = Sparc(ps, player.rate_hz);
    b.expert_sparc = Sparc(es, expert.rate_hz);
    b.player_ldlj = Ldlj(ps, player.rate_hz);
    b.expert_ldlj = Ldlj(es, expert.rate_hz);
    p_sparc.push_back(b.player_sparc);
    e_sparc.push_back(b.expert_sparc);
    p_ldlj.push_back(b.player_ldlj);
    e_ldlj.push_back(b.expert_ldlj);
    scores.push_back(SmoothnessScore(b.player_sparc, b.expert_sparc));
  }
  seg.smoothness.player_sparc = FiniteMean(p_sparc);
  seg.smoothness.expert_sparc = FiniteMean(e_sparc);
  seg.smoothness.player_ldlj = FiniteMean(p_ldlj);
  seg.smoothness.expert_ldlj = FiniteMean(e_ldlj);
  seg.smoothness.score = scores.empty() ? 100.0 : FiniteMean(scores);
}

// Tempo ratio, the wait at the gate, and the timing score (docs/coach.md, "Timing").
void RateTiming(SegmentFeedback& seg, std::uint32_t k, const FeedbackOptions& options) {
  const double expert_s = seg.expert_end_s - seg.expert_start_s;
  const double player_s = seg.player_end_s - seg.player_start_s;
  seg.timing.tempo_ratio = expert_s > 0 ? player_s / expert_s : (player_s > 0 ? kNaN : 1.0);
  if (k - 1 < options.wait_s.size() && std::isfinite(options.wait_s[k - 1])) {
    seg.timing.wait_s = std::max(0.0, options.wait_s[k - 1]);
  }
  double required_hold_s = 0;
  if (k - 1 < options.gate_hold_s.size() && std::isfinite(options.gate_hold_s[k - 1])) {
    required_hold_s = std::clamp(options.gate_hold_s[k - 1], 0.0, seg.timing.wait_s);
  }
  const double scored_s = std::max(0.0, player_s - required_hold_s);
  seg.timing.score = TimingScore(expert_s > 0 ? scored_s / expert_s : seg.timing.tempo_ratio);
}

SegmentFeedback RateSegment(std::uint32_t k, const PreparedTake& expert, const PreparedTake& player,
                            const FeedbackOptions& options, double weight_sum,
                            DtwWorkspace& workspace) {
  const FrameRange re = SegmentRange(expert, k);
  const FrameRange rp = SegmentRange(player, k);
  SegmentFeedback seg;
  seg.index = k;
  seg.expert_start_s = expert.time_s[re.begin];
  seg.expert_end_s = expert.time_s[re.end - 1];
  seg.player_start_s = player.time_s[rp.begin];
  seg.player_end_s = player.time_s[rp.end - 1];

  DtwOptions dtw;
  dtw.band_fraction = options.band_fraction;
  dtw.weights = options.weights;
  const DtwPath path = Align(player.sequence, rp, expert.sequence, re, dtw, &workspace);
  RatePose(seg, path, expert, re, player, rp, options, weight_sum);
  RateSmoothness(seg, expert, re, player, rp, options);
  RateTiming(seg, k, options);
  seg.score = kPoseShare * seg.pose.score + kTimingShare * seg.timing.score +
              kSmoothnessShare * seg.smoothness.score;
  return seg;
}

}  // namespace

Result<Feedback> ComputeFeedback(const Take& expert_take, const Take& player_take,
                                 const FeedbackOptions& options) {
  double weight_sum = 0;
  for (Segment s : kAllSegments) {
    const double w = options.weights[Index(s)];
    if (!std::isfinite(w) || w < 0) {
      return Status::InvalidArgument("weight of " + std::string(SegmentName(s)) + " is " +
                                     std::to_string(w) + "; weights must be finite and >= 0");
    }
    weight_sum += w;
  }
  if (!(weight_sum > 0)) return Status::InvalidArgument("every body segment has weight 0");
  if (!expert_take.info.routine.empty() && !player_take.info.routine.empty() &&
      expert_take.info.routine != player_take.info.routine) {
    return Status::InvalidArgument("the player take is of routine '" + player_take.info.routine +
                                   "', the expert take of '" + expert_take.info.routine + "'");
  }
  auto expert = Prepare(expert_take, "expert", options.max_frames);
  if (!expert.ok()) return expert.status();
  auto player = Prepare(player_take, "player", options.max_frames);
  if (!player.ok()) return player.status();
  if (expert->milestones.size() != player->milestones.size()) {
    return Status::InvalidArgument(
        "the expert take has " + std::to_string(expert->milestones.size()) +
        " milestones and the player take " + std::to_string(player->milestones.size()) +
        "; they must match");
  }

  Feedback fb;
  const std::size_t count = std::max<std::size_t>(1, expert->milestones.size());
  fb.segments.reserve(count);
  DtwWorkspace workspace;
  for (std::size_t k = 1; k <= count; ++k) {
    fb.segments.push_back(RateSegment(static_cast<std::uint32_t>(k), *expert, *player, options,
                                      weight_sum, workspace));
  }
  double worst = std::numeric_limits<double>::infinity();
  for (const SegmentFeedback& s : fb.segments) {
    fb.overall.pose_score += s.pose.score / static_cast<double>(count);
    fb.overall.timing_score += s.timing.score / static_cast<double>(count);
    fb.overall.smoothness_score += s.smoothness.score / static_cast<double>(count);
    if (s.score < worst) {
      worst = s.score;
      fb.worst_segment = s.index;
    }
  }
  fb.overall.score = kPoseShare * fb.overall.pose_score + kTimingShare * fb.overall.timing_score +
                     kSmoothnessShare * fb.overall.smoothness_score;
  return fb;
}

std::string JsonString(std::string_view v) {
  std::string out;
  out += '"';
  for (const char ch : v) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      case '\b': out += "\\b"; break;
      case '\f': out += "\\f"; break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += ch;
        }
    }
  }
  out += '"';
  return out;
}

namespace {

// A minimal JSON writer: objects and arrays with commas placed for us, strings escaped
// (RFC 8259 section 7), non-finite numbers written as null.
class JsonWriter {
 public:
  JsonWriter& Open(char bracket) {
    Separate();
    out_ += bracket;
    first_ = true;
    return *this;
  }
  JsonWriter& Close(char bracket) {
    out_ += bracket;
    first_ = false;
    return *this;
  }
  JsonWriter& Key(std::string_view key) {
    Separate();
    String(key);
    out_ += ':';
    first_ = true;  // the value follows without a comma
    return *this;
  }
  JsonWriter& Number(double v, int decimals = 4) {
    Separate();
    if (!std::isfinite(v)) {
      out_ += "null";
    } else {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
      out_ += buf;
    }
    return *this;
  }
  JsonWriter& Integer(std::uint64_t v) {
    Separate();
    out_ += std::to_string(v);
    return *this;
  }
  JsonWriter& Text(std::string_view v) {
    Separate();
    String(v);
    return *this;
  }
  JsonWriter& Field(std::string_view key, double v, int decimals = 4) {
    return Key(key).Number(v, decimals);
  }
  std::string Take() { return std::move(out_); }

 private:
  void Separate() {
    if (!first_) out_ += ',';
    first_ = false;
  }
  void String(std::string_view v) { out_ += JsonString(v); }
  std::string out_;
  bool first_ = true;
};

}  // namespace

std::string FeedbackToJson(const Feedback& fb) {
  JsonWriter j;
  j.Open('{');
  j.Key("overall").Open('{');
  j.Field("score", fb.overall.score, 2).Field("pose_score", fb.overall.pose_score, 2);
  j.Field("timing_score", fb.overall.timing_score, 2);
  j.Field("smoothness_score", fb.overall.smoothness_score, 2).Close('}');
  j.Key("worst_segment").Integer(fb.worst_segment);
  j.Key("segments").Open('[');
  for (const SegmentFeedback& s : fb.segments) {
    j.Open('{');
    j.Key("index").Integer(s.index);
    j.Key("score").Number(s.score, 2);
    j.Key("expert").Open('{').Field("start_s", s.expert_start_s, 3).Field("end_s", s.expert_end_s, 3).Close('}');
    j.Key("player").Open('{').Field("start_s", s.player_start_s, 3).Field("end_s", s.player_end_s, 3).Close('}');
    j.Key("pose").Open('{').Field("euler_deg", s.pose.euler_deg).Field("geodesic_deg", s.pose.geodesic_deg);
    j.Field("score", s.pose.score, 2).Close('}');
    j.Key("timing").Open('{').Field("tempo_ratio", s.timing.tempo_ratio).Field("wait_s", s.timing.wait_s, 3);
    j.Field("score", s.timing.score, 2).Close('}');
    j.Key("smoothness").Open('{');
    j.Field("player_sparc", s.smoothness.player_sparc).Field("expert_sparc", s.smoothness.expert_sparc);
    j.Field("player_ldlj", s.smoothness.player_ldlj).Field("expert_ldlj", s.smoothness.expert_ldlj);
    j.Field("score", s.smoothness.score, 2).Close('}');
    j.Key("bones").Open('{');
    for (Segment seg : kAllSegments) {
      const BoneFeedback& b = s.bones[Index(seg)];
      j.Key(SegmentName(seg)).Open('{');
      j.Field("geodesic_deg", b.geodesic_deg).Field("euler_deg", b.euler_deg);
      j.Field("player_sparc", b.player_sparc).Field("expert_sparc", b.expert_sparc);
      j.Field("player_ldlj", b.player_ldlj).Field("expert_ldlj", b.expert_ldlj).Close('}');
    }
    j.Close('}');
    j.Key("worst_bones").Open('[');
    for (Segment seg : s.worst_bones) j.Text(SegmentName(seg));
    j.Close(']');
    j.Close('}');
  }
  j.Close(']');
  j.Close('}');
  return j.Take() + "\n";
}

namespace {

std::string Fixed(double v, int width, int decimals) {
  char buf[64];
  if (!std::isfinite(v)) {
    std::snprintf(buf, sizeof buf, "%*s", width, "-");
  } else {
    std::snprintf(buf, sizeof buf, "%*.*f", width, decimals, v);
  }
  return buf;
}

}  // namespace

std::string FeedbackTable(const Feedback& fb) {
  std::string out;
  out += "Overall score " + Fixed(fb.overall.score, 0, 1) + "   pose " +
         Fixed(fb.overall.pose_score, 0, 1) + "   timing " + Fixed(fb.overall.timing_score, 0, 1) +
         "   smoothness " + Fixed(fb.overall.smoothness_score, 0, 1) + "   worst segment " +
         std::to_string(fb.worst_segment) + "\n\n";
  out += "  seg  expert s         player s        | pose  geo deg eul deg | tempo  wait s timing"
         " | SPARC pl/ex    smooth | score | worst body segments (mean geodesic deg)\n";
  for (const SegmentFeedback& s : fb.segments) {
    char idx[16];
    std::snprintf(idx, sizeof idx, "%5u", s.index);
    out += idx;
    out += Fixed(s.expert_start_s, 8, 2) + "-" + Fixed(s.expert_end_s, 7, 2);
    out += Fixed(s.player_start_s, 8, 2) + "-" + Fixed(s.player_end_s, 7, 2) + " |";
    out += Fixed(s.pose.score, 5, 1) + Fixed(s.pose.geodesic_deg, 8, 1) +
           Fixed(s.pose.euler_deg, 8, 1) + " |";
    out += Fixed(s.timing.tempo_ratio, 6, 2) + Fixed(s.timing.wait_s, 7, 1) +
           Fixed(s.timing.score, 7, 1) + " |";
    out += Fixed(s.smoothness.player_sparc, 6, 2) + "/" + Fixed(s.smoothness.expert_sparc, 5, 2) +
           Fixed(s.smoothness.score, 10, 1) + " |";
    out += Fixed(s.score, 6, 1) + " | ";
    for (std::size_t i = 0; i < s.worst_bones.size(); ++i) {
      if (i > 0) out += ", ";
      out += std::string(SegmentSpokenName(s.worst_bones[i])) + " " +
             Fixed(s.bones[Index(s.worst_bones[i])].geodesic_deg, 0, 1);
    }
    out += "\n";
  }
  return out;
}

}  // namespace emotion

// `emotionctl feedback` (a player take rated against its expert) and `emotionctl synth` (a
// synthetic player made from an expert take with chosen faults). docs/coach.md.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "emotion/feedback.h"
#include "emotion/feedback_options.h"
#include "emotion/joint_angles.h"
#include "emotion/synthetic.h"
#include "emotion/take_file.h"

namespace emotion::ctl {
namespace {

constexpr const char* kFeedbackUsage = R"(usage:
  emotionctl feedback --expert E.take --player P.take [--json] [--band FRACTION] [--worst N]

Rates the player take against the expert take, segment by segment between milestones: pose
(mean geodesic angle along a DTW alignment), timing (tempo ratio), smoothness (SPARC, LDLJ). A
take exported from a live session carries what the gate did there (the waits, the holds it
required, its tolerances); it is rated with them, so the numbers are the server's.
  --json            print JSON (docs/coach.md) instead of the table
  --band FRACTION   Sakoe-Chiba band half-width, fraction of the longer segment (default 0.25)
  --worst N         how many body segments to name per segment (default 3)
)";

constexpr const char* kSynthUsage = R"(usage:
  emotionctl synth --expert E.take -o P.take [options]

Makes a synthetic player take from an expert take, with faults:
  --fault SEG:DEG[:K,K...][/SEG:DEG...]  turn body segment SEG (pelvis, chest, upper_arm_l,
                        forearm_l, ..., shank_r) by DEG degrees about its parent's X axis, in
                        routine segments K (1 = start to milestone 1; default everywhere); or,
                        with SEG a joint angle as routine files name them (shoulder_l.elevation,
                        knee_r.flexion, pelvis.tilt, ...), change that angle by DEG degrees
  --tempo X             every segment takes X times as long (default 1)
  --segment-tempo K:X[,K:X...]  routine segment K takes X times as long
  --tremor DEG          oscillation of every limb, amplitude DEG degrees
  --tremor-hz HZ        its frequency (default 5)
  --noise DEG           sensor noise, standard deviation per axis in degrees
  --drift DEG_PER_MIN   slow heading drift of the whole body
  --seed N              seed of the noise and tremor (default 1)
)";

std::optional<std::uint64_t> ParseCount(const std::string& text) {
  if (text.empty() || text[0] == '-' || text[0] == '+') return std::nullopt;
  errno = 0;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(text.c_str(), &end, 10);
  if (errno != 0 || end != text.c_str() + text.size()) return std::nullopt;
  return v;
}

std::vector<std::string> Split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(text);
  while (std::getline(in, part, separator)) parts.push_back(part);
  if (!text.empty() && text.back() == separator) parts.emplace_back();
  return parts;
}

// "forearm_l:25:4,5/shank_r:-10" into faults; "" and a message on error.
std::string ParseFaults(const std::string& text, std::vector<JointFault>& faults) {
  for (const std::string& one : Split(text, '/')) {
    const std::vector<std::string> f = Split(one, ':');
    if (f.size() < 2 || f.size() > 3) {
      return "--fault '" + one + "' is not SEG:DEG or SEG:DEG:K,K...";
    }
    JointFault fault;
    if (const auto joint = JointAngleFromName(f[0])) {
      fault.segment = joint->first;
      fault.joint_angle = joint->second;
    } else {
      const auto segment = SegmentFromName(f[0]);
      if (!segment) return "--fault: unknown body segment or joint angle '" + f[0] + "'";
      fault.segment = *segment;
    }
    const auto deg = ParseNumber(f[1]);
    if (!deg || std::abs(*deg) > 180) {
      return "--fault: '" + f[1] + "' is not an angle from -180 to 180 degrees";
    }
    fault.degrees = *deg;
    if (f.size() == 3) {
      for (const std::string& k : Split(f[2], ',')) {
        const auto n = ParseCount(k);
        if (!n || *n < 1 || *n > kMaxMilestones) {
          return "--fault: routine segment '" + k + "' is not a number from 1 to " +
                 std::to_string(kMaxMilestones);
        }
        fault.in_segments.push_back(static_cast<std::uint32_t>(*n));
      }
    }
    faults.push_back(fault);
  }
  return "";
}

// "3:1.5,6:0.7" into per-segment tempo factors (1 where not given).
std::string ParseSegmentTempo(const std::string& text, std::vector<double>& tempo) {
  for (const std::string& one : Split(text, ',')) {
    const std::vector<std::string> f = Split(one, ':');
    const auto k = f.size() == 2 ? ParseCount(f[0]) : std::nullopt;
    const auto x = f.size() == 2 ? ParseNumber(f[1]) : std::nullopt;
    if (!k || *k < 1 || *k > kMaxMilestones || !x || *x < 0.05 || *x > 20) {
      return "--segment-tempo '" + one + "' is not K:X with K from 1 to " +
             std::to_string(kMaxMilestones) + " and X from 0.05 to 20";
    }
    if (tempo.size() < *k) tempo.resize(*k, 1.0);
    tempo[*k - 1] = *x;
  }
  return "";
}

}  // namespace

int RunFeedbackCommand(Args& args, std::ostream& out, std::ostream& err) {
  if (Status s = args.Parse("feedback", {{"--expert", "E.take"},
                                         {"--player", "P.take"},
                                         {"--json", nullptr},
                                         {"--band", "F"},
                                         {"--worst", "N"}});
      !s.ok()) {
    return UsageError(err, s.message(), kFeedbackUsage);
  }
  if (args.Has("--help")) {
    out << kFeedbackUsage;
    return kExitOk;
  }
  if (!args.Rest().empty()) {
    return UsageError(err, "feedback: unexpected argument '" + args.Rest()[0] + "'",
                      kFeedbackUsage);
  }
  const auto expert_path = args.Option("--expert");
  const auto player_path = args.Option("--player");
  if (!expert_path || !player_path) {
    return UsageError(err, "feedback needs --expert and --player", kFeedbackUsage);
  }
  std::string error;
  const auto band = NumberOption(args, "--band", FeedbackOptions{}.band_fraction, 0, 1, error);
  const auto worst = NumberOption(args, "--worst", 3, 0, kSegmentCount, error);
  if (!band || !worst) return UsageError(err, "feedback: " + error, kFeedbackUsage);

  auto expert = ReadTakeFile(*expert_path);
  if (!expert.ok()) return Fail(err, expert.status().message());
  auto player = ReadTakeFile(*player_path);
  if (!player.ok()) return Fail(err, player.status().message());
  // A take from a live session (`session export`) carries what the gate did at each milestone;
  // rated with it, the feedback is the one the server stored.
  FeedbackOptions options = FeedbackOptionsFor(player->info);
  options.band_fraction = *band;
  options.worst_bones = static_cast<std::size_t>(*worst);
  auto feedback = ComputeFeedback(*expert, *player, options);
  if (!feedback.ok()) {
    // Name the file the problem is in: the expert's own, or else the player's.
    const std::string& m = feedback.status().message();
    const bool expert_side =
        m.rfind("expert take", 0) == 0 || m.rfind("the expert take has no frames", 0) == 0;
    return Fail(err, (expert_side ? *expert_path : *player_path) + ": " + m);
  }
  out << (args.Has("--json") ? FeedbackToJson(*feedback) : FeedbackTable(*feedback));
  return kExitOk;
}

int RunSynthCommand(Args& args, std::ostream& out, std::ostream& err) {
  if (Status s = args.Parse("synth", {{"--expert", "E.take"},
                                      {"-o", "P.take"},
                                      {"--fault", "LIST"},
                                      {"--tempo", "X"},
                                      {"--segment-tempo", "LIST"},
                                      {"--tremor", "DEG"},
                                      {"--tremor-hz", "HZ"},
                                      {"--noise", "DEG"},
                                      {"--drift", "DEG"},
                                      {"--seed", "N"}});
      !s.ok()) {
    return UsageError(err, s.message(), kSynthUsage);
  }
  if (args.Has("--help")) {
    out << kSynthUsage;
    return kExitOk;
  }
  if (!args.Rest().empty()) {
    return UsageError(err, "synth: unexpected argument '" + args.Rest()[0] + "'", kSynthUsage);
  }
  const auto expert_path = args.Option("--expert");
  const auto out_path = args.Option("-o");
  if (!expert_path || !out_path) return UsageError(err, "synth needs --expert and -o", kSynthUsage);

  SyntheticPlayerOptions o;
  std::string error;
  if (auto f = args.Option("--fault")) error = ParseFaults(*f, o.faults);
  if (auto t = args.Option("--segment-tempo"); t && error.empty())
    error = ParseSegmentTempo(*t, o.tempo);
  const auto tempo = NumberOption(args, "--tempo", 1, 0.05, 20, error);
  const auto tremor = NumberOption(args, "--tremor", 0, 0, 30, error);
  const auto tremor_hz = NumberOption(args, "--tremor-hz", 5, 0.1, 50, error);
  const auto noise = NumberOption(args, "--noise", 0, 0, 30, error);
  const auto drift = NumberOption(args, "--drift", 0, -3600, 3600, error);
  std::optional<std::uint64_t> seed = 1;
  if (auto s = args.Option("--seed")) {
    seed = ParseCount(*s);
    if (!seed && error.empty()) error = "--seed must be a whole number, not '" + *s + "'";
  }
  if (!error.empty()) return UsageError(err, "synth: " + error, kSynthUsage);
  o.tempo_all = *tempo;
  o.tremor_deg = *tremor;
  o.tremor_hz = *tremor_hz;
  o.noise_deg = *noise;
  o.yaw_drift_deg_per_min = *drift;
  o.seed = *seed;

  auto expert = ReadTakeFile(*expert_path);
  if (!expert.ok()) return Fail(err, expert.status().message());
  auto milestones = MilestoneFrames(*expert);
  if (!milestones.ok()) return Fail(err, *expert_path + ": " + milestones.status().message());
  const std::size_t segments = std::max<std::size_t>(1, milestones->size());
  for (const JointFault& f : o.faults) {
    for (std::uint32_t k : f.in_segments) {
      if (k > segments) {
        return Fail(err, *expert_path + ": has " + std::to_string(segments) +
                             " routine segments; --fault names segment " + std::to_string(k));
      }
    }
  }
  if (o.tempo.size() > segments) {
    return Fail(err, *expert_path + ": has " + std::to_string(segments) +
                         " routine segments; --segment-tempo names segment " +
                         std::to_string(o.tempo.size()));
  }
  const Take player = MakeSyntheticPlayer(*expert, o);
  if (Status s = WriteTakeFile(*out_path, player); !s.ok()) return Fail(err, s.message());
  char line[200];
  std::snprintf(line, sizeof line, "%s: %zu frames, %.2f s, %zu milestones\n", out_path->c_str(),
                player.frames.size(), player.DurationS(), milestones->size());
  out << line;
  return kExitOk;
}

}  // namespace emotion::ctl

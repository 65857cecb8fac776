#include "emotion/routine.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <sstream>
#include <vector>

#include "emotion/joint_angles.h"
#include "emotion/take_file.h"

namespace emotion {

// common/routines/*.routine, by file name (emotion_embed_files).
extern const std::pair<std::string_view, std::string_view> kBuiltinRoutineFiles[];
extern const std::size_t kBuiltinRoutineFilesCount;
extern const std::pair<std::string_view, std::string_view> kBuiltinTakeFiles[];
extern const std::size_t kBuiltinTakeFileCount;

namespace {

// ---- Anatomical joint angles -> relative orientations (docs/routine-format.md) --------------

// Every joint's degrees of freedom, all in degrees, 0 = anatomical neutral (standing, arms
// hanging at the sides).
struct JointSpec {
  std::string_view name;
  std::vector<std::string_view> dofs;
};

const std::vector<JointSpec>& Joints() {
  static const std::vector<JointSpec> kJoints = {
      {"pelvis", {"tilt", "lean", "turn"}},
      {"trunk", {"flexion", "side_bend", "rotation"}},
      {"shoulder_l", {"elevation", "plane", "rotation"}},
      {"shoulder_r", {"elevation", "plane", "rotation"}},
      {"elbow_l", {"flexion"}},
      {"elbow_r", {"flexion"}},
      {"hip_l", {"flexion", "abduction", "rotation"}},
      {"hip_r", {"flexion", "abduction", "rotation"}},
      {"knee_l", {"flexion"}},
      {"knee_r", {"flexion"}},
  };
  return kJoints;
}

using JointValues = std::map<std::string, std::map<std::string, double>, std::less<>>;

double Get(const JointValues& v, std::string_view joint, std::string_view dof) {
  auto j = v.find(joint);
  if (j == v.end()) return 0.0;
  auto d = j->second.find(std::string(dof));
  return d == j->second.end() ? 0.0 : d->second;
}

Pose PoseFromJoints(const JointValues& v) {
  Pose p = IdentityPose();
  for (Segment s : kAllSegments) {
    const std::string_view joint = JointName(s);
    const auto names = AngleNames(s);
    JointAngles angles{};
    for (std::size_t i = 0; i < AngleCount(s); ++i) angles[i] = Get(v, joint, names[i]);
    p[Index(s)] = Canonical(JointRotation(s, angles));
  }
  return p;
}

// ---- The routine file parser ----------------------------------------------------------------

std::vector<std::string_view> Tokens(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

std::string Trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return std::string(s.substr(b, e - b + 1));
}

std::optional<double> Number(std::string_view text) {
  double v = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(v))
    return std::nullopt;
  return v;
}

bool ValidId(std::string_view id) { return ValidRoutineId(id); }

std::string JoinNames(const std::vector<std::string_view>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + std::string(n);
  return out;
}

// A pose block being parsed: either the start pose or a milestone.
struct PoseBlock {
  JointValues joints;
  std::optional<Pose> copied;  // from `like` / `mirror`
};

class Parser {
 public:
  explicit Parser(std::string_view file_name) : file_(file_name) {}

  Result<Routine> Run(std::string_view text);

 private:
  Status Error(const std::string& what) const {
    return Status::InvalidArgument(std::string(file_) + ":" + std::to_string(line_no_) + ": " +
                                   what);
  }
  Status Directive(const std::vector<std::string_view>& tok, std::string_view rest);
  Status JointLine(const std::vector<std::string_view>& tok, PoseBlock& block);
  Status FinishBlock();
  Result<double> Positive(std::string_view key, std::string_view text, double max) const;
  const Milestone* FindMilestone(std::string_view id) const;

  std::string_view file_;
  std::size_t line_no_ = 0;
  Routine routine_;
  GateConfig default_gate_;
  double default_move_s_ = 2.0;
  double default_hold_s_ = 1.5;
  enum class Block { kNone, kStart, kMilestone } block_ = Block::kNone;
  PoseBlock pose_;
};

Result<double> Parser::Positive(std::string_view key, std::string_view text, double max) const {
  const auto v = Number(text);
  if (!v || *v < 0 || *v > max) {
    return Error(std::string(key) + " wants a number from 0 to " + std::to_string(int(max)) +
                 ", not '" + std::string(text) + "'");
  }
  return *v;
}

const Milestone* Parser::FindMilestone(std::string_view id) const {
  for (const auto& m : routine_.milestones) {
    if (m.id == id) return &m;
  }
  return nullptr;
}

Status Parser::FinishBlock() {
  if (block_ == Block::kNone) return Status::Ok();
  const Pose pose =
      pose_.copied && pose_.joints.empty() ? *pose_.copied : PoseFromJoints(pose_.joints);
  if (pose_.copied && !pose_.joints.empty()) {
    return Error("a pose uses either `like`/`mirror` or joint lines, not both");
  }
  if (block_ == Block::kStart) {
    routine_.start_pose = pose;
  } else {
    routine_.milestones.back().pose = pose;
  }
  pose_ = PoseBlock{};
  block_ = Block::kNone;
  return Status::Ok();
}

Status Parser::JointLine(const std::vector<std::string_view>& tok, PoseBlock& block) {
  const auto& joints = Joints();
  const auto spec = std::find_if(joints.begin(), joints.end(),
                                 [&](const JointSpec& j) { return j.name == tok[0]; });
  if (spec == joints.end()) {
    std::vector<std::string_view> names;
    names.reserve(joints.size());
    for (const auto& j : joints) names.push_back(j.name);
    return Error("unknown joint or setting '" + std::string(tok[0]) +
                 "' (joints: " + JoinNames(names) + ")");
  }
  if (tok.size() < 3 || tok.size() % 2 == 0) {
    return Error("joint " + std::string(tok[0]) + " wants pairs of angle name and degrees, e.g. `" +
                 std::string(tok[0]) + " " + std::string(spec->dofs[0]) + " 30`");
  }
  auto& values = block.joints[std::string(tok[0])];
  for (std::size_t i = 1; i + 1 < tok.size(); i += 2) {
    if (std::find(spec->dofs.begin(), spec->dofs.end(), tok[i]) == spec->dofs.end()) {
      return Error("joint " + std::string(tok[0]) + " has no angle '" + std::string(tok[i]) +
                   "' (it has: " + JoinNames(spec->dofs) + ")");
    }
    const auto v = Number(tok[i + 1]);
    if (!v || std::abs(*v) > 360) {
      return Error("angle " + std::string(tok[0]) + " " + std::string(tok[i]) +
                   " wants degrees from -360 to 360, not '" + std::string(tok[i + 1]) + "'");
    }
    values[std::string(tok[i])] = *v;
  }
  return Status::Ok();
}

Status Parser::Directive(const std::vector<std::string_view>& tok, std::string_view rest) {
  const std::string_view key = tok[0];
  const bool in_milestone = block_ == Block::kMilestone;
  Milestone* m = in_milestone ? &routine_.milestones.back() : nullptr;
  GateConfig& gate = in_milestone ? m->gate : default_gate_;

  if (key == "routine") {
    if (tok.size() != 2 || !ValidId(tok[1])) {
      return Error("`routine` wants one id of lowercase letters, digits, '-' and '_'");
    }
    routine_.id = std::string(tok[1]);
  } else if (key == "title" || key == "say" || key == "praise") {
    const std::string text = Trim(rest);
    if (text.empty()) return Error("`" + std::string(key) + "` wants some text");
    if (text.size() > 500) return Error("`" + std::string(key) + "` text is over 500 bytes");
    if (key == "title") {
      (m ? m->title : routine_.title) = text;
    } else if (!m) {
      return Error("`" + std::string(key) + "` belongs inside a milestone");
    } else {
      (key == "say" ? m->instruction : m->encouragement) = text;
    }
  } else if (key == "rate_hz" && tok.size() == 2 && !m) {
    auto v = Positive(key, tok[1], kMaxRateHz);
    if (!v.ok()) return v.status();
    if (*v < 1) return Error("rate_hz must be at least 1");
    routine_.rate_hz = *v;
  } else if (key == "start_hold_s" && tok.size() == 2 && !m) {
    auto v = Positive(key, tok[1], 60);
    if (!v.ok()) return v.status();
    routine_.start_hold_s = *v;
  } else if ((key == "move_s" || key == "hold_s") && tok.size() == 2) {
    auto v = Positive(key, tok[1], 60);
    if (!v.ok()) return v.status();
    double& target =
        key == "move_s" ? (m ? m->move_s : default_move_s_) : (m ? m->hold_s : default_hold_s_);
    target = *v;
  } else if (key == "tolerance_deg" && tok.size() == 2) {
    auto v = Positive(key, tok[1], 180);
    if (!v.ok()) return v.status();
    if (*v <= 0) return Error("tolerance_deg must be above 0");
    gate.tolerance_deg = *v;
  } else if (key == "gate_hold_s" && tok.size() == 2) {
    auto v = Positive(key, tok[1], 60);
    if (!v.ok()) return v.status();
    gate.hold_s = *v;
  } else if ((key == "assist_after_s" || key == "skip_after_s") && tok.size() == 2) {
    auto v = Positive(key, tok[1], 3600);
    if (!v.ok()) return v.status();
    (key == "assist_after_s" ? gate.assist_after_s : gate.skip_after_s) = *v;
  } else if ((key == "widen_step_deg" || key == "widen_max_deg") && tok.size() == 2) {
    auto v = Positive(key, tok[1], 180);
    if (!v.ok()) return v.status();
    (key == "widen_step_deg" ? gate.widen_step_deg : gate.widen_max_deg) = *v;
  } else if (key == "weight" && tok.size() == 3) {
    const auto seg = SegmentFromName(tok[1]);
    if (!seg) return Error("`weight` names an unknown segment '" + std::string(tok[1]) + "'");
    auto v = Positive(key, tok[2], 100);
    if (!v.ok()) return v.status();
    gate.weights[Index(*seg)] = *v;
  } else if (key == "start" && tok.size() == 1) {
    if (auto s = FinishBlock(); !s.ok()) return s;
    if (!routine_.milestones.empty()) return Error("`start` must come before the first milestone");
    block_ = Block::kStart;
  } else if (key == "milestone" && tok.size() == 2) {
    if (auto s = FinishBlock(); !s.ok()) return s;
    if (!ValidId(tok[1])) return Error("milestone id '" + std::string(tok[1]) + "' is not valid");
    Milestone next;
    next.number = static_cast<std::uint32_t>(routine_.milestones.size() + 1);
    next.id = std::string(tok[1]);
    next.move_s = default_move_s_;
    next.hold_s = default_hold_s_;
    next.gate = default_gate_;
    if (FindMilestone(next.id)) {
      next.id += "-" + std::to_string(next.number);  // repeated poses keep distinct ids
    }
    routine_.milestones.push_back(std::move(next));
    block_ = Block::kMilestone;
  } else if ((key == "like" || key == "mirror") && tok.size() == 2 && block_ != Block::kNone) {
    const Milestone* src = FindMilestone(tok[1]);
    if (!src || src == m) {
      return Error("`" + std::string(key) + "` names '" + std::string(tok[1]) +
                   "', which is not an earlier milestone");
    }
    pose_.copied = key == "like" ? src->pose : MirrorPose(src->pose);
    if (m) {  // texts default to the source's
      if (m->title.empty()) m->title = src->title;
      if (m->instruction.empty()) m->instruction = src->instruction;
      if (m->encouragement.empty()) m->encouragement = src->encouragement;
    }
  } else if (block_ != Block::kNone && tok.size() >= 2) {
    return JointLine(tok, pose_);
  } else {
    return Error("cannot read '" +
                 Trim(rest.empty() ? key : std::string(key) + " " + std::string(rest)) + "' here");
  }
  return Status::Ok();
}

Result<Routine> Parser::Run(std::string_view text) {
  if (text.size() > (1u << 20)) return Status::InvalidArgument(std::string(file_) + ": over 1 MiB");
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const auto nl = text.find('\n', pos);
    std::string_view line =
        text.substr(pos, nl == std::string_view::npos ? text.size() - pos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() + 1 : nl + 1;
    ++line_no_;
    if (const auto hash = line.find('#'); hash != std::string_view::npos)
      line = line.substr(0, hash);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const auto tok = Tokens(line);
    if (tok.empty()) continue;
    const auto key_end = line.find(tok[0]) + tok[0].size();
    if (auto s = Directive(tok, line.substr(key_end)); !s.ok()) return s;
  }
  ++line_no_;
  if (auto s = FinishBlock(); !s.ok()) return s;
  line_no_ = 0;
  if (routine_.id.empty())
    return Status::InvalidArgument(std::string(file_) + ": no `routine ID` line");
  if (routine_.title.empty()) routine_.title = routine_.id;
  if (routine_.milestones.empty())
    return Status::InvalidArgument(std::string(file_) + ": no milestones");
  if (routine_.milestones.size() > kMaxMilestones) {
    return Status::InvalidArgument(std::string(file_) + ": too many milestones");
  }
  for (auto& m : routine_.milestones) {
    if (m.title.empty()) m.title = m.id;
    if (m.move_s <= 0) {
      return Status::InvalidArgument(std::string(file_) + ": milestone " + m.id +
                                     ": move_s must be above 0");
    }
  }
  if (const std::size_t frames = ExpertTakeFrames(routine_); frames > kMaxExpertFrames) {
    return Status::InvalidArgument(
        std::string(file_) + ": the expert take would have " + std::to_string(frames) +
        " frames (" +
        std::to_string(static_cast<long long>(static_cast<double>(frames) / routine_.rate_hz)) +
        " s at " + std::to_string(static_cast<int>(routine_.rate_hz)) + " Hz); at most " +
        std::to_string(kMaxExpertFrames) +
        " (30 minutes at 100 Hz): shorten the moves and holds, "
        "or lower rate_hz");
  }
  return std::move(routine_);
}

}  // namespace

bool ValidRoutineId(std::string_view id) {
  if (id.empty() || id.size() > 64) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' || c == '_';
  });
}

Result<Routine> ParseRoutine(std::string_view text, std::string_view file_name) {
  return Parser(file_name).Run(text);
}

namespace {

// A built-in routine's id: its file's name without ".routine".
std::string_view IdOfFile(std::string_view file) { return file.substr(0, file.rfind(".routine")); }

}  // namespace

std::vector<std::string> BuiltinRoutineIds() {
  std::vector<std::string> ids;
  for (std::size_t i = 0; i < kBuiltinRoutineFilesCount; ++i) {
    ids.emplace_back(IdOfFile(kBuiltinRoutineFiles[i].first));
  }
  return ids;
}

std::string_view BuiltinRoutineText(std::string_view id) {
  for (std::size_t i = 0; i < kBuiltinRoutineFilesCount; ++i) {
    if (IdOfFile(kBuiltinRoutineFiles[i].first) == id) return kBuiltinRoutineFiles[i].second;
  }
  return {};
}

namespace {

// The built-in recordings, decoded once per program (on first use, by whichever thread comes
// first): BuiltinRoutine and BuiltinExpertTake are called per session. The bytes are the
// programs' own, checked by the tests: a take that does not decode is a build fault, and ends the
// program loudly.
const Take* DecodedRecording(std::string_view id) {
  static const std::vector<std::pair<std::string_view, Take>> decoded = [] {
    std::vector<std::pair<std::string_view, Take>> out;
    for (std::size_t i = 0; i < kBuiltinTakeFileCount; ++i) {
      auto take = DecodeTake(kBuiltinTakeFiles[i].second);
      if (!take.ok()) {
        std::fprintf(stderr, "built-in take of %.*s: %s\n",
                     static_cast<int>(kBuiltinTakeFiles[i].first.size()),
                     kBuiltinTakeFiles[i].first.data(), take.status().message().c_str());
        std::abort();
      }
      out.emplace_back(kBuiltinTakeFiles[i].first, std::move(*take));
    }
    return out;
  }();
  for (const auto& [name, take] : decoded) {
    if (name == id) return &take;
  }
  return nullptr;
}

// The routine's poses and timing from its recording: the start pose is the first frame, each
// milestone's pose its marker's frame; a milestone's move is the time from the previous marker
// (the first frame for the first) less the hold before it, its hold what the file says (the
// moves and holds only pace a simulated player: the expert is the recording).
Status TakePosesFromRecording(const Take& take, Routine& routine) {
  auto at = MilestoneFrames(take);
  if (!at.ok()) return at.status();
  if (at->size() != routine.milestones.size()) {
    return Status::InvalidArgument("its take has " + std::to_string(at->size()) +
                                   " milestones, the file " +
                                   std::to_string(routine.milestones.size()));
  }
  routine.start_pose = take.frames.front().pose;
  double previous_s = take.frames.front().time_s, previous_hold_s = routine.start_hold_s;
  for (std::size_t k = 0; k < at->size(); ++k) {
    const Frame& frame = take.frames[(*at)[k]];
    Milestone& m = routine.milestones[k];
    m.pose = frame.pose;
    m.move_s = std::max(0.2, frame.time_s - previous_s - previous_hold_s);
    previous_s = frame.time_s;
    previous_hold_s = m.hold_s;
  }
  return Status::Ok();
}

}  // namespace

Result<Routine> BuiltinRoutine(std::string_view id) {
  const std::string_view text = BuiltinRoutineText(id);
  if (text.empty()) {
    std::string known;
    for (const auto& k : BuiltinRoutineIds()) known += (known.empty() ? "" : ", ") + k;
    return Status::NotFound("no built-in routine '" + std::string(id) + "' (there is: " + known +
                            ")");
  }
  auto routine = ParseRoutine(text, std::string(id) + ".routine");
  if (!routine.ok()) return routine;
  const Take* recorded = DecodedRecording(id);
  if (recorded == nullptr) return routine;
  if (Status s = TakePosesFromRecording(*recorded, *routine); !s.ok()) {
    return s.WithContext("built-in routine " + std::string(id));
  }
  return routine;
}

std::optional<Take> BuiltinRecording(std::string_view id) {
  const Take* recorded = DecodedRecording(id);
  return recorded != nullptr ? std::optional<Take>(*recorded) : std::nullopt;
}

Result<Take> BuiltinExpertTake(std::string_view id) {
  if (const Take* recorded = DecodedRecording(id)) return *recorded;
  auto routine = BuiltinRoutine(id);
  if (!routine.ok()) return routine.status();
  return MakeExpertTake(*routine);
}

double MinimumJerk(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * t * (10.0 + t * (-15.0 + 6.0 * t));
}

namespace {

std::size_t FramesFor(const Routine& routine, double seconds) {
  return std::max<std::size_t>(1,
                               static_cast<std::size_t>(std::llround(seconds * routine.rate_hz)));
}

}  // namespace

std::size_t ExpertTakeFrames(const Routine& routine) {
  std::size_t n = FramesFor(routine, routine.start_hold_s);
  // A move's first frame is the previous hold's last: move - 1 frames of its own.
  for (const Milestone& m : routine.milestones)
    n += FramesFor(routine, m.move_s) - 1 + FramesFor(routine, m.hold_s);
  return n;
}

Take MakeExpertTake(const Routine& routine) {
  Take take;
  take.frames.reserve(ExpertTakeFrames(routine));
  take.info.routine = routine.id;
  take.info.rate_hz = routine.rate_hz;
  take.info.player = "expert";
  take.info.recorded_at = "";
  take.info.source = "routine:" + routine.id;
  const double dt = 1.0 / routine.rate_hz;
  std::size_t n = 0;
  auto emit = [&](const Pose& pose, std::uint32_t milestone) {
    Frame f;
    f.time_s = static_cast<double>(n++) * dt;
    f.milestone = milestone;
    f.pose = pose;
    take.frames.push_back(f);
  };
  for (std::size_t i = 0, k = FramesFor(routine, routine.start_hold_s); i < k; ++i) {
    emit(routine.start_pose, 0);
  }
  Pose from = routine.start_pose;
  for (const Milestone& m : routine.milestones) {
    const std::size_t move = FramesFor(routine, m.move_s);
    for (std::size_t i = 1; i < move; ++i) {
      const double s = MinimumJerk(static_cast<double>(i) / static_cast<double>(move));
      Pose p;
      for (std::size_t j = 0; j < kSegmentCount; ++j)
        p[j] = glm::normalize(Slerp(from[j], m.pose[j], s));
      emit(p, 0);
    }
    const std::size_t hold = FramesFor(routine, m.hold_s);
    for (std::size_t i = 0; i < hold; ++i) emit(m.pose, i == 0 ? m.number : 0);
    from = m.pose;
  }
  return take;
}

}  // namespace emotion

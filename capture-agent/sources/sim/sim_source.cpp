#include "capture-agent/sources/sim/sim_source.h"

#include <cmath>

#include "capture-agent/sources/spec_options.h"
#include "emotion/joint_angles.h"

namespace emotion::agent {
namespace {

Pose SlerpPose(const Pose& a, const Pose& b, double s) {
  Pose out;
  for (std::size_t i = 0; i < kSegmentCount; ++i) out[i] = Slerp(a[i], b[i], s);
  return out;
}

Result<JointFault> ParseFault(const std::string& text) {
  // segment:degrees[:axis][@m+m...]
  JointFault f;
  std::string body = text;
  const std::size_t at = text.find('@');
  if (at != std::string::npos) {
    body = text.substr(0, at);
    std::string list = text.substr(at + 1);
    std::size_t from = 0;
    while (from <= list.size()) {
      std::size_t plus = list.find('+', from);
      if (plus == std::string::npos) plus = list.size();
      Result<long> m = ParseIntOption("fault milestone", list.substr(from, plus - from));
      if (!m.ok() || *m < 1 || *m > static_cast<long>(kMaxMilestones)) {
        return Status::InvalidArgument("sim: fault '" + text +
                                       "': milestones are numbers 1.. joined by '+'");
      }
      f.in_segments.push_back(static_cast<std::uint32_t>(*m));
      from = plus + 1;
    }
  }
  const std::size_t c1 = body.find(':');
  if (c1 == std::string::npos)
    return Status::InvalidArgument("sim: fault '" + text + "' is not segment:degrees");
  if (const auto joint = JointAngleFromName(body.substr(0, c1))) {
    // In the joint's own words: shoulder_l.elevation:-12 is the left arm 12 degrees low.
    f.segment = joint->first;
    f.joint_angle = joint->second;
  } else {
    const std::optional<Segment> seg = SegmentFromName(body.substr(0, c1));
    if (!seg) {
      return Status::InvalidArgument("sim: fault '" + text + "': unknown segment or joint angle '" +
                                     body.substr(0, c1) + "'");
    }
    f.segment = *seg;
  }
  std::string rest = body.substr(c1 + 1);
  const std::size_t c2 = rest.find(':');
  if (c2 != std::string::npos) {
    const std::string axis = rest.substr(c2 + 1);
    if (axis == "x")
      f.axis = {1, 0, 0};
    else if (axis == "y")
      f.axis = {0, 1, 0};
    else if (axis == "z")
      f.axis = {0, 0, 1};
    else
      return Status::InvalidArgument("sim: fault '" + text + "': axis must be x, y or z");
    rest = rest.substr(0, c2);
  }
  Result<double> deg = ParseDoubleOption("fault degrees", rest);
  if (!deg.ok() || std::abs(*deg) > 180)
    return Status::InvalidArgument("sim: fault '" + text + "': degrees must be -180..180");
  f.degrees = *deg;
  return f;
}

}  // namespace

Result<SimOptions> ParseSimOptions(const std::string& rest) {
  SimOptions o;
  Result<SpecOptions> parsed = ParseSpecOptions("sim:" + rest, ':', ',');
  if (!parsed.ok()) return parsed.status();
  for (const auto& [key, value] : parsed->options) {
    if (key == "fault") {
      Result<JointFault> f = ParseFault(value);
      if (!f.ok()) return f.status();
      o.faults.push_back(*f);
      continue;
    }
    if (key == "auto") {
      o.autonomous = true;
      continue;
    }
    if (key == "routine") {
      o.routine = value;
      continue;
    }
    if (key == "mount") {
      if (value != "random" && value != "identity")
        return Status::InvalidArgument("sim: mount must be random or identity");
      o.random_mounting = value == "random";
      continue;
    }
    if (key == "seed") {
      Result<long> n = ParseIntOption(key, value);
      if (!n.ok()) return n.status();
      o.seed = static_cast<std::uint64_t>(*n);
      continue;
    }
    Result<double> v = ParseDoubleOption(key, value);
    if (!v.ok()) return v.status();
    auto in = [&](double lo, double hi) { return *v >= lo && *v <= hi; };
    if (key == "tempo" && in(0.1, 10))
      o.tempo = *v;
    else if (key == "reaction" && in(0, 10))
      o.reaction_s = *v;
    else if (key == "tremor" && in(0, 30))
      o.tremor_deg = *v;
    else if (key == "tremor_hz" && in(0.1, 30))
      o.tremor_hz = *v;
    else if (key == "noise" && in(0, 30))
      o.noise_deg = *v;
    else if (key == "drift" && in(-360, 360))
      o.drift_deg_per_min = *v;
    else if (key == "sensor_drift" && in(-360, 360))
      o.sensor_drift_deg_per_min = *v;
    else if (key == "rate" && in(1, 1000))
      o.rate_hz = *v;
    else if (key == "speed" && in(0.1, 100))
      o.speed = *v;
    else
      return Status::InvalidArgument(std::string("sim: option ")
                                         .append(key)
                                         .append("=")
                                         .append(value)
                                         .append(" is unknown or out of range"));
  }
  return o;
}

Result<std::unique_ptr<SimSource>> SimSource::Create(SimOptions options) {
  Result<Routine> routine = BuiltinRoutine(options.routine);
  if (!routine.ok()) return routine.status().WithContext("sim");
  for (const JointFault& f : options.faults) {
    for (std::uint32_t m : f.in_segments) {
      if (m > routine->milestones.size()) {
        return Status::InvalidArgument("sim: fault in milestone " + std::to_string(m) + ", but " +
                                       options.routine + " has " +
                                       std::to_string(routine->milestones.size()));
      }
    }
  }
  std::vector<Path> paths;
  if (const std::optional<Take> recording = BuiltinRecording(options.routine)) {
    auto at = MilestoneFrames(*recording);
    if (!at.ok()) return at.status().WithContext("sim: the recording of " + options.routine);
    std::size_t from = 0;
    for (std::size_t to : *at) {
      Path& path = paths.emplace_back();
      for (std::size_t f = from; f <= to; ++f) path.push_back(recording->frames[f].pose);
      from = to;
    }
  }
  return std::unique_ptr<SimSource>(
      new SimSource(std::move(options), std::move(*routine), std::move(paths)));
}

SimSource::SimSource(SimOptions options, Routine routine, std::vector<Path> paths)
    : options_(std::move(options)),
      routine_(std::move(routine)),
      rng_(options_.seed),
      paths_(std::move(paths)) {
  if (options_.random_mounting) {
    std::uniform_real_distribution<double> angle(-60, 60);
    for (Quat& m : mounting_) m = QuatFromEuler({angle(rng_), angle(rng_) / 2, angle(rng_) / 2});
    // The pelvis sensor's heading defines forward at a full reset (calibration.h), so a player
    // straps it on facing forward; only its tilt (a sloping sacrum) is unknown.
    mounting_[Index(Segment::kPelvis)] = RotYDeg(angle(rng_) / 3);
    world_heading_deg_ = angle(rng_) * 3;
  }
  if (options_.sensor_drift_deg_per_min != 0) {
    // A generator of its own, so the mounting and noise of a seed stay what they were without it.
    std::mt19937_64 drift_rng(options_.seed ^ 0x5E4502D81F7ull);
    std::uniform_real_distribution<double> factor(0.8, 1.2);
    std::bernoulli_distribution negative(0.5);
    for (double& rate : sensor_drift_) {
      rate = options_.sensor_drift_deg_per_min * factor(drift_rng) * (negative(drift_rng) ? -1 : 1);
    }
  }
  resting_ = routine_.start_pose;
  move_.from = move_.to = routine_.start_pose;
  body_ = routine_.start_pose;
  if (!options_.autonomous && !routine_.milestones.empty()) {
    // A person following the guide on the screen moves when the expert does: the first time
    // after the expert's start hold.
    HeadFor(1, routine_.start_hold_s + options_.reaction_s);
  }
  if (options_.autonomous) {
    double t = routine_.start_hold_s;
    for (const Milestone& m : routine_.milestones) {
      t += m.move_s;
      auto_reach_t_.push_back(t);
      t += m.hold_s;
    }
  }
}

SimSource::~SimSource() { Stop(); }

Pose SimSource::TargetFor(std::uint32_t milestone) const {
  Pose target = routine_.milestones.at(milestone - 1).pose;
  for (const JointFault& f : options_.faults) {
    bool applies = f.in_segments.empty();
    for (std::uint32_t m : f.in_segments) applies |= m == milestone;
    if (!applies) continue;
    Quat& q = target[Index(f.segment)];
    q = f.joint_angle ? MoveJoint(f.segment, q, *f.joint_angle, f.degrees)
                      : AxisAngleDeg(f.axis, f.degrees) * q;
  }
  return target;
}

Pose SimSource::PoseAt(double t) const {
  if (move_.duration_s <= 0 || t >= move_.start_t + move_.duration_s) return move_.to;
  if (t <= move_.start_t) return move_.from;
  const double u = (t - move_.start_t) / move_.duration_s;
  if (move_.path == nullptr || move_.path->size() < 2)
    return SlerpPose(move_.from, move_.to, MinimumJerk(u));
  // Along the recording, at its own pace; what the player holds off it (a fault, where the move
  // started) fades from the start's offset to the target's.
  const Path& path = *move_.path;
  const double at = u * static_cast<double>(path.size() - 1);
  const auto i = std::min(static_cast<std::size_t>(at), path.size() - 2);
  const Pose on = SlerpPose(path[i], path[i + 1], at - static_cast<double>(i));
  Pose out;
  for (std::size_t s = 0; s < kSegmentCount; ++s) {
    const Quat off_from = move_.from[s] * Inverse(path.front()[s]);
    const Quat off_to = move_.to[s] * Inverse(path.back()[s]);
    out[s] = glm::normalize(Slerp(off_from, off_to, MinimumJerk(u)) * on[s]);
  }
  return out;
}

void SimSource::Schedule(double delay_s, Pose target, double duration_s) {
  Insert({now_t_ + delay_s, target, duration_s});
}

void SimSource::Insert(Pending p) {
  auto it = pending_.begin();
  while (it != pending_.end() && it->at_t <= p.at_t) ++it;
  pending_.insert(it, p);
}

void SimSource::HeadFor(std::uint32_t milestone, double delay_s) {
  const Milestone& m = routine_.milestones[milestone - 1];
  heading_for_ = milestone;
  resting_ = TargetFor(milestone);
  resting_move_s_ = m.move_s * options_.tempo;
  // Only one pose to go to: a move planned into another milestone's is off.
  std::erase_if(pending_, [](const Pending& p) { return p.to_milestone; });
  Insert({now_t_ + delay_s, resting_, resting_move_s_, true,
          milestone <= paths_.size() ? &paths_[milestone - 1] : nullptr});
}

void SimSource::OnCoachEvent(const CoachEvent& event) {
  MutexLock lock(mu_);
  switch (event.kind) {
    case CoachEvent::Kind::kMilestoneReached:
      // The expert is there and waits. A player already on the way goes on; one who was not
      // (a resumed session, a missed event) sets off now.
      if (event.milestone < 1 || event.milestone > routine_.milestones.size()) return;
      if (heading_for_ != event.milestone) HeadFor(event.milestone, options_.reaction_s);
      break;
    case CoachEvent::Kind::kMilestoneCompleted:
      // The expert holds this pose as long as it did in the recording, then moves on: the player
      // follows it into the next one.
      if (event.milestone >= 1 && event.milestone < routine_.milestones.size() &&
          heading_for_ == event.milestone) {
        HeadFor(event.milestone + 1,
                routine_.milestones[event.milestone - 1].hold_s + options_.reaction_s);
      }
      break;
    case CoachEvent::Kind::kFinished:
      resting_ = routine_.start_pose;
      Schedule(options_.reaction_s, resting_, 2.0 * options_.tempo);
      break;
    case CoachEvent::Kind::kCalibrationCountdown: {
      // Into the origin pose well before the countdown ends, then back to what we were doing.
      const double into = std::max(0.2, std::min(1.5, event.countdown_s * 0.5));
      Schedule(std::min(options_.reaction_s, event.countdown_s * 0.2), IdentityPose(), into);
      Schedule(event.countdown_s + 0.5, resting_, resting_move_s_);
      break;
    }
  }
}

Pose SimSource::Tick(double t) {
  MutexLock lock(mu_);
  now_t_ = t;
  while (auto_next_ < auto_reach_t_.size() &&
         t >= auto_reach_t_[auto_next_] - routine_.milestones[auto_next_].move_s) {
    // Autonomous: start moving when the expert does, as a player copying a video would.
    const auto k = static_cast<std::uint32_t>(auto_next_ + 1);
    resting_ = TargetFor(k);
    resting_move_s_ = routine_.milestones[auto_next_].move_s * options_.tempo;
    Insert({t + options_.reaction_s, resting_, resting_move_s_, false,
            k <= paths_.size() ? &paths_[k - 1] : nullptr});
    ++auto_next_;
  }
  while (!pending_.empty() && t >= pending_.front().at_t) {
    const Pending p = pending_.front();
    pending_.pop_front();
    // The movement began when it was due, even if this tick comes later.
    move_.from = PoseAt(p.at_t);
    move_.to = p.target;
    move_.start_t = p.at_t;
    move_.duration_s = p.duration_s;
    move_.path = p.path;
  }
  Pose relative = PoseAt(t);
  if (options_.tremor_deg > 0) {
    // A tremor of the limbs, each with its own phase.
    for (Segment s :
         {Segment::kUpperArmL, Segment::kForearmL, Segment::kUpperArmR, Segment::kForearmR}) {
      const double phase = Index(s) * 1.3;
      const double deg = options_.tremor_deg * std::sin(2 * kPi * options_.tremor_hz * t + phase);
      relative[Index(s)] = AxisAngleDeg({1, 0, 0}, deg) * relative[Index(s)];
    }
  }
  body_ = relative;
  const Pose global = ToGlobal(relative);
  const Quat world = RotZDeg(world_heading_deg_ + options_.drift_deg_per_min * t / 60.0);
  std::normal_distribution<double> noise(0, options_.noise_deg);
  Pose sensors;
  for (std::size_t i = 0; i < kSegmentCount; ++i) {
    // calibration.h: segment = heading * sensor * alignment, so sensor = heading^-1 * segment *
    // alignment^-1 with the true heading and mounting.
    Quat q = world * global[i] * Inverse(mounting_[i]);
    if (options_.noise_deg > 0) q = q * QuatFromEuler({noise(rng_), noise(rng_), noise(rng_)});
    if (sensor_drift_[i] != 0) q = RotZDeg(sensor_drift_[i] * t / 60.0) * q;
    sensors[i] = glm::normalize(q);
  }
  return sensors;
}

Pose SimSource::body_pose() const {
  MutexLock lock(mu_);
  return body_;
}

Status SimSource::Start(SampleSink& sink) {
  player_.Start(options_.speed, [this, &sink](PacedThread& player) {
    for (std::uint64_t k = 0;; ++k) {
      const double t = static_cast<double>(k) / options_.rate_hz;
      if (!player.WaitUntil(t)) return;
      const Pose sensors = Tick(t);
      std::array<SensorSample, kSegmentCount> samples;
      const auto arrival = std::chrono::steady_clock::now();
      for (std::size_t i = 0; i < kSegmentCount; ++i) {
        samples[i].sensor = "sim:" + std::string(SegmentName(kAllSegments[i]));
        samples[i].orientation = sensors[i];
        samples[i].arrival = arrival;
        samples[i].source_time_s = t;
      }
      sink.OnSamples(samples, true);
    }
  });
  return Status::Ok();
}

void SimSource::Stop() { player_.Stop(); }

}  // namespace emotion::agent

#include "remote/watch_session.h"

#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <thread>

#include "emotion/client/connection.h"
#include "emotion/client/local_pose.h"
#include "emotion/client/replica.h"
#include "emotion/client/report_source.h"
#include "emotion/feedback_json.h"
#include "emotion/mutex.h"
#include "emotion/routine.h"
#include "emotion/v1/agent.grpc.pb.h"
#include "emotion/v1/codec.h"
#include "emotion/v1/history.grpc.pb.h"
#include "emotion/v1/names.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "model/offline.h"
#include "remote/proto_convert.h"

namespace emotion::render {
namespace {

constexpr std::size_t kMaxPendingPrompts = 16;
constexpr std::size_t kMaxHistorySessions = 10000;
constexpr auto kFirstEventWait = std::chrono::seconds(3);
constexpr auto kReconnectDelay = std::chrono::seconds(1);

std::string GrpcError(const grpc::Status& s) {
  return std::to_string(static_cast<int>(s.error_code())) + " " + s.error_message();
}

void Authorise(grpc::ClientContext& ctx, const std::string& token, bool deadline) {
  v1::Authorize(ctx, token);
  if (deadline) ctx.set_deadline(std::chrono::system_clock::now() + v1::kCallDeadline);
}

Mode ModeFromSession(v1::SessionMode m) {
  switch (m) {
    case v1::SESSION_MODE_CALIBRATE:
      return Mode::kCalibrate;
    case v1::SESSION_MODE_EXPERT_PLAYBACK:
      return Mode::kExpert;
    case v1::SESSION_MODE_PLAYER_PLAYBACK:
      return Mode::kPlayback;
    default:
      return Mode::kLive;
  }
}

std::vector<ProgressPoint> FetchProgress(v1::History::Stub& history, const std::string& token) {
  grpc::ClientContext ctx;
  Authorise(ctx, token, true);
  v1::GetProgressRequest req;
  v1::GetProgressResponse resp;
  std::vector<ProgressPoint> out;
  if (!history.GetProgress(&ctx, req, &resp).ok()) return out;
  for (const v1::ProgressPoint& p : resp.points()) {
    if (!std::isfinite(p.score())) continue;
    out.push_back({p.session_id(), p.started_unix(), p.score(), p.pose_score(), p.timing_score(),
                   p.smoothness_score()});
  }
  return out;
}

// The feedback the server stored for the session: the one the therapist's report shows, computed
// with what the gate did. Or why there is none (not finished, refused, unreadable): the results
// say so rather than compute feedback of their own.
Result<Feedback> FetchFeedback(v1::History::Stub& history, const std::string& token,
                               std::int64_t session) {
  grpc::ClientContext ctx;
  Authorise(ctx, token, true);
  v1::GetSessionRequest req;
  req.set_session_id(session);
  v1::FeedbackResponse resp;
  if (const grpc::Status s = history.GetFeedback(&ctx, req, &resp); !s.ok()) {
    return Status::NotFound("no feedback from the server: " + s.error_message());
  }
  Result<Feedback> feedback = FeedbackFromJson(resp.json());
  if (!feedback.ok()) return feedback.status().WithContext("the server's feedback");
  return feedback;
}

// A stored session shown offline: its take as the server exports it (with the gate's records and
// skipped milestones, client::FetchSessionTake) and the feedback the server stored for it.
Result<std::unique_ptr<OfflineSession>> OpenStoredSession(
    const std::shared_ptr<grpc::Channel>& channel, v1::History::Stub& history,
    const std::string& token, std::int64_t session, const std::string& routine_id,
    const std::string& source) {
  Result<Routine> routine = BuiltinRoutine(routine_id);
  if (!routine.ok()) return routine.status().WithContext("session " + std::to_string(session));
  Take take;
  client::ReportError error;
  if (!client::FetchSessionTake(channel, token, session, take, error)) {
    return Status::FailedPrecondition("the take of session " + std::to_string(session) + ": " +
                                      error.message);
  }
  if (take.frames.empty())
    return Status::NotFound("session " + std::to_string(session) + " has no frames");
  Result<Feedback> feedback = FetchFeedback(history, token, session);
  if (feedback.ok() && feedback->segments.size() != routine->milestones.size()) {
    feedback = Status::InvalidArgument("the server's feedback has " +
                                       std::to_string(feedback->segments.size()) +
                                       " parts, routine " + routine->id + " " +
                                       std::to_string(routine->milestones.size()) + " milestones");
  }
  auto builtin =
      BuiltinExpertTake(routine->id);  // a recording, for a routine recorded from a person
  Take expert = builtin.ok() ? std::move(*builtin) : MakeExpertTake(*routine);
  return OfflineSession::FromTakes(std::move(routine).value(), std::move(expert), std::move(take),
                                   source, std::move(feedback));
}

// The player's history: one stored session shown offline at a time, the list to choose from and
// the progress chart.
class HistorySession final : public WatchSession {
 public:
  HistorySession(std::shared_ptr<grpc::Channel> channel, std::unique_ptr<v1::History::Stub> history,
                 std::string token, std::vector<SessionRow> sessions,
                 std::vector<ProgressPoint> progress)
      : channel_(std::move(channel)),
        history_(std::move(history)),
        token_(std::move(token)),
        sessions_(std::move(sessions)),
        progress_(std::move(progress)) {}

  ViewState View(Mode mode, double t, std::vector<Prompt>* prompts) override {
    ViewState v = stored_->View(mode, t, prompts);
    v.results.progress = progress_;
    v.results.sessions = sessions_;
    v.results.shown_session = shown_;
    return v;
  }
  double Duration(Mode mode) const override { return stored_->Duration(mode); }
  double TypicalTime(Mode mode) const override { return stored_->TypicalTime(mode); }
  Mode DefaultMode() const override { return Mode::kResults; }

  std::string OpenSession(std::int64_t id) override {
    for (const SessionRow& row : sessions_) {
      if (row.id != id) continue;
      Result<std::unique_ptr<OfflineSession>> stored = OpenStoredSession(
          channel_, *history_, token_, id, row.routine, "history: session " + std::to_string(id));
      if (!stored.ok()) return stored.status().message();
      stored_ = std::move(stored).value();
      shown_ = id;
      return "";
    }
    return "session " + std::to_string(id) + " is not in your history";
  }

 private:
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::History::Stub> history_;
  std::string token_;
  std::vector<SessionRow> sessions_;
  std::vector<ProgressPoint> progress_;
  std::unique_ptr<OfflineSession> stored_;
  std::int64_t shown_ = 0;
};

// A live or calibrate session watched on the server. With the capture agent beside the client
// (`agent_channel`), the avatar is drawn from the agent's own frames while it sends this
// session's, and the server is asked for the coaching alone (WatchRequest.without_player); when
// the agent's stream ends the watch starts over with the server's player frames.
class LiveSession final : public WatchSession {
 public:
  LiveSession(std::shared_ptr<grpc::Channel> channel, std::shared_ptr<grpc::Channel> agent_channel,
              client::Connection credentials, std::int64_t session, double max_event_rate_hz)
      : channel_(channel),
        sessions_(v1::Sessions::NewStub(channel)),
        history_(v1::History::NewStub(channel)),
        agent_(agent_channel ? v1::CaptureAgent::NewStub(agent_channel) : nullptr),
        credentials_(std::move(credentials)),
        session_id_(session),
        max_event_rate_hz_(max_event_rate_hz),
        worker_([this] { Run(); }),
        local_worker_([this] { RunLocal(); }) {}

  ~LiveSession() override {
    {
      MutexLock lock(mutex_);
      stop_ = true;
      if (context_) context_->TryCancel();
      if (local_context_) local_context_->TryCancel();
    }
    changed_.NotifyAll();
    worker_.join();
    local_worker_.join();
  }

  void AwaitPose(std::chrono::milliseconds timeout) override ABSL_LOCKS_EXCLUDED(mutex_) {
    MutexLock lock(mutex_);
    changed_.WaitFor(lock, timeout, [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
      return live_.player || live_.expert || stop_;
    });
  }

  // Waits until the first event (the session) arrived or the stream failed, for DefaultMode().
  void AwaitFirstEvent() ABSL_LOCKS_EXCLUDED(mutex_) {
    MutexLock lock(mutex_);
    changed_.WaitFor(lock, kFirstEventWait, [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
      return have_session_ || !status_.empty();
    });
  }

  ViewState View(Mode mode, double t, std::vector<Prompt>* prompts) override
      ABSL_LOCKS_EXCLUDED(mutex_) {
    MutexLock lock(mutex_);
    if (stored_ && (mode == Mode::kResults || mode == Mode::kPlayback)) {
      ViewState v = stored_->View(mode, t, prompts);
      v.results.progress = progress_;
      return v;
    }
    ViewState v = live_;
    v.mode = mode;
    v.source = "session " + std::to_string(session_id_) + " on " + credentials_.server;
    if (local_) v.source += ", the avatar from the agent on this PC";
    v.status = status_;
    if (mode == Mode::kCalibrate) v.expert.reset();
    if (mode == Mode::kExpert) v.player.reset();
    if (mode == Mode::kResults)
      v.results.feedback_error = "the results come when the session is finished";
    if (prompts) {
      prompts->insert(prompts->end(), pending_.begin(), pending_.end());
      pending_.clear();
    }
    return v;
  }
  double Duration(Mode mode) const override ABSL_LOCKS_EXCLUDED(mutex_) {
    MutexLock lock(mutex_);
    return stored_ && (mode == Mode::kResults || mode == Mode::kPlayback) ? stored_->Duration(mode)
                                                                          : 0.0;
  }
  double TypicalTime(Mode) const override { return 0; }
  Mode DefaultMode() const override ABSL_LOCKS_EXCLUDED(mutex_) {
    MutexLock lock(mutex_);
    return mode_;
  }
  bool CanCalibrate() const override { return true; }

  std::string RequestReset(ResetKind kind, double countdown_s) override {
    grpc::ClientContext ctx;
    Authorise(ctx, credentials_.token, true);
    v1::CalibrationRequest req;
    req.set_session_id(session_id_);
    req.set_kind(kind == ResetKind::kFull ? v1::CALIBRATION_KIND_FULL_RESET
                                          : v1::CALIBRATION_KIND_HEADING_RESET);
    req.set_countdown_s(static_cast<float>(countdown_s));
    v1::CalibrationResponse resp;
    const grpc::Status s = sessions_->RequestCalibration(&ctx, req, &resp);
    if (!s.ok()) return "reset not sent: " + GrpcError(s);
    return resp.delivered() ? "reset sent to the capture agent" : "no capture agent is connected";
  }

 private:
  void Run() ABSL_LOCKS_EXCLUDED(mutex_) {
    // Home is the server connected to; a replica that does not run the session names the one that
    // does (emotion/client/replica.h), and the next watch goes there.
    client::StreamRoute route(credentials_.server);
    std::unique_ptr<v1::Sessions::Stub> at_replica;  // to `replica`, while the route is not home
    std::string replica;
    for (;;) {
      if (route.at_home()) {
        at_replica.reset();
        replica.clear();
      } else if (route.target() != replica) {
        v1::ChannelOptions channel;
        channel.server = route.target();
        channel.ca_pem = credentials_.ca_pem;
        at_replica = v1::Sessions::NewStub(v1::OpenChannel(channel));
        replica = route.target();
      }
      v1::Sessions::Stub& sessions = at_replica ? *at_replica : *sessions_;
      grpc::ClientContext ctx;
      Authorise(ctx, credentials_.token, false);
      v1::WatchRequest req;
      req.set_session_id(session_id_);
      req.set_max_event_rate_hz(static_cast<float>(max_event_rate_hz_));
      {
        MutexLock lock(mutex_);
        if (stop_) return;
        context_ = &ctx;
        switching_ = false;
        req.set_without_player(local_);
        watching_without_player_ = local_;
      }
      std::unique_ptr<grpc::ClientReader<v1::WatchEvent>> reader = sessions.Watch(&ctx, req);
      v1::WatchEvent event;
      while (reader->Read(&event)) {
        route.Settled();  // it answered: this replica runs the session
        Handle(event);
      }
      const grpc::Status s = reader->Finish();
      MutexLock lock(mutex_);
      context_ = nullptr;
      if (stop_) return;
      if (finished_) {
        status_ = "session finished";
        changed_.NotifyAll();
        return;
      }
      if (switching_ && s.error_code() == grpc::StatusCode::CANCELLED) {
        // Cancelled to take the player's frames from the agent, or from the server again.
        continue;
      }
      // Sent to the session's owner: there at once. Anything else: home again, after the delay.
      if (route.Follow(ctx, s)) continue;
      status_ = "watch stream ended (" + GrpcError(s) + "); reconnecting";
      changed_.NotifyAll();
      changed_.WaitFor(lock, kReconnectDelay,
                       [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) { return stop_; });
    }
  }

  void Handle(const v1::WatchEvent& e) ABSL_LOCKS_EXCLUDED(mutex_) {
    MutexLock lock(mutex_);
    if (e.has_session()) {
      const v1::Session& s = e.session();
      mode_ = ModeFromSession(s.mode());
      if (!routine_ || routine_->id != s.routine_id()) {
        Result<Routine> r = BuiltinRoutine(s.routine_id().substr(0, kMaxInfoStringBytes));
        if (r.ok()) {
          routine_ = std::move(r).value();
          live_.title = routine_->title;
          live_.milestone_count = static_cast<std::uint32_t>(routine_->milestones.size());
        } else {
          status_ = r.status().message();
        }
      }
      live_.completed = s.milestones_completed();
      // 0 from a server before 0.5: all ten.
      if (const auto worn = SegmentSet::FromBits(s.worn_segments());
          worn && worn->Has(Segment::kPelvis)) {
        live_.player_worn = *worn;
      }
      have_session_ = true;
      if (s.state() == v1::SESSION_STATE_FINISHED && !finished_) {
        finished_ = true;
        live_.finished = true;
        const std::string routine_id = s.routine_id();
        lock.Unlock();  // the fetch takes a while; the views go on meanwhile
        Result<std::unique_ptr<OfflineSession>> stored =
            OpenStoredSession(channel_, *history_, credentials_.token, session_id_, routine_id,
                              "session " + std::to_string(session_id_));
        std::vector<ProgressPoint> progress = FetchProgress(*history_, credentials_.token);
        lock.Lock();
        if (stored.ok()) {
          stored_ = std::move(stored).value();
          progress_ = std::move(progress);
        } else {
          status_ = "results: " + stored.status().message();
        }
      }
      changed_.NotifyAll();
    } else if (e.has_player() || e.has_expert() || e.has_gate()) {
      // A frame event: any of the three, together (sessions.proto, WatchEvent).
      if (e.has_player() && !local_) SetPose(e.player(), live_.player);
      if (e.has_expert()) SetPose(e.expert(), live_.expert);
      if (e.has_gate()) SetGate(e.gate());
      if (e.has_expert() && mode_ == Mode::kExpert && expert_cue_ <= live_.milestone_count &&
          e.session_time_s() >= expert_cue_due_s_) {
        CueExpert(expert_cue_, expert_cue_due_s_);
      }
      changed_.NotifyAll();
    } else if (e.has_milestone()) {
      if (std::optional<CoachEvent> m = v1::CoachEventFromProto(e.milestone())) OnCoachEvent(*m);
    } else if (e.has_sensors()) {
      live_.sensors = SensorsFromProto(e.sensors());
    }
  }

  // The agent's local pose stream, reconnecting every second while the session lasts.
  void RunLocal() ABSL_LOCKS_EXCLUDED(mutex_) {
    if (!agent_) return;
    for (;;) {
      // A challenge per call: the agent's nonce and ours, so that neither proof is any use again.
      v1::PoseChallenge challenge;
      {
        grpc::ClientContext ask;
        ask.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
        if (!agent_->Challenge(&ask, v1::PoseChallengeRequest(), &challenge).ok() ||
            !client::IsLocalPoseNonce(challenge.agent_nonce())) {
          challenge.clear_agent_nonce();
        }
      }
      const std::string client_nonce = client::NewLocalPoseNonce();
      grpc::ClientContext ctx;
      // Never the token itself: whatever listens on the port learns only this call's proof.
      v1::Authorize(ctx, client::LocalPoseProof(credentials_.token, client::LocalPoseKey::kClient,
                                                challenge.agent_nonce(), client_nonce));
      {
        MutexLock lock(mutex_);
        if (stop_ || finished_) return;
        local_context_ = &ctx;
      }
      v1::PoseWatchRequest req;
      req.set_max_rate_hz(static_cast<float>(
          max_event_rate_hz_ <= 0 ? 0.0 : std::clamp(max_event_rate_hz_, 1.0, 1000.0)));
      req.set_agent_nonce(challenge.agent_nonce());
      req.set_client_nonce(client_nonce);
      std::unique_ptr<grpc::ClientReader<v1::PoseUpdate>> reader = agent_->WatchPose(&ctx, req);
      v1::PoseUpdate update;
      bool proven = false;
      const std::string agent_proof = client::LocalPoseProof(
          credentials_.token, client::LocalPoseKey::kAgent, challenge.agent_nonce(), client_nonce);
      while (reader->Read(&update)) {
        // The agent's answer must prove it holds the same log-in before a frame of it is drawn.
        proven = proven || AgentProven(ctx, agent_proof);
        if (!proven) {
          ctx.TryCancel();
          break;
        }
        HandleLocal(update);
      }
      // Refused (another player's agent), gone or never there: the server's frames meanwhile.
      (void)reader->Finish();
      MutexLock lock(mutex_);
      local_context_ = nullptr;
      if (stop_) return;
      SetLocal(false);
      changed_.WaitFor(lock, kReconnectDelay,
                       [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) { return stop_; });
    }
  }

  static bool AgentProven(const grpc::ClientContext& ctx, const std::string& expected) {
    const auto& metadata = ctx.GetServerInitialMetadata();
    const auto it = metadata.find(client::kAgentProofHeader);
    return it != metadata.end() &&
           client::SameSecret(std::string_view(it->second.data(), it->second.size()), expected);
  }

  void HandleLocal(const v1::PoseUpdate& update) ABSL_LOCKS_EXCLUDED(mutex_) {
    MutexLock lock(mutex_);
    // Only this session's frames, and only where the player is live (a playback's player is
    // the stored take).
    if (update.session_id() != session_id_ || (mode_ != Mode::kLive && mode_ != Mode::kCalibrate)) {
      SetLocal(false);
      return;
    }
    Result<Frame> pose = v1::FrameFromProto(update.frame());
    if (!pose.ok()) {
      status_ = "ignored a frame from the agent: " + pose.status().message();
      return;
    }
    live_.player = pose->pose;
    SetLocal(true);
    changed_.NotifyAll();
  }

  // A milestone event of the stream, as the coach made it: spoken, and the live state updated.
  void OnCoachEvent(const CoachEvent& m) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
    using Kind = CoachEvent::Kind;
    const Milestone* ms = MilestoneOf(m.milestone);
    if (m.kind == Kind::kMilestoneReached && ms && mode_ == Mode::kExpert) {
      // An expert playback stream marks the expert's arrival; the description was spoken as it
      // set off (late now if that frame never came), and the next is due when this hold ends.
      CueExpert(m.milestone, m.time_s);
      expert_cue_ = m.milestone + 1;
      expert_cue_due_s_ = m.time_s + ms->hold_s;
    } else if (m.kind == Kind::kMilestoneReached && ms) {
      Say(m.time_s, ReachedPrompt(*ms));
      SetMilestone(m.milestone);
      live_.waiting = true;
      live_.hint.clear();
    } else if (m.kind == Kind::kAssist && ms) {
      live_.hint = m.hint;
      if (!live_.hint.empty()) Say(m.time_s, AssistPrompt(live_.hint));
    } else if (m.kind == Kind::kMilestoneCompleted && ms) {
      Say(m.time_s, m.skipped ? SkippedPrompt() : CompletedPrompt(*ms));
      if (m.skipped && (live_.skipped.empty() || live_.skipped.back() < m.milestone)) {
        live_.skipped.push_back(m.milestone);
      }
      live_.completed = std::max(live_.completed, m.milestone);
      live_.waiting = false;
      live_.errors.reset();
      live_.worst.clear();
      live_.hint.clear();
      live_.tried_s = 0;
      SetMilestone(std::min(m.milestone + 1, live_.milestone_count));
    } else if (m.kind == Kind::kFinished && routine_) {
      Say(m.time_s, FinishedPrompt(*routine_));
      live_.finished = true;
    }
  }

  // Where the player's frames come from; a change starts the watch over, asking for them or not.
  void SetLocal(bool local) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
    if (local_ == local) return;
    local_ = local;
    if (context_ && watching_without_player_ != local) {
      switching_ = true;
      context_->TryCancel();
    }
  }

  void Say(double session_time_s, std::string text) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
    if (pending_.size() == kMaxPendingPrompts) pending_.erase(pending_.begin());
    pending_.push_back({session_time_s, std::move(text)});
  }

  // Expert playback: milestone k's description, once, and the banner names k from now on.
  void CueExpert(std::uint32_t k, double session_time_s) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
    const Milestone* m = MilestoneOf(k);
    if (!m) return;
    if (k > expert_cued_) {
      Say(session_time_s, ReachedPrompt(*m));
      expert_cued_ = k;
    }
    SetMilestone(k);
  }

  void SetPose(const v1::PoseFrame& frame, std::optional<Pose>& into)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
    Result<Frame> pose = v1::FrameFromProto(frame);
    if (!pose.ok()) {
      status_ = "ignored a frame: " + pose.status().message();
      return;
    }
    into = pose->pose;
  }
  void SetGate(const v1::GateState& proto) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
    Result<GateState> gate = v1::GateStateFromProto(proto);
    if (!gate.ok()) {
      status_ = "ignored a gate state: " + gate.status().message();
      return;
    }
    SetMilestone(gate->milestone);  // first: it sets the milestone's own tolerance
    live_.errors = gate->segments;
    live_.worst = WorstSegmentSentences(gate->segments, 3);
    live_.held_s = gate->held_s;
    live_.hold_progress = gate->hold_progress;
    live_.tried_s = gate->tried_s;
    live_.hint = gate->hint;
    if (gate->tolerance_deg > 0) live_.tolerance_deg = gate->tolerance_deg;
    live_.waiting = true;
  }
  const Milestone* MilestoneOf(std::uint32_t k) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
    if (!routine_ || k < 1 || k > routine_->milestones.size()) return nullptr;
    return &routine_->milestones[k - 1];
  }

  void SetMilestone(std::uint32_t k) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
    const Milestone* m = MilestoneOf(k);
    if (!m) return;
    live_.milestone = k;
    live_.milestone_title = m->title;
    live_.instruction = m->instruction;
    live_.tolerance_deg = m->gate.tolerance_deg;
    live_.milestone_tolerance_deg = m->gate.tolerance_deg;
    live_.hold_s = m->gate.hold_s;
  }

  const std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Sessions::Stub> sessions_;
  std::unique_ptr<v1::History::Stub> history_;
  std::unique_ptr<v1::CaptureAgent::Stub> agent_;  // none: the server's frames only
  const client::Connection credentials_;
  const std::int64_t session_id_;
  const double max_event_rate_hz_;

  mutable Mutex mutex_;
  CondVar changed_;
  bool stop_ ABSL_GUARDED_BY(mutex_) = false;
  // The running Watch call, to cancel it.
  grpc::ClientContext* context_ ABSL_GUARDED_BY(mutex_) = nullptr;
  grpc::ClientContext* local_context_ ABSL_GUARDED_BY(mutex_) = nullptr;  // the agent's stream
  // The agent sends this session's frames: the avatar is drawn from them.
  bool local_ ABSL_GUARDED_BY(mutex_) = false;
  bool watching_without_player_ ABSL_GUARDED_BY(mutex_) = false;  // what the running watch asked
  bool switching_ ABSL_GUARDED_BY(mutex_) = false;  // the watch was cancelled to ask again
  bool have_session_ ABSL_GUARDED_BY(mutex_) = false;
  bool finished_ ABSL_GUARDED_BY(mutex_) = false;
  Mode mode_ ABSL_GUARDED_BY(mutex_) = Mode::kLive;
  std::optional<Routine> routine_ ABSL_GUARDED_BY(mutex_);
  ViewState live_ ABSL_GUARDED_BY(mutex_);
  std::string status_ ABSL_GUARDED_BY(mutex_);
  std::vector<Prompt> pending_ ABSL_GUARDED_BY(mutex_);
  // Expert playback: the next milestone to cue and when (the take's start for the first), and the
  // last one cued, so that a stream that starts over after a reconnect does not repeat them.
  std::uint32_t expert_cue_ ABSL_GUARDED_BY(mutex_) = 1;
  double expert_cue_due_s_ ABSL_GUARDED_BY(mutex_) = 0;
  std::uint32_t expert_cued_ ABSL_GUARDED_BY(mutex_) = 0;
  std::unique_ptr<OfflineSession> stored_ ABSL_GUARDED_BY(mutex_);
  std::vector<ProgressPoint> progress_ ABSL_GUARDED_BY(mutex_);
  std::thread worker_;  // last: start after everything they use
  std::thread local_worker_;
};

}  // namespace

Result<client::Connection> ConnectFor(const RemoteOptions& o) {
  client::ConnectOptions connect;
  connect.server = o.server;
  connect.token_file = o.token_file;
  connect.ca_file = o.ca_file;
  return client::Connect(connect);
}

Result<std::unique_ptr<WatchSession>> OpenWatchSession(const RemoteOptions& o) {
  Result<client::Connection> credentials = ConnectFor(o);
  if (!credentials.ok()) return credentials.status();
  const std::shared_ptr<grpc::Channel> channel = credentials->channel;
  if (!o.history) {
    std::shared_ptr<grpc::Channel> agent;
    if (o.agent != "off") {
      // Loopback, plaintext: the agent's stream never leaves this PC.
      v1::ChannelOptions local;
      local.server = o.agent.empty() ? client::kDefaultLocalPoseAddress : o.agent;
      local.reconnect_backoff = std::chrono::seconds(1);  // an agent started after the client
      agent = v1::OpenChannel(local);
    }
    auto live =
        std::make_unique<LiveSession>(channel, agent, *credentials, o.session, o.max_event_rate_hz);
    live->AwaitFirstEvent();
    return std::unique_ptr<WatchSession>(std::move(live));
  }
  auto history = v1::History::NewStub(channel);
  std::int64_t session = 0;
  grpc::ClientContext ctx;
  Authorise(ctx, credentials->token, true);
  v1::ListSessionsRequest req;
  v1::ListSessionsResponse resp;
  const grpc::Status s = history->ListSessions(&ctx, req, &resp);
  if (!s.ok())
    return Status::FailedPrecondition("ListSessions on " + credentials->server + ": " +
                                      GrpcError(s));
  std::vector<SessionRow> rows;
  for (const v1::Session& ses : resp.sessions()) {
    if (rows.size() == kMaxHistorySessions) break;
    if (ses.durable_sequence() == 0) continue;  // nothing recorded to show
    rows.push_back({ses.id(), ses.started_unix(), ses.routine_id().substr(0, kMaxInfoStringBytes),
                    v1::SessionStateName(ses.state()),
                    std::isfinite(ses.score()) ? ses.score() : 0.0});
    // The one asked for, else the newest.
    if (o.session != 0 ? ses.id() == o.session : ses.id() > session) session = ses.id();
  }
  std::sort(rows.begin(), rows.end(),
            [](const SessionRow& a, const SessionRow& b) { return a.id < b.id; });
  if (session == 0 || (o.session != 0 && session != o.session)) {
    return Status::NotFound(o.session ? "session " + std::to_string(o.session) +
                                            " is not in your history (or has no frames)"
                                      : std::string("your history has no session with frames"));
  }
  std::vector<ProgressPoint> progress = FetchProgress(*history, credentials->token);
  auto browser = std::make_unique<HistorySession>(channel, std::move(history), credentials->token,
                                                  std::move(rows), std::move(progress));
  if (std::string problem = browser->OpenSession(session); !problem.empty()) {
    return Status::FailedPrecondition(problem);
  }
  return std::unique_ptr<WatchSession>(std::move(browser));
}

}  // namespace emotion::render

#include "server/live/session_hub.h"

#include <algorithm>
#include <cstdio>

#include "ops/log.h"

namespace emotion::server {

SessionHub::~SessionHub() { Shutdown(); }

void SessionHub::Start(IngestWriter* writer) {
  writer_ = writer;
  ticker_ = std::thread([this] { RunAckTicker(); });
  finisher_ = std::make_unique<Finisher>(store_, *writer, metrics_);
  finisher_->Start([this](std::int64_t id) { return FinishQueued(id); });
}

void SessionHub::Lead(std::string owner) {
  writer_->Lead(owner);
  LeaseKeeper* keeper;
  {
    MutexLock lock(mu_);
    LeaseKeeper::Sessions& sessions = *this;  // the private base, reachable here
    leases_ = std::make_unique<LeaseKeeper>(
        store_.leases(),
        LeaseKeeper::Options{std::move(owner), options_.lease_ttl, options_.lease_renew}, sessions,
        metrics_);
    keeper = leases_.get();
  }
  keeper->Start();
}

std::string SessionHub::owner() const {
  MutexLock lock(mu_);
  return leases_ ? leases_->owner() : std::string();
}

std::vector<LeaseKeeper::Running> SessionHub::RunningNow() {
  std::vector<LeaseKeeper::Running> running;
  MutexLock lock(mu_);
  running.reserve(live_.size());
  for (const auto& [id, live] : live_) running.push_back({id, live->load});
  return running;
}

bool SessionHub::InUse(std::int64_t session_id) {
  MutexLock lock(mu_);
  return live_.contains(session_id) || loading_.contains(session_id);
}

void SessionHub::NotOurs(const LeaseKeeper::Running& running) {
  const std::int64_t id = running.session_id;
  std::shared_ptr<Live> live;
  {
    MutexLock lock(mu_);
    auto it = live_.find(id);
    // Gone, or loaded again since (with its lease taken again): nothing to do.
    if (it == live_.end() || it->second->load != running.load) return;
    live = it->second;
  }
  {
    MutexLock lock(live->mu);
    const LiveSession& s = *live->session;
    // Over, or done and with the finisher: their state changes here, not elsewhere.
    if (IsOver(s.record().state) || s.finished()) return;
  }
  auto record = store_.sessions().GetSession(id);
  if (!record.ok()) return;  // the next renewal looks again
  if (IsOver(record->state)) {
    // Ended from another replica (an end, or a new session for the patient).
    {
      MutexLock lock(live->mu);
      if (live->agent) {
        live->agent->Close(
            ApiStatus::FailedPrecondition("session " + std::to_string(id) + " was ended"),
            /*discard=*/true);
      }
      MarkEnded(*live);
    }
    MaybeForget(id);
  } else {
    Drop(id, ApiStatus::Unavailable("session " + std::to_string(id) +
                                    " moved to another replica: connect again"));
  }
}

void SessionHub::Drop(std::int64_t session_id, const ApiStatus& why) {
  std::shared_ptr<Live> live;
  {
    MutexLock lock(mu_);
    auto it = live_.find(session_id);
    if (it == live_.end()) return;
    live = it->second;
    live_.erase(it);
    MutexLock session_lock(live->mu);
    live->forgotten = true;
  }
  if (metrics_) metrics_->LeasesLost(1);
  MutexLock lock(live->mu);
  if (live->agent) live->agent->Close(why, /*discard=*/true);
  live->agent.reset();
  for (auto& w : live->watchers) w->Close(why, /*discard=*/true);
  live->watchers.clear();
}

void SessionHub::OnLostLease(std::int64_t session_id) {
  Drop(session_id, ApiStatus::Unavailable("session " + std::to_string(session_id) +
                                          " moved to another replica: connect again"));
}

bool SessionHub::FinishQueued(std::int64_t session_id) {
  std::shared_ptr<Live> live;
  {
    MutexLock lock(mu_);
    auto it = live_.find(session_id);
    // Dropped (another replica runs it now, and finishes it there) or not loaded: nothing here.
    if (it == live_.end()) return true;
    live = it->second;
  }
  bool finished;
  bool lost = false;
  {
    MutexLock session_lock(live->mu);
    finished = Finish(*live, session_lock, &lost);
  }
  if (lost) {
    Drop(session_id,
         ApiStatus::Unavailable("session " + std::to_string(session_id) + " is not run here now"));
  } else if (finished) {
    MaybeForget(session_id);
  }
  return finished;
}

void SessionHub::RunAckTicker() {
  MutexLock lock(mu_);
  auto next_ack = std::chrono::steady_clock::now() + options_.ack_interval;
  while (!shutting_down_) {
    ticker_wake_.WaitFor(
        lock, std::min<std::chrono::milliseconds>(options_.watch_tick, options_.ack_interval),
        [&] { return shutting_down_.load(); });
    std::vector<std::shared_ptr<Live>> all;
    all.reserve(live_.size());
    for (auto& [id, live] : live_) all.push_back(live);
    LeaseKeeper* leases = leases_.get();
    lock.Unlock();
    const SteadyTime now = std::chrono::steady_clock::now();
    // A renewal that hangs (a database that stopped answering) must not keep sessions here past
    // their leases: another replica may take them once they expire.
    const bool unvouched = leases && !leases->Vouched(now);
    const bool ack = now >= next_ack;
    if (ack) next_ack = now + options_.ack_interval;
    for (auto& live : all) {
      MutexLock session_lock(live->mu);
      if (ack && live->agent) live->agent->PushAck(live->session->record().durable_sequence);
      // Frames a paced watcher holds go out once due even when no more come (the agent paused,
      // or its batches come less often than the watcher's rate).
      for (auto& w : live->watchers) w->Tick(now);
    }
    if (unvouched) {
      for (auto& live : all) {
        std::int64_t id;
        {
          MutexLock session_lock(live->mu);
          id = live->session->record().id;
        }
        Drop(id, ApiStatus::Unavailable("this replica lost the database; connect again"));
      }
    }
    lock.Lock();
  }
}

std::size_t SessionHub::live_count() const {
  MutexLock lock(mu_);
  return live_.size();
}

ServerMetrics::Now SessionHub::Census() const {
  ServerMetrics::Now now;
  MutexLock lock(mu_);
  for (const auto& [id, live] : live_) {
    MutexLock session_lock(live->mu);
    const auto mode = static_cast<std::size_t>(live->session->record().mode);
    if (mode >= 1 && mode <= now.sessions_by_mode.size()) ++now.sessions_by_mode[mode - 1];
    if (live->agent) ++now.agents;
    now.watchers += live->watchers.size();
  }
  if (leases_) now.leases_held = live_.size();
  return now;
}

void SessionHub::MaybeForget(std::int64_t session_id) {
  MutexLock lock(mu_);
  auto it = live_.find(session_id);
  if (it == live_.end()) return;
  Live& live = *it->second;
  MutexLock session_lock(live.mu);
  const LiveSession& s = *live.session;
  // Frames received but not yet durable would be missing from a reload: wait for the writer
  // (OnDurable calls again).
  const bool all_durable = s.record().durable_sequence >= s.last_sequence();
  const bool finishing = s.finished() && !IsOver(s.record().state);  // queued for the finisher
  if (live.agent || !live.watchers.empty() || !all_durable || finishing ||
      s.record().state == SessionState::kActive) {
    return;
  }
  live.forgotten = true;
  live_.erase(it);
}

std::shared_ptr<WatchQueue> SessionHub::NewWatchQueue(WatchPreferences preferences,
                                                      std::int64_t account_id) const {
  return std::make_shared<WatchQueue>(preferences, options_.watcher_frame_capacity,
                                      options_.watcher_essential_capacity, account_id);
}

ApiResult<std::shared_ptr<SessionHub::Live>> SessionHub::Load(std::int64_t session_id,
                                                              std::string* elsewhere) {
  // Counted in loading_ from here on: an End meanwhile marks it there (End), and with leases
  // the LeaseKeeper does not give back the lease of a session being loaded (InUse).
  struct Loading {
    SessionHub& hub;
    std::int64_t id;
    bool on = false;
    ~Loading() {
      if (!on) return;
      MutexLock lock(hub.mu_);
      if (--hub.loading_[id].loads == 0) hub.loading_.erase(id);
    }
  } loading{*this, session_id};
  LeaseKeeper* leases;
  {
    MutexLock lock(mu_);
    if (shutting_down_) return ApiStatus::Unavailable("the server is shutting down");
    if (auto it = live_.find(session_id); it != live_.end()) return it->second;
    leases = leases_.get();
    ++loading_[session_id].loads;
    loading.on = true;
  }
  // With leases the session runs here only once its lease is this replica's, and its take is
  // read after that: the replica before stores no frame of it once the lease is taken.
  if (leases) {
    if (ApiStatus st = leases->Take(session_id, elsewhere); !st.ok()) return st;
  }
  // Read and replay the take without the hub's lock: for a long take that takes a while, and the
  // ack ticker, the writer's OnDurable and every other session's attach wait for mu_.
  auto record = store_.sessions().GetSession(session_id);
  if (!record.ok()) return record.status();
  auto routine = routines_.Get(record->routine_id);
  if (!routine.ok()) return routine.status();
  auto session = LiveSession::Create(*record, (*routine)->routine, (*routine)->expert);
  if (!session.ok()) return session.status();
  // A chunk at a time, so that loading a long take does not hold all of it in memory.
  for (std::uint64_t after = 0;;) {
    auto stored = store_.takes().ReadTake(session_id, after, kChunkFrames);
    if (!stored.ok()) return stored.status();
    if (stored->empty()) break;
    if (ApiStatus st = (*session)->Replay(*stored); !st.ok()) return st;
    after = stored->back().sequence;
  }
  if (options_.on_replayed) options_.on_replayed(session_id);

  MutexLock lock(mu_);
  if (shutting_down_) return ApiStatus::Unavailable("the server is shutting down");
  // Loaded meanwhile by another caller: theirs is the one in use.
  if (auto it = live_.find(session_id); it != live_.end()) return it->second;
  // End() stores the state before it looks for the session here. One that looked while we read
  // and replayed found it in loading_ and marked it there; one that looks from now on finds it
  // in live_. Nothing is read from the database under mu_.
  if (loading_[session_id].ended) (*session)->record().state = SessionState::kEnded;
  const bool unfinished = (*session)->finished() && !IsOver((*session)->record().state);
  auto live = std::make_shared<Live>();
  live->session = std::move(*session);
  live->load = ++loads_;
  live_[session_id] = live;
  if (unfinished) {
    // The stored take finished the routine, but the feedback never was: the server stopped
    // between the last frame's commit and the feedback (kill -9, or SIGTERM after the finisher
    // had stopped). Replaying the take found the end again; finish it now.
    finisher_->Add(session_id);
  }
  return live;
}

ApiResult<SessionHub::Attached> SessionHub::AttachAgent(std::int64_t session_id,
                                                        std::shared_ptr<AgentChannel> agent,
                                                        SegmentSet worn, std::string* elsewhere) {
  for (;;) {
    auto live = Load(session_id, elsewhere);
    if (!live.ok()) return live.status();
    MutexLock lock((*live)->mu);
    if (!(*live)->forgotten) return AttachLocked(session_id, *live, worn, std::move(agent));
    // Dropped between Load and the lock: load it again.
  }
}

ApiResult<SessionHub::Attached> SessionHub::AttachLocked(std::int64_t session_id,
                                                         const std::shared_ptr<Live>& live,
                                                         SegmentSet worn,
                                                         std::shared_ptr<AgentChannel> agent) {
  if (shutting_down_) return ApiStatus::Unavailable("the server is shutting down");
  LiveSession& s = *live->session;
  if (IsOver(s.record().state)) {
    return ApiStatus::FailedPrecondition("session " + std::to_string(session_id) +
                                         " is over; start a new one");
  }
  if (s.record().mode == SessionMode::kExpertPlayback ||
      s.record().mode == SessionMode::kPlayerPlayback) {
    // The server plays these to their watchers; frames from an agent have no place in them (and
    // would mark the playback active).
    return ApiStatus::FailedPrecondition("session " + std::to_string(session_id) +
                                         " is a playback: it takes no frames; start a live or "
                                         "calibrate session for the agent");
  }
  if (s.finished()) {
    // The finisher has it (it may be storing the feedback right now, without the lock): an
    // agent attached now would mark it active again behind the finisher's back.
    return ApiStatus::FailedPrecondition("session " + std::to_string(session_id) +
                                         " has finished its routine; start a new one");
  }
  // What this agent wears: checked against the routine first, then stored, before anything else
  // changes (docs/server.md, "Fewer than ten sensors").
  const SegmentSet worn_before = s.record().worn;
  const bool worn_changed = worn != worn_before;
  if (worn_changed) {
    if (ApiStatus st = s.SetWorn(worn); !st.ok()) return st;
    if (ApiStatus st = store_.sessions().SetWorn(session_id, worn); !st.ok()) {
      (void)s.SetWorn(worn_before);  // it held before, with no frame since
      return st;
    }
  }
  // The database first: when it fails nothing has changed (the worn set is put back), and the
  // agent before (if any) keeps the session.
  const bool resumed = s.record().state != SessionState::kActive;
  if (resumed) {
    if (ApiStatus st = store_.sessions().SetSessionState(session_id, SessionState::kActive);
        !st.ok()) {
      if (worn_changed) {
        (void)s.SetWorn(worn_before);
        (void)store_.sessions().SetWorn(session_id, worn_before);
      }
      return st;
    }
  }
  if (live->agent) {
    live->agent->Close(ApiStatus::FailedPrecondition("another agent has taken this session over"),
                       /*discard=*/true);
  }
  // The writer tells the hub of a commit just after making it: an agent that comes in between
  // is told what the database holds, or it would send frames again that are stored.
  if (auto stored = store_.sessions().GetSession(session_id);
      stored.ok() && stored->durable_sequence > s.record().durable_sequence) {
    s.record().durable_sequence = stored->durable_sequence;
  }
  live->agent = std::move(agent);
  s.BeginStream();
  s.record().state = SessionState::kActive;
  // Watchers draw the segments nobody wears grey: they hear of a new worn set at once.
  if (resumed || worn_changed) BroadcastSession(*live);
  Attached out;
  out.live = live;
  out.record = s.record();
  out.durable_sequence = s.record().durable_sequence;
  out.last_time_s = s.last_time_s();
  return out;
}

ApiStatus SessionHub::IngestFrames(const std::shared_ptr<Live>& live_ptr, AgentChannel& agent,
                                   std::span<IncomingFrame> frames, std::uint64_t* refused) {
  Live& live = *live_ptr;
  MutexLock lock(live.mu);
  if (live.agent.get() != &agent) {
    return ApiStatus::FailedPrecondition("another agent has taken this session over");
  }
  std::vector<SessionEventPtr> outbox;
  bool finished = false;
  ApiStatus status;
  const std::uint64_t before = live.session->record().frame_count;
  for (IncomingFrame& frame : frames) {
    status = IngestOne(live, agent, frame, outbox, finished);
    if (!status.ok()) {
      // Only the coach's checks of the frame itself refuse with INVALID_ARGUMENT (Accept).
      if (refused && status.code() == ApiCode::kInvalidArgument) *refused = frame.sequence;
      break;
    }
  }
  // New frames only: a frame sent again (a resumed agent) was counted when it came first.
  const std::uint64_t taken = live.session->record().frame_count - before;
  if (metrics_ && taken > 0) metrics_->FramesReceived(taken);
  // What the frames taken produced goes out even when a later one was refused.
  Broadcast(live, outbox);
  if (finished) {
    // The feedback takes a while (up to a second for a long take): not on a gRPC thread.
    finisher_->Add(live.session->record().id);
  }
  return status;
}

ApiStatus SessionHub::IngestOne(Live& live, AgentChannel& agent, IncomingFrame& in,
                                std::vector<SessionEventPtr>& outbox, bool& finished) {
  LiveSession& s = *live.session;
  if (IsOver(s.record().state) || s.finished()) {
    agent.PushAck(s.record().durable_sequence);  // nothing more is stored; don't keep it waiting
    return ApiStatus::Ok();
  }
  const bool new_frame = in.sequence > s.last_sequence();  // not a resent one
  if (new_frame && writer_->Full()) {
    // Storage has not kept up for a long while (failing, most likely): memory must not take
    // its place. The agent keeps the frame in its spool and sends it again.
    return ApiStatus::Unavailable(
        "the server cannot store frames now (see its log); they stay "
        "with the agent, which sends them again");
  }
  if (new_frame && s.frame_count() >= options_.max_session_frames) {
    // A take's length is bounded, as everything from the network: the disk is not endless.
    // The agent's stream ends with this status.
    const std::string limit = std::to_string(options_.max_session_frames);
    (void)store_.sessions().SetSessionState(s.record().id, SessionState::kEnded);
    Broadcast(live, outbox);  // what came before, then the end
    outbox.clear();
    MarkEnded(live);
    return ApiStatus::FailedPrecondition("session " + std::to_string(s.record().id) +
                                         " reached its limit of " + limit +
                                         " frames and was ended; start a new one");
  }
  auto step = s.Accept(in.sequence, in.frame);
  if (!step.ok()) return step.status();
  if (step->duplicate) {
    agent.PushAck(s.record().durable_sequence);
    return ApiStatus::Ok();
  }
  const Frame& stored = s.last_frame();
  writer_->Append(s.record().id, live.load, in.sequence, stored, s.completed());
  s.record().milestones_completed = s.completed();
  s.record().last_time_s = stored.time_s;

  if (!live.watchers.empty()) {
    // From the checked frame (renormalised quaternions), not the wire's.
    FrameUpdate update;
    update.player_sequence = in.sequence;
    update.player = stored;
    if (step->has_expert) {
      update.expert_index = step->expert_frame;
      update.expert = s.expert().frames[step->expert_frame];
    }
    if (step->gate && step->gate_due) {
      update.gate = std::move(step->gate);
      update.gate_changed = step->gate_changed;
    }
    outbox.push_back(
        std::make_shared<SessionEvent>(SessionEvent{stored.time_s, std::move(update)}));
  }
  for (CoachEvent& e : step->events) {
    agent.PushReply(e);
    if (!live.watchers.empty()) {
      outbox.push_back(std::make_shared<SessionEvent>(SessionEvent{stored.time_s, std::move(e)}));
    }
  }
  if (step->heading_correction) {
    agent.PushReply(DriftCorrection{*step->heading_correction, step->correction_milestone});
  }
  finished = finished || step->finished;
  return ApiStatus::Ok();
}

bool SessionHub::Finish(Live& live, MutexLock& lock, bool* lost) {
  LiveSession& s = *live.session;
  const std::int64_t id = s.record().id;
  // The coach has finished, so no other frame of this session needs the lock meanwhile: the
  // take is read back and rated without it.
  Take player;
  player.info = s.info();
  const std::shared_ptr<const Take> expert = s.shared_expert();
  lock.Unlock(live.mu);
  auto feedback = finisher_->Rate(id, *expert, std::move(player));
  ApiStatus stored =
      feedback.ok() ? store_.sessions().FinishSession(id, *feedback, owner()) : feedback.status();
  lock.Lock(live.mu);
  if (!feedback.ok() && feedback.status().code() == ApiCode::kFailedPrecondition) {
    // The take itself gives no feedback: that does not get better by waiting.
    ops::Log(ops::Severity::kWarning, "feedback_failed",
             "session " + std::to_string(id) + ": no feedback: " + feedback.status().message(),
             {{"session", std::to_string(id)}});
    (void)store_.sessions().SetSessionState(id, SessionState::kEnded);
    s.record().state = SessionState::kEnded;
    BroadcastSession(live);
  } else {
    if (stored.code() == ApiCode::kFailedPrecondition) {
      // Ended meanwhile, or taken over by another replica (which finishes it from its frames):
      // nothing to store here, and nothing to run.
      ops::Log(ops::Severity::kWarning, "finish_moved",
               "session " + std::to_string(id) + ": not finished here: " + stored.message(),
               {{"session", std::to_string(id)}});
      const ApiStatus gone = ApiStatus::Unavailable(stored.message() + ": connect again");
      if (live.agent) live.agent->Close(gone, /*discard=*/true);
      for (auto& w : live.watchers) w->Close(gone, /*discard=*/true);
      live.watchers.clear();
      *lost = true;
      return true;
    }
    if (!stored.ok()) {
      ops::Log(ops::Severity::kError, "feedback_not_stored",
               "session " + std::to_string(id) +
                   ": the feedback could not be stored: " + stored.message(),
               {{"session", std::to_string(id)}});
      return false;
    }
    s.record().state = SessionState::kFinished;
    s.record().score = feedback->score;
    BroadcastSession(live);
    Broadcast(live, std::make_shared<SessionEvent>(
                        SessionEvent{s.last_time_s(), FeedbackReady{std::move(feedback->json)}}));
  }
  for (auto& w : live.watchers) w->Close();
  live.watchers.clear();
  return true;
}

void SessionHub::ReportSensors(Live& live, SensorReport report) {
  MutexLock lock(live.mu);
  Broadcast(live, std::make_shared<SessionEvent>(
                      SessionEvent{live.session->last_time_s(), std::move(report)}));
}

void SessionHub::DetachAgent(Live& live, AgentChannel& agent) {
  std::int64_t id;
  {
    MutexLock lock(live.mu);
    if (live.agent.get() != &agent) return;  // taken over meanwhile
    live.agent.reset();
    LiveSession& s = *live.session;
    id = s.record().id;
    // A session whose routine is done is the finisher's to mark finished, not interrupted: it
    // may be storing the feedback right now, without the lock.
    if (s.record().state == SessionState::kActive && !s.finished()) {
      s.record().state = SessionState::kInterrupted;
      (void)store_.sessions().SetSessionState(s.record().id, SessionState::kInterrupted);
      BroadcastSession(live);
    }
  }
  MaybeForget(id);
}

ApiResult<std::shared_ptr<SessionHub::Live>> SessionHub::AddWatcher(
    std::int64_t session_id, std::shared_ptr<WatchQueue> queue, std::string* elsewhere) {
  auto record = store_.sessions().GetSession(session_id);
  if (!record.ok()) return record.status();
  if (IsOver(record->state)) {
    // Nothing runs any more: tell what there is and close.
    queue->Push(std::make_shared<SessionEvent>(SessionEvent{0, *record}));
    if (auto feedback = store_.feedback().GetFeedback(session_id); feedback.ok()) {
      queue->Push(std::make_shared<SessionEvent>(
          SessionEvent{record->last_time_s, FeedbackReady{std::move(feedback->json)}}));
    }
    queue->Close();
    return std::shared_ptr<Live>();
  }
  for (;;) {
    auto live = Load(session_id, elsewhere);
    if (!live.ok()) return live.status();
    MutexLock lock((*live)->mu);
    if (!(*live)->forgotten) return AddWatcherLocked(session_id, *live, std::move(queue));
    // Dropped between Load and the lock: load it again.
  }
}

ApiResult<std::shared_ptr<SessionHub::Live>> SessionHub::AddWatcherLocked(
    std::int64_t session_id, const std::shared_ptr<Live>& live, std::shared_ptr<WatchQueue> queue) {
  if (shutting_down_) return ApiStatus::Unavailable("the server is shutting down");
  if (live->watchers.size() >= options_.max_watchers_per_session) {
    return ApiStatus::ResourceExhausted("session " + std::to_string(session_id) + " has " +
                                        std::to_string(live->watchers.size()) +
                                        " watchers, the most it may");
  }
  const auto own = std::count_if(live->watchers.begin(), live->watchers.end(), [&](const auto& w) {
    return w->account_id() == queue->account_id();
  });
  if (queue->account_id() != 0 &&
      static_cast<std::size_t>(own) >= options_.max_watchers_per_account) {
    return ApiStatus::ResourceExhausted("you have " + std::to_string(own) + " views of session " +
                                        std::to_string(session_id) +
                                        " open, the most one account may; close one first");
  }
  queue->Push(std::make_shared<SessionEvent>(
      SessionEvent{live->session->last_time_s(), live->session->record()}));
  if (IsOver(live->session->record().state)) {
    queue->Close();
  } else {
    queue->CountDropsIn(metrics_);
    live->watchers.push_back(std::move(queue));
  }
  return live;
}

void SessionHub::RemoveWatcher(Live& live, const WatchQueue& queue) {
  std::int64_t id;
  {
    MutexLock lock(live.mu);
    std::erase_if(live.watchers, [&](const auto& w) { return w.get() == &queue; });
    id = live.session->record().id;
  }
  MaybeForget(id);
}

ApiResult<bool> SessionHub::RequestCalibration(CalibrationOrder order) {
  const std::int64_t session_id = order.session_id;
  std::shared_ptr<Live> live;
  {
    MutexLock lock(mu_);
    if (auto it = live_.find(session_id); it != live_.end()) live = it->second;
  }
  if (!live) return false;
  MutexLock lock(live->mu);
  if (!live->agent) return false;
  return live->agent->PushCalibration(order);
}

ApiResult<SessionRecord> SessionHub::End(std::int64_t session_id) {
  auto record = store_.sessions().GetSession(session_id);
  if (!record.ok()) return record.status();
  if (IsOver(record->state)) return *record;
  if (ApiStatus s = store_.sessions().SetSessionState(session_id, SessionState::kEnded); !s.ok())
    return s;
  std::shared_ptr<Live> live;
  {
    MutexLock lock(mu_);
    if (auto it = live_.find(session_id); it != live_.end()) {
      live = it->second;
    } else if (auto loading = loading_.find(session_id); loading != loading_.end()) {
      loading->second.ended = true;  // Load read the state before this End stored it
    }
  }
  if (live) {
    MutexLock lock(live->mu);
    if (live->agent) {
      live->agent->Close(
          ApiStatus::FailedPrecondition("session " + std::to_string(session_id) + " was ended"),
          /*discard=*/true);
    }
    MarkEnded(*live);
  }
  return store_.sessions().GetSession(session_id);
}

void SessionHub::OnDurable(std::int64_t session_id, std::uint64_t sequence) {
  std::shared_ptr<Live> live;
  {
    MutexLock lock(mu_);
    if (auto it = live_.find(session_id); it != live_.end()) live = it->second;
  }
  if (!live) return;
  bool idle;
  {
    MutexLock lock(live->mu);
    if (sequence > live->session->record().durable_sequence) {
      live->session->record().durable_sequence = sequence;
    }
    idle = !live->agent && live->watchers.empty();
  }
  if (idle) MaybeForget(session_id);
}

void SessionHub::Shutdown() {
  std::map<std::int64_t, std::shared_ptr<Live>> all;
  LeaseKeeper* leases = nullptr;
  {
    MutexLock lock(mu_);
    if (shutting_down_ && !ticker_.joinable()) return;
    shutting_down_ = true;
    all = live_;
    leases = leases_.get();
  }
  ticker_wake_.NotifyAll();
  if (leases) leases->Stop();
  // The finisher may wait for the writer; with storage failing that would never end.
  if (writer_) writer_->StopWaitingOnFailure();
  if (ticker_.joinable()) ticker_.join();
  if (finisher_) finisher_->Stop();  // finishes what is queued first
  for (auto& [id, live] : all) {
    MutexLock lock(live->mu);
    if (live->agent) {
      live->agent->Close(ApiStatus::Unavailable("the server is shutting down"), /*discard=*/false);
    }
    if (live->session->record().state == SessionState::kActive) {
      live->session->record().state = SessionState::kInterrupted;
    }
    BroadcastSession(*live);
    for (auto& w : live->watchers) w->Close();
  }
}

void SessionHub::Broadcast(Live& live, std::span<const SessionEventPtr> events) {
  if (events.empty()) return;
  const SteadyTime now = std::chrono::steady_clock::now();
  for (auto& w : live.watchers) w->Push(events, now);
}

void SessionHub::Broadcast(Live& live, SessionEventPtr event) {
  Broadcast(live, std::span<const SessionEventPtr>(&event, 1));
}

void SessionHub::MarkEnded(Live& live) {
  live.session->record().state = SessionState::kEnded;
  BroadcastSession(live);
  for (auto& w : live.watchers) w->Close();
}

void SessionHub::BroadcastSession(Live& live) {
  Broadcast(live, std::make_shared<SessionEvent>(
                      SessionEvent{live.session->last_time_s(), live.session->record()}));
}

}  // namespace emotion::server

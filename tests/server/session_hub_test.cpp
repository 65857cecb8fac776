// The hub on its own (server/live/session_hub.h), with a real store and writer on a SQLite file in
// a temporary folder and no gRPC: frames in batches, what the agent and the watchers get from them,
// and a refused frame in the middle of a batch.
#include "server/live/session_hub.h"

#include <catch2/catch.hpp>
#include <chrono>
#include <memory>
#include <thread>
#include <vector>

#include "emotion/mutex.h"
#include "live_player.h"
#include "server/live/ingest_writer.h"
#include "server/live/routine_cache.h"
#include "server/store/credentials.h"
#include "server/store/store.h"
#include "sun_salutation.h"
#include "temp_dir.h"
#include "test_database.h"

namespace emotion::server {
namespace {

// A stream that takes whatever its queue has as soon as it is woken, on the waking thread, and
// keeps it for the test to look at.
template <typename Queue, typename Taken>
class Drain final : public StreamWriter {
 public:
  explicit Drain(Queue& queue) : queue_(queue) {}
  void Wake() override ABSL_LOCKS_EXCLUDED(mu_) {
    for (;;) {
      Taken taken;
      const Pull pull = queue_.Next(&taken);
      MutexLock lock(mu_);
      if (pull == Pull::kClosed) closed_ = true;
      if (pull != Pull::kItem) return;
      ++wakes_taken_;
      got_.push_back(std::move(taken));
    }
  }
  std::vector<Taken> got() const ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(mu_);
    return got_;
  }
  bool closed() const ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(mu_);
    return closed_;
  }

 private:
  Queue& queue_;
  mutable Mutex mu_;
  std::vector<Taken> got_ ABSL_GUARDED_BY(mu_);
  std::size_t wakes_taken_ ABSL_GUARDED_BY(mu_) = 0;
  bool closed_ ABSL_GUARDED_BY(mu_) = false;
};
using AgentDrain = Drain<AgentChannel, AgentMessage>;
using WatchDrain = Drain<WatchQueue, WatchOut>;

struct Rig {
  testing::TempDir dir;
  testing::TestDatabase db{dir, "hub.db"};
  std::unique_ptr<Store> store;
  std::unique_ptr<RoutineCache> routines;
  std::unique_ptr<SessionHub> hub;
  std::unique_ptr<IngestWriter> writer;
  std::int64_t player = 0;

  explicit Rig(const SessionHub::Options& options = {}) {
    Store::Options so;
    so.path = db.target();
    so.accounts.password_limits = PasswordLimits::Minimum();
    auto opened = Store::Open(so);
    REQUIRE(opened.ok());
    store = std::move(*opened);
    routines = std::make_unique<RoutineCache>(*store);
    hub = std::make_unique<SessionHub>(*store, *routines, options);
    IngestWriter::Options wo;
    wo.path = so.path;
    auto started = IngestWriter::Start(
        wo, [h = hub.get()](std::int64_t id, std::uint64_t seq) { h->OnDurable(id, seq); });
    REQUIRE(started.ok());
    writer = std::move(*started);
    hub->Start(writer.get());
    auto account = store->accounts().CreateAccount("pat", "password-1", Role::kPlayer, "Pat");
    REQUIRE(account.ok());
    player = account->id;
  }
  ~Rig() { Stop(); }
  // Before the streams' drains go: shutting down closes the queues, which wakes them.
  void Stop() {
    hub->Shutdown();
    writer->Stop();
  }
  SessionRecord NewSession(SessionMode mode = SessionMode::kLive) {
    auto s = store->sessions().CreateSession(
        {.patient_id = player, .routine_id = "sun-salutation", .mode = mode, .started_by = player});
    REQUIRE(s.ok());
    return *s;
  }
};

template <typename Predicate>
bool WaitFor(Predicate done, std::chrono::seconds limit = std::chrono::seconds(20)) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

std::vector<IncomingFrame> Batch(const Take& take, std::size_t from, std::size_t count) {
  std::vector<IncomingFrame> frames;
  for (std::size_t i = from; i < from + count && i < take.frames.size(); ++i) {
    Frame f = take.frames[i];
    f.milestone = 0;
    frames.push_back({i + 1, f});
  }
  return frames;
}

TEST_CASE("hub: a routine in batches of frames, the agent's events, a display's and a recorder's") {
  SessionHub::Options options;
  options.watcher_frame_capacity = 100000;  // the test feeds far faster than real time
  Rig rig(options);
  const SessionRecord session = rig.NewSession();
  const testing::LiveRun run = testing::RunLive(testing::SunExpert(), testing::Sun(), {});
  REQUIRE(run.finished);
  const std::size_t n = run.take.frames.size();

  auto channel = std::make_shared<AgentChannel>();
  AgentDrain agent(*channel);
  auto attached = rig.hub->AttachAgent(session.id, channel);
  REQUIRE(attached.ok());
  channel->Attach(&agent);
  auto unpaced = rig.hub->NewWatchQueue({});
  auto display = rig.hub->NewWatchQueue({30, false});
  auto recorder = rig.hub->NewWatchQueue({30, true});
  WatchDrain w_unpaced(*unpaced), w_display(*display), w_recorder(*recorder);
  for (auto [queue, drain] : {std::pair{unpaced, &w_unpaced}, std::pair{display, &w_display},
                              std::pair{recorder, &w_recorder}}) {
    REQUIRE(rig.hub->AddWatcher(session.id, queue).ok());
    queue->Attach(drain);
  }

  constexpr std::size_t kBatch = 4;
  std::size_t batches = 0;
  for (std::size_t i = 0; i < n; i += kBatch) {
    auto frames = Batch(run.take, i, kBatch);
    REQUIRE(rig.hub->IngestFrames(attached->live, *channel, frames).ok());
    ++batches;
    // Real time for one batch in 25: the paced watchers' frames come due now and then.
    if (batches % 25 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(40));
  }
  // The finisher stores the feedback and closes the watchers.
  REQUIRE(WaitFor([&] { return w_unpaced.closed() && w_display.closed() && w_recorder.closed(); }));
  auto stored = rig.store->sessions().GetSession(session.id);
  REQUIRE(stored.ok());
  CHECK(stored->state == SessionState::kFinished);
  CHECK(stored->frame_count == n);
  CHECK(stored->milestones_completed == testing::Sun().milestones.size());

  // The agent: every milestone reached and completed, then finished, in order.
  std::vector<CoachEvent> coach;
  for (const AgentMessage& m : agent.got()) {
    if (const auto* r = std::get_if<AgentReply>(&m)) {
      if (const auto* e = std::get_if<CoachEvent>(r)) coach.push_back(*e);
    }
  }
  REQUIRE(!coach.empty());
  CHECK(coach.back().kind == CoachEvent::Kind::kFinished);
  std::size_t completed = 0;
  for (const CoachEvent& e : coach) completed += e.kind == CoachEvent::Kind::kMilestoneCompleted;
  CHECK(completed == testing::Sun().milestones.size());

  // What each watcher saw: frame events, the player frames in them, milestones, the feedback.
  struct Seen {
    std::size_t frame_events = 0, player_frames = 0, milestones = 0;
    std::uint64_t last_sequence = 0;
    bool in_order = true, feedback = false;
  };
  auto look = [](const WatchDrain& d) {
    Seen seen;
    for (const WatchOut& out : d.got()) {
      if (out.body) {
        seen.milestones += std::holds_alternative<CoachEvent>(out.body->body);
        seen.feedback = seen.feedback || std::holds_alternative<FeedbackReady>(out.body->body);
        continue;
      }
      ++seen.frame_events;
      seen.player_frames += out.frames.size();
      for (const auto& f : out.frames) {
        seen.in_order = seen.in_order && f->frame()->player_sequence > seen.last_sequence;
        seen.last_sequence = f->frame()->player_sequence;
      }
    }
    return seen;
  };
  const Seen u = look(w_unpaced), d = look(w_display), r = look(w_recorder);
  // Unpaced: one event for every frame, as before batches.
  CHECK(u.frame_events == n);
  CHECK(u.player_frames == n);
  // Paced: far fewer events; the recorder's carry every frame, the display's end on the newest.
  for (const Seen& s : {d, r}) {
    CHECK(s.frame_events < n / 4);
    CHECK(s.in_order);
    CHECK(s.last_sequence == n);
  }
  CHECK(r.player_frames == n);
  for (const Seen& s : {u, d, r}) {
    CHECK(s.milestones == coach.size());  // never dropped, never coalesced
    CHECK(s.feedback);
  }
  rig.Stop();
}

TEST_CASE("hub: a refused frame in a batch: the ones before it are stored, the error names it") {
  Rig rig;
  const SessionRecord session = rig.NewSession();
  auto channel = std::make_shared<AgentChannel>();
  AgentDrain agent(*channel);
  auto attached = rig.hub->AttachAgent(session.id, channel);
  REQUIRE(attached.ok());
  channel->Attach(&agent);

  auto frames = Batch(testing::SunExpert(), 0, 5);
  frames[3].sequence = 2;  // goes back
  const ApiStatus status = rig.hub->IngestFrames(attached->live, *channel, frames);
  CHECK(status.code() == ApiCode::kInvalidArgument);
  CHECK(status.message().find("frame sequence 2 follows 3") != std::string::npos);
  REQUIRE(rig.writer->Flush().ok());
  auto take = rig.store->takes().ReadTake(session.id, 0, 0);
  REQUIRE(take.ok());
  REQUIRE(take->size() == 3);
  CHECK(take->back().sequence == 3);
  // The agent is acked up to them (the ticker, within its interval).
  CHECK(WaitFor([&] {
    for (const AgentMessage& m : agent.got()) {
      if (const auto* ack = std::get_if<DurableAck>(&m); ack && ack->durable_sequence == 3)
        return true;
    }
    return false;
  }));
  rig.Stop();
}

TEST_CASE("hub: an end while the session is being loaded is not lost") {
  // The session is ended after Load read its state and replayed it, before it goes live.
  SessionHub* hub = nullptr;
  bool ended = false;
  SessionHub::Options options;
  options.on_replayed = [&](std::int64_t id) {
    if (ended) return;
    ended = true;
    REQUIRE(hub->End(id).ok());
  };
  Rig rig(options);
  hub = rig.hub.get();
  const SessionRecord record = rig.NewSession();
  auto channel = std::make_shared<AgentChannel>();
  auto attached = rig.hub->AttachAgent(record.id, channel);
  CHECK(ended);
  REQUIRE_FALSE(attached.ok());
  CHECK(attached.status().code() == ApiCode::kFailedPrecondition);
  // In memory as in the database: ended, and a watcher is told so.
  auto queue = rig.hub->NewWatchQueue(WatchPreferences{});
  auto watching = rig.hub->AddWatcher(record.id, queue);
  auto stored = rig.store->sessions().GetSession(record.id);
  REQUIRE(stored.ok());
  CHECK(stored->state == SessionState::kEnded);
  WatchDrain drain(*queue);
  queue->Attach(&drain);
  REQUIRE(WaitFor([&] { return drain.closed(); }));
  const auto got = drain.got();
  REQUIRE_FALSE(got.empty());
  REQUIRE(got.front().body);
  const auto* first = std::get_if<SessionRecord>(&got.front().body->body);
  REQUIRE(first);
  CHECK(first->state == SessionState::kEnded);
}

TEST_CASE("hub: a playback session takes no agent") {
  Rig rig;
  const SessionRecord session = rig.NewSession(SessionMode::kExpertPlayback);
  auto attached = rig.hub->AttachAgent(session.id, std::make_shared<AgentChannel>());
  REQUIRE_FALSE(attached.ok());
  CHECK(attached.status().code() == ApiCode::kFailedPrecondition);
  CHECK(attached.status().message().find("is a playback") != std::string::npos);
}

}  // namespace
}  // namespace emotion::server

// One live session's coach on its own (server/live/live_session.h): the order it takes frames in,
// a routine followed to its end, in one pass and resumed from stored frames, and the frames it
// holds, which do not grow with the take.
#include "server/live/live_session.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <memory>
#include <span>
#include <vector>

#include "live_player.h"
#include "sun_salutation.h"

namespace emotion::server {
namespace {

using testing::Sun;
using testing::SunExpert;

std::unique_ptr<LiveSession> NewSession(const std::vector<StoredFrame>& stored = {}) {
  SessionRecord record;
  record.id = 1;
  record.patient_id = 2;
  record.routine_id = "sun-salutation";
  record.mode = SessionMode::kLive;
  static const auto expert = std::make_shared<const Take>(SunExpert());
  auto s = LiveSession::Create(record, Sun(), expert);
  REQUIRE(s.ok());
  // In pieces, as the hub replays a long take.
  for (std::size_t i = 0; i < stored.size(); i += 7) {
    const std::size_t n = std::min<std::size_t>(7, stored.size() - i);
    REQUIRE((*s)->Replay(std::span(stored).subspan(i, n)).ok());
  }
  return std::move(*s);
}

Frame At(double t) {
  Frame f = SunExpert().frames.front();
  f.time_s = t;
  f.milestone = 0;
  return f;
}

TEST_CASE("live session: sequences increase within a stream, and a resent frame is a duplicate") {
  auto s = NewSession();
  auto zero = s->Accept(0, At(0));
  REQUIRE_FALSE(zero.ok());
  CHECK(zero.status().message().find("frame sequence 0") != std::string::npos);
  REQUIRE(s->Accept(1, At(0.00)).ok());
  REQUIRE(s->Accept(2, At(0.01)).ok());
  REQUIRE(s->Accept(3, At(0.02)).ok());
  auto back = s->Accept(2, At(0.03));
  REQUIRE_FALSE(back.ok());
  CHECK(back.status().message().find("frame sequence 2 follows 3") != std::string::npos);

  // A new stream (the agent reconnected) may send again what the server has: ignored.
  s->BeginStream();
  auto again = s->Accept(2, At(0.01));
  REQUIRE(again.ok());
  CHECK(again->duplicate);
  CHECK(s->frame_count() == 3);
  // Time must not go back past the newest frame taken.
  auto early = s->Accept(4, At(0.015));
  REQUIRE_FALSE(early.ok());
  CHECK(early.status().message().find("frame 4: sensor time") != std::string::npos);
  auto huge = s->Accept(LiveSession::kMaxSequence + 1, At(0.05));
  REQUIRE_FALSE(huge.ok());
  // A refusal ends the agent's stream; on the next one the frame may come right.
  s->BeginStream();
  REQUIRE(s->Accept(4, At(0.03)).ok());
  CHECK(s->last_sequence() == 4);
  CHECK(s->frame_count() == 4);
}

struct Fed {
  std::vector<CoachEvent> events;
  std::vector<Frame> stored;  // what the session gave to be stored
  bool finished = false;
};

Fed Feed(LiveSession& s, const Take& take, std::size_t from, std::size_t to) {
  Fed fed;
  for (std::size_t i = from; i < to && !fed.finished; ++i) {
    Frame f = take.frames[i];
    f.milestone = 0;
    auto step = s.Accept(i + 1, f);
    REQUIRE(step.ok());
    for (const CoachEvent& e : step->events) fed.events.push_back(e);
    fed.stored.push_back(s.last_frame());
    fed.finished = step->finished;
  }
  return fed;
}

TEST_CASE("live session: a player who follows the expert finishes, and resumed finishes the same") {
  const testing::LiveRun run = testing::RunLive(SunExpert(), Sun(), {});
  REQUIRE(run.finished);
  const Take& take = run.take;
  const std::size_t n = take.frames.size();

  auto whole = NewSession();
  const Fed all = Feed(*whole, take, 0, n);
  CHECK(all.finished);
  CHECK(whole->finished());
  CHECK(whole->completed() == Sun().milestones.size());
  std::size_t reached = 0, completed = 0;
  for (const CoachEvent& e : all.events) {
    reached += e.kind == CoachEvent::Kind::kMilestoneReached;
    completed += e.kind == CoachEvent::Kind::kMilestoneCompleted;
  }
  CHECK(reached == Sun().milestones.size());
  CHECK(completed == Sun().milestones.size());
  CHECK(all.events.back().kind == CoachEvent::Kind::kFinished);
  const auto player = [](const LiveSession& s, std::vector<Frame> frames) {
    Take t;
    t.info = s.info();
    t.frames = std::move(frames);
    return t;
  };
  auto feedback = ComputeFinalFeedback(SunExpert(), player(*whole, all.stored));
  REQUIRE(feedback.ok());
  // The frames stored carry the milestones completed on them.
  std::size_t marked = 0;
  for (const Frame& f : all.stored) marked += f.milestone != 0;
  CHECK(marked == Sun().milestones.size());
  CHECK(feedback->score > 0);
  // The take records what the gate did at each milestone, as the events said, and the feedback
  // goes to storage with those records.
  const std::vector<GateRecord>& gate = whole->info().gate;
  REQUIRE(gate.size() == Sun().milestones.size());
  std::size_t k = 0;
  for (const CoachEvent& e : all.events) {
    if (e.kind != CoachEvent::Kind::kMilestoneCompleted) continue;
    CAPTURE(e.milestone);
    const GateConfig& config = Sun().milestones[e.milestone - 1].gate;
    CHECK(gate[k] ==
          GateRecord{e.milestone, e.waited_s, config.hold_s, config.tolerance_deg, false});
    ++k;
  }
  CHECK(whole->info().skipped_milestones.empty());
  CHECK(ValidateInfo(whole->info()).ok());
  CHECK(feedback->gate == gate);

  // The server restarted half way: the stored frames are replayed, and the rest gives the same.
  std::vector<StoredFrame> stored;
  for (std::size_t i = 0; i < n / 2; ++i) stored.push_back({i + 1, all.stored[i]});
  const Fed first = Feed(*NewSession(), take, 0, n / 2);
  auto resumed = NewSession(stored);
  CHECK(resumed->last_sequence() == n / 2);
  CHECK(resumed->completed() == [&] {
    std::uint32_t c = 0;
    for (const CoachEvent& e : first.events) c += e.kind == CoachEvent::Kind::kMilestoneCompleted;
    return c;
  }());
  // Loaded again, it keeps the records of the milestones completed before.
  const auto& before = resumed->info().gate;
  REQUIRE(before.size() == resumed->completed());
  REQUIRE(before.size() > 0);
  CHECK(std::equal(before.begin(), before.end(), gate.begin()));
  resumed->BeginStream();
  const Fed rest = Feed(*resumed, take, n / 2, n);
  CHECK(rest.finished);
  CHECK(resumed->info().gate == gate);
  std::vector<Frame> resumed_frames(all.stored.begin(), all.stored.begin() + n / 2);
  resumed_frames.insert(resumed_frames.end(), rest.stored.begin(), rest.stored.end());
  auto resumed_feedback = ComputeFinalFeedback(SunExpert(), player(*resumed, resumed_frames));
  REQUIRE(resumed_feedback.ok());
  CHECK(resumed_feedback->json == feedback->json);
  REQUIRE(first.events.size() + rest.events.size() == all.events.size());
  for (std::size_t i = 0; i < rest.events.size(); ++i) {
    const CoachEvent& a = all.events[first.events.size() + i];
    CHECK(rest.events[i].kind == a.kind);
    CHECK(rest.events[i].milestone == a.milestone);
    CHECK(rest.events[i].time_s == Approx(a.time_s));
  }
}

TEST_CASE("live session: the frames held stay bounded however long the take runs") {
  // A player who stands still for an hour at 100 Hz (the gate's policy skips the poses not
  // taken, one by one).
  auto s = NewSession();
  const Frame away = At(0);
  const std::size_t n = 360000;
  std::size_t most = 0;
  for (std::size_t i = 0; i < n; ++i) {
    Frame f = away;
    f.time_s = static_cast<double>(i) / 100.0;
    auto step = s->Accept(i + 1, f);
    REQUIRE(step.ok());
    most = std::max(most, s->frames_held());
  }
  CHECK(s->frame_count() == n);
  CHECK(s->last_frame().time_s == Approx((n - 1) / 100.0));
  // Ten seconds' worth, the newest (the one exactly ten seconds old kept or not, as rounding
  // falls).
  const auto ten_s = static_cast<std::size_t>(LiveSession::kRecentSeconds * 100);
  CHECK(most >= ten_s);
  CHECK(most <= ten_s + 1);
  CHECK(s->frames_held() == most);

  // At a rate so high that ten seconds would be too many, the count bounds them.
  auto fast = NewSession();
  for (std::size_t i = 0; i < 3 * LiveSession::kMaxRecentFrames; ++i) {
    Frame f = away;
    f.time_s = static_cast<double>(i) / 5000.0;
    REQUIRE(fast->Accept(i + 1, f).ok());
  }
  CHECK(fast->frames_held() == LiveSession::kMaxRecentFrames);
}

}  // namespace
}  // namespace emotion::server

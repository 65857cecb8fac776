#include "server/metrics/server_metrics.h"

#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <string>

namespace emotion::server {
namespace {

using prometheus::BuildCounter;
using prometheus::BuildGauge;
using prometheus::BuildHistogram;
using prometheus::Counter;
using prometheus::Gauge;
using prometheus::Histogram;

// Commits take a few milliseconds on a local disk (FULL fsyncs), tens over a network; the top
// buckets are storage in trouble.
const Histogram::BucketBoundaries kCommitBuckets = {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                                    0.1,   0.25,   0.5,   1,    2.5,   10};
// A ten-minute sun salutation takes about half a second on one core (docs/benchmarks.md).
const Histogram::BucketBoundaries kFeedbackBuckets = {0.05, 0.1, 0.25, 0.5, 1, 2, 5, 10, 30};

}  // namespace

struct ServerMetrics::Impl {
  explicit Impl(prometheus::Registry& r)
      : frames(BuildCounter()
                   .Name("emotion_frames_total")
                   .Help("Frames of live sessions: received from agents, stored durably, and "
                         "dropped for a watcher that fell behind")
                   .Register(r)),
        frames_received(frames.Add({{"stage", "received"}})),
        frames_stored(frames.Add({{"stage", "stored"}})),
        frames_dropped(frames.Add({{"stage", "dropped_for_watcher"}})),
        commits(BuildHistogram()
                    .Name("emotion_writer_commit_seconds")
                    .Help("Time one group commit of the frame writer took")
                    .Register(r)
                    .Add({}, kCommitBuckets)),
        storage_errors(BuildCounter()
                           .Name("emotion_storage_errors_total")
                           .Help("Storage operations that failed: the writer's commits and the "
                                 "lease renewals")
                           .Register(r)),
        commit_errors(storage_errors.Add({{"part", "writer"}})),
        lease_errors(storage_errors.Add({{"part", "leases"}})),
        leases(BuildCounter()
                   .Name("emotion_lease_events_total")
                   .Help("Session leases: renewal rounds, sessions lost, sessions taken over")
                   .Register(r)),
        lease_renewed(leases.Add({{"event", "renewed"}})),
        lease_lost(leases.Add({{"event", "lost"}})),
        lease_takeover(leases.Add({{"event", "takeover"}})),
        sign_ins(BuildCounter()
                     .Name("emotion_sign_ins_total")
                     .Help("Log-ins by outcome: ok, refused (a wrong name or password), "
                           "throttled (too many), failed (the server's fault)")
                     .Register(r)),
        sign_in{&sign_ins.Add({{"outcome", "ok"}}), &sign_ins.Add({{"outcome", "refused"}}),
                &sign_ins.Add({{"outcome", "throttled"}}), &sign_ins.Add({{"outcome", "failed"}})},
        quotas(BuildCounter()
                   .Name("emotion_quota_refusals_total")
                   .Help("New sessions refused by a per-patient quota")
                   .Register(r)),
        quota{&quotas.Add({{"quota", "sessions_per_day"}}),
              &quotas.Add({{"quota", "stored_frames"}})},
        feedback(BuildHistogram()
                     .Name("emotion_feedback_seconds")
                     .Help("Time the feedback of one finished session took")
                     .Register(r)
                     .Add({}, kFeedbackBuckets)),
        live_sessions(BuildGauge()
                          .Name("emotion_live_sessions")
                          .Help("Sessions held in memory by this server, by mode")
                          .Register(r)),
        by_mode{&live_sessions.Add({{"mode", "calibrate"}}),
                &live_sessions.Add({{"mode", "expert_playback"}}),
                &live_sessions.Add({{"mode", "live"}}),
                &live_sessions.Add({{"mode", "player_playback"}})},
        streams(BuildGauge()
                    .Name("emotion_open_streams")
                    .Help("Open streams of live sessions: agents and watchers")
                    .Register(r)),
        agents(streams.Add({{"kind", "agent"}})),
        watchers(streams.Add({{"kind", "watcher"}})),
        leases_held(BuildGauge()
                        .Name("emotion_leases_held")
                        .Help("Session leases this replica holds")
                        .Register(r)
                        .Add({})),
        writer_queue(BuildGauge()
                         .Name("emotion_writer_queue_frames")
                         .Help("Frames received and not yet stored")
                         .Register(r)
                         .Add({})) {}

  prometheus::Family<Counter>& frames;
  Counter& frames_received;
  Counter& frames_stored;
  Counter& frames_dropped;
  Histogram& commits;
  prometheus::Family<Counter>& storage_errors;
  Counter& commit_errors;
  Counter& lease_errors;
  prometheus::Family<Counter>& leases;
  Counter& lease_renewed;
  Counter& lease_lost;
  Counter& lease_takeover;
  prometheus::Family<Counter>& sign_ins;
  std::array<Counter*, 4> sign_in;
  prometheus::Family<Counter>& quotas;
  std::array<Counter*, 2> quota;
  Histogram& feedback;
  prometheus::Family<Gauge>& live_sessions;
  std::array<Gauge*, 4> by_mode;
  prometheus::Family<Gauge>& streams;
  Gauge& agents;
  Gauge& watchers;
  Gauge& leases_held;
  Gauge& writer_queue;
};

ServerMetrics::ServerMetrics()
    : registry_(std::make_shared<prometheus::Registry>()),
      impl_(std::make_unique<Impl>(*registry_)) {}

ServerMetrics::~ServerMetrics() = default;

std::shared_ptr<prometheus::Registry> ServerMetrics::registry() const { return registry_; }

void ServerMetrics::FramesReceived(std::size_t frames) {
  impl_->frames_received.Increment(static_cast<double>(frames));
}
void ServerMetrics::FramesStored(std::size_t frames) {
  impl_->frames_stored.Increment(static_cast<double>(frames));
}
void ServerMetrics::WatchFramesDropped(std::size_t frames) {
  impl_->frames_dropped.Increment(static_cast<double>(frames));
}
void ServerMetrics::Commit(std::chrono::duration<double> took, bool ok) {
  impl_->commits.Observe(took.count());
  if (!ok) impl_->commit_errors.Increment();
}
void ServerMetrics::LeaseRenewal(bool ok) {
  if (ok) {
    impl_->lease_renewed.Increment();
  } else {
    impl_->lease_errors.Increment();
  }
}
void ServerMetrics::LeasesLost(std::size_t sessions) {
  impl_->lease_lost.Increment(static_cast<double>(sessions));
}
void ServerMetrics::Takeover() { impl_->lease_takeover.Increment(); }
void ServerMetrics::SignInOutcome(SignIn outcome) {
  impl_->sign_in[static_cast<std::size_t>(outcome)]->Increment();
}
void ServerMetrics::QuotaRefused(Quota quota) {
  impl_->quota[static_cast<std::size_t>(quota)]->Increment();
}
void ServerMetrics::Feedback(std::chrono::duration<double> took) {
  impl_->feedback.Observe(took.count());
}

void ServerMetrics::Set(const Now& now) {
  for (std::size_t i = 0; i < now.sessions_by_mode.size(); ++i) {
    impl_->by_mode[i]->Set(static_cast<double>(now.sessions_by_mode[i]));
  }
  impl_->agents.Set(static_cast<double>(now.agents));
  impl_->watchers.Set(static_cast<double>(now.watchers));
  impl_->leases_held.Set(static_cast<double>(now.leases_held));
  impl_->writer_queue.Set(static_cast<double>(now.writer_queue_frames));
}

}  // namespace emotion::server

#include "test_agent.h"

#include <catch2/catch.hpp>
#include <stdexcept>

#include "server_fixture.h"

namespace emotion::testing {

using namespace std::chrono_literals;

TestAgent::TestAgent(v1::Sessions::Stub& stub, const std::string& token, std::int64_t session_id,
                     std::uint32_t worn_segments) {
  ctx_.AddMetadata("authorization", "Bearer " + token);
  ctx_.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  stream_ = stub.Ingest(&ctx_);
  v1::IngestMessage hello;
  hello.mutable_hello()->set_session_id(session_id);
  hello.mutable_hello()->set_agent_id("test-agent");
  hello.mutable_hello()->set_worn_segments(worn_segments);
  stream_->Write(hello);
  v1::IngestReply reply;
  if (stream_->Read(&reply) && reply.has_ready()) {
    ready_ = true;
    ready_message_ = reply.ready();
    acked_ = reply.ready().durable_sequence();
  }
  if (!ready_) {
    std::lock_guard lock(mu_);
    ended_ = true;
  }
  reader_ = std::thread([this] {
    if (ready_) ReadReplies();
  });
}

TestAgent::~TestAgent() {
  if (!finished_) {
    ctx_.TryCancel();
    (void)Finish();
  }
}

void TestAgent::ReadReplies() {
  v1::IngestReply reply;
  while (stream_->Read(&reply)) {
    std::lock_guard lock(mu_);
    if (reply.has_ack()) acked_ = std::max<std::uint64_t>(acked_, reply.ack().durable_sequence());
    if (reply.has_milestone()) milestones_.push_back(reply.milestone());
    if (reply.has_calibration()) ++calibrations_;
    if (reply.has_heading_correction()) corrections_.push_back(reply.heading_correction());
    changed_.notify_all();
  }
  std::lock_guard lock(mu_);
  ended_ = true;
  changed_.notify_all();
}

bool TestAgent::Send(const v1::PoseFrame& frame) {
  v1::IngestMessage m;
  *m.mutable_frame() = frame;
  return stream_->Write(m);
}

bool TestAgent::SendMessage(const v1::IngestMessage& message) { return stream_->Write(message); }

bool TestAgent::WaitForAck(std::uint64_t sequence, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  return changed_.wait_for(lock, timeout, [&] { return acked_ >= sequence || ended_; }) &&
         acked_ >= sequence;
}

bool TestAgent::HasMilestone(v1::MilestoneEvent::Kind kind, std::uint32_t number) const {
  std::lock_guard lock(mu_);
  for (const auto& m : milestones_) {
    if (m.kind() == kind && m.number() == number) return true;
  }
  return false;
}

bool TestAgent::WaitForMilestone(v1::MilestoneEvent::Kind kind, std::uint32_t number,
                                 std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  auto has = [&] {
    for (const auto& m : milestones_) {
      if (m.kind() == kind && m.number() == number) return true;
    }
    return false;
  };
  return changed_.wait_for(lock, timeout, [&] { return has() || ended_; }) && has();
}

bool TestAgent::WaitForCalibration(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  return changed_.wait_for(lock, timeout, [&] { return calibrations_ > 0 || ended_; }) &&
         calibrations_ > 0;
}

grpc::Status TestAgent::WaitForEnd(std::chrono::milliseconds timeout) {
  {
    std::unique_lock lock(mu_);
    if (!changed_.wait_for(lock, timeout, [&] { return ended_; })) {
      return grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED, "stream did not end");
    }
  }
  return Finish();
}

grpc::Status TestAgent::Finish() {
  if (finished_) return status_;
  finished_ = true;
  stream_->WritesDone();
  if (reader_.joinable()) reader_.join();
  status_ = stream_->Finish();
  return status_;
}

std::uint64_t TestAgent::acked() const {
  std::lock_guard lock(mu_);
  return acked_;
}

std::vector<v1::MilestoneEvent> TestAgent::milestones() const {
  std::lock_guard lock(mu_);
  return milestones_;
}

std::vector<v1::HeadingCorrection> TestAgent::corrections() const {
  std::lock_guard lock(mu_);
  return corrections_;
}

std::uint64_t FollowCoach(TestAgent& agent, const Take& player, int max_hold_frames) {
  std::uint64_t seq = 0;
  double offset = 0;  // time added by holding
  auto send = [&](const Frame& f) {
    Frame shifted = f;
    shifted.time_s += offset;
    // Thrown, not REQUIREd: the portal's load benchmark follows the coach too, outside Catch
    // (a test reports the exception as its failure).
    if (!agent.Send(WireFrame(++seq, shifted)))
      throw std::runtime_error("the server took no more frames");
  };
  const double dt = 1.0 / player.info.rate_hz;
  for (const Frame& f : player.frames) {
    send(f);
    if (f.milestone != 0) {
      for (int i = 0; i < max_hold_frames &&
                      !agent.HasMilestone(v1::MilestoneEvent::KIND_COMPLETED, f.milestone);
           ++i) {
        // Give the server a moment to answer before the next held frame; the loop ends on the
        // reply, not on the time.
        agent.WaitForMilestone(v1::MilestoneEvent::KIND_COMPLETED, f.milestone, 2ms);
        offset += dt;
        send(f);
      }
      if (!agent.HasMilestone(v1::MilestoneEvent::KIND_COMPLETED, f.milestone)) {
        throw std::runtime_error("milestone " + std::to_string(f.milestone) +
                                 " was never completed");
      }
    }
  }
  Frame last = player.frames.back();
  for (int i = 0; i < 3000 && !agent.HasMilestone(v1::MilestoneEvent::KIND_FINISHED, 0); ++i) {
    agent.WaitForMilestone(v1::MilestoneEvent::KIND_FINISHED, 0, 2ms);
    offset += dt;
    send(last);
  }
  return seq;
}

}  // namespace emotion::testing

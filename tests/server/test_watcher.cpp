#include "test_watcher.h"

namespace emotion::testing {

namespace {
v1::WatchRequest RequestFor(std::int64_t session_id) {
  v1::WatchRequest req;
  req.set_session_id(session_id);
  return req;
}
}  // namespace

TestWatcher::TestWatcher(v1::Sessions::Stub& stub, const std::string& token,
                         std::int64_t session_id,
                         std::function<void(const v1::WatchEvent&)> per_event)
    : TestWatcher(stub, token, RequestFor(session_id), std::move(per_event)) {}

TestWatcher::TestWatcher(v1::Sessions::Stub& stub, const std::string& token,
                         const v1::WatchRequest& req,
                         std::function<void(const v1::WatchEvent&)> per_event)
    : per_event_(std::move(per_event)) {
  ctx_.AddMetadata("authorization", "Bearer " + token);
  ctx_.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  reader_ = stub.Watch(&ctx_, req);
  thread_ = std::thread([this] {
    v1::WatchEvent event;
    while (reader_->Read(&event)) {
      {
        std::lock_guard lock(mu_);
        events_.push_back(event);
        changed_.notify_all();
      }
      if (per_event_) per_event_(event);
    }
    grpc::Status s = reader_->Finish();
    std::lock_guard lock(mu_);
    status_ = s;
    ended_ = true;
    changed_.notify_all();
  });
}

TestWatcher::~TestWatcher() {
  ctx_.TryCancel();
  thread_.join();
}

bool TestWatcher::WaitForEvents(std::size_t n, std::chrono::milliseconds timeout) {
  return WaitFor([n](const auto& events) { return events.size() >= n; }, timeout);
}

bool TestWatcher::WaitFor(const std::function<bool(const std::vector<v1::WatchEvent>&)>& what,
                          std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  return changed_.wait_for(lock, timeout, [&] { return what(events_) || ended_; }) && what(events_);
}

grpc::Status TestWatcher::WaitForEnd(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  if (!changed_.wait_for(lock, timeout, [&] { return ended_; })) {
    return grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED, "watch stream did not end");
  }
  return status_;
}

std::vector<v1::WatchEvent> TestWatcher::events() const {
  std::lock_guard lock(mu_);
  return events_;
}

}  // namespace emotion::testing

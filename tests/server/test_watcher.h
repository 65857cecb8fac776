// A rendering client for tests: the real Watch stream read on its own thread into a list.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "emotion/v1/sessions.grpc.pb.h"

namespace emotion::testing {

class TestWatcher {
 public:
  // `per_event` runs on the reader thread after each event (a slow watcher sleeps there).
  TestWatcher(v1::Sessions::Stub& stub, const std::string& token, std::int64_t session_id,
              std::function<void(const v1::WatchEvent&)> per_event = {});
  // With the request as given (a rate, every_frame).
  TestWatcher(v1::Sessions::Stub& stub, const std::string& token, const v1::WatchRequest& request,
              std::function<void(const v1::WatchEvent&)> per_event = {});
  ~TestWatcher();

  // Waits until `n` events arrived (false at the deadline or when the stream ended first).
  bool WaitForEvents(std::size_t n, std::chrono::milliseconds timeout);
  bool WaitFor(const std::function<bool(const std::vector<v1::WatchEvent>&)>& what,
               std::chrono::milliseconds timeout);
  // Waits for the stream to end; its status.
  grpc::Status WaitForEnd(std::chrono::milliseconds timeout);
  std::vector<v1::WatchEvent> events() const;
  void Cancel() { ctx_.TryCancel(); }

 private:
  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReader<v1::WatchEvent>> reader_;
  std::function<void(const v1::WatchEvent&)> per_event_;
  mutable std::mutex mu_;
  std::condition_variable changed_;
  std::vector<v1::WatchEvent> events_;
  bool ended_ = false;
  grpc::Status status_;
  std::thread thread_;
};

}  // namespace emotion::testing

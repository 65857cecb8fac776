// What emotion-web counts for its operators (docs/operations.md, "Metrics"): the requests by page
// (PageOfPath, a bounded set) and status code, and the streamed answers open now (event streams,
// downloads), read at each scrape and set. Thread-safe; the only part of the portal that knows
// prometheus-cpp.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

namespace prometheus {
class Registry;
}  // namespace prometheus

namespace emotion::web {

class WebMetrics {
 public:
  WebMetrics();
  ~WebMetrics();
  WebMetrics(const WebMetrics&) = delete;
  WebMetrics& operator=(const WebMetrics&) = delete;

  std::shared_ptr<prometheus::Registry> registry() const { return registry_; }

  // One request answered (HttpOptions::on_answer).
  void Answered(const std::string& path, int status);
  // HttpServer::open_streams, read at each scrape (ops::Listener's before_scrape).
  void SetOpenStreams(std::size_t streams);

  struct Impl;

 private:
  std::shared_ptr<prometheus::Registry> registry_;  // first: the families in impl_ point into it
  std::unique_ptr<Impl> impl_;
};

}  // namespace emotion::web

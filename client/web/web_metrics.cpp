#include "web_metrics.h"

#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/registry.h>

#include "portal.h"

namespace emotion::web {

struct WebMetrics::Impl {
  explicit Impl(prometheus::Registry& r)
      : requests(prometheus::BuildCounter()
                     .Name("emotion_web_requests_total")
                     .Help("Requests the portal answered, by page and HTTP status code")
                     .Register(r)),
        open_streams(prometheus::BuildGauge()
                         .Name("emotion_web_open_streams")
                         .Help("Streamed answers being written: live views' event streams and "
                               "downloads")
                         .Register(r)
                         .Add({})) {}
  prometheus::Family<prometheus::Counter>& requests;  // Add() is thread-safe
  prometheus::Gauge& open_streams;
};

WebMetrics::WebMetrics()
    : registry_(std::make_shared<prometheus::Registry>()),
      impl_(std::make_unique<Impl>(*registry_)) {}

WebMetrics::~WebMetrics() = default;

void WebMetrics::Answered(const std::string& path, int status) {
  // A status outside HTTP's three digits is counted as "other" rather than as a label of its own.
  const std::string code = status >= 100 && status <= 599 ? std::to_string(status) : "other";
  impl_->requests.Add({{"page", PageOfPath(path)}, {"code", code}}).Increment();
}

void WebMetrics::SetOpenStreams(std::size_t streams) {
  impl_->open_streams.Set(static_cast<double>(streams));
}

}  // namespace emotion::web

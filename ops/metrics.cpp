#include "ops/metrics.h"

#include <prometheus/collectable.h>
#include <prometheus/exposer.h>
#include <prometheus/metric_family.h>
#include <prometheus/registry.h>

#include <cctype>
#include <exception>
#include <utility>
#include <vector>

namespace emotion::ops {
namespace {

// The registry, refreshed first: what the exposer collects at each scrape.
class Refreshed final : public prometheus::Collectable {
 public:
  Refreshed(std::shared_ptr<prometheus::Registry> registry, std::function<void()> before)
      : registry_(std::move(registry)), before_(std::move(before)) {}
  std::vector<prometheus::MetricFamily> Collect() const override {
    if (before_) before_();
    return registry_->Collect();
  }

 private:
  std::shared_ptr<prometheus::Registry> registry_;
  std::function<void()> before_;
};

bool AllDigits(const std::string& s) {
  if (s.empty() || s.size() > 5) return false;
  for (char c : s) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

}  // namespace

struct Listener::Impl {
  std::shared_ptr<Refreshed> collectable;  // outlives the exposer, which holds it weakly
  std::unique_ptr<prometheus::Exposer> exposer;
  ~Impl() { exposer.reset(); }
};

Result<std::string> ListenAddress(const std::string& flag) {
  const std::string what = "--metrics-listen '" + flag + "'";
  const std::size_t colon = flag.rfind(':');
  const std::string port = colon == std::string::npos ? flag : flag.substr(colon + 1);
  std::string host = colon == std::string::npos ? "127.0.0.1" : flag.substr(0, colon);
  if (!AllDigits(port) || std::stoi(port) > 65535) {
    return Status::InvalidArgument(what + ": the port must be a number from 0 to 65535");
  }
  if (host.empty()) return Status::InvalidArgument(what + ": no host before the ':'");
  const bool bracketed = host.front() == '[';
  if (bracketed != (host.back() == ']') || (!bracketed && host.find(':') != std::string::npos)) {
    return Status::InvalidArgument(what + ": an IPv6 host is written in brackets, [::1]:9464");
  }
  for (char c : host) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '-' && c != ':' &&
        c != '[' && c != ']') {
      return Status::InvalidArgument(what + ": the host has a '" + std::string(1, c) + "'");
    }
  }
  return host + ":" + port;
}

Result<std::unique_ptr<Listener>> Listener::Start(const std::string& address,
                                                  std::shared_ptr<prometheus::Registry> registry,
                                                  std::function<void()> before_scrape) {
  auto impl = std::make_unique<Impl>();
  impl->collectable = std::make_shared<Refreshed>(std::move(registry), std::move(before_scrape));
  try {
    // One thread: a scrape every few seconds needs no more, and a second would run the
    // before_scrape of two scrapes at once.
    impl->exposer = std::make_unique<prometheus::Exposer>(address, 1);
  } catch (const std::exception& e) {
    return Status::Io("cannot serve metrics on " + address + ": " + e.what());
  }
  impl->exposer->RegisterCollectable(impl->collectable);
  const std::vector<int> ports = impl->exposer->GetListeningPorts();
  if (ports.empty()) return Status::Io("cannot serve metrics on " + address);
  return std::unique_ptr<Listener>(new Listener(std::move(impl), ports.front()));
}

Listener::Listener(std::unique_ptr<Impl> impl, int port) : impl_(std::move(impl)), port_(port) {}

Listener::~Listener() = default;

}  // namespace emotion::ops

#include "notify.h"

#include <systemd/sd-bus.h>

#include <algorithm>
#include <cstring>
#include <map>

namespace emotion::ctl {
namespace {

constexpr const char* kService = "org.freedesktop.Notifications";
constexpr const char* kPath = "/org/freedesktop/Notifications";
constexpr const char* kInterface = "org.freedesktop.Notifications";
constexpr std::uint64_t kCallTimeoutUs = 10'000'000;
constexpr std::size_t kMaxActions = 4;

std::string Errno(int r) { return std::string(std::strerror(-r)); }

// An sd_bus_error freed at the end of the scope.
struct BusError {
  sd_bus_error e{};  // SD_BUS_ERROR_NULL, without its C compound literal
  ~BusError() { sd_bus_error_free(&e); }
  std::string Text(int r) const { return e.message != nullptr ? std::string(e.message) : Errno(r); }
};

struct MessageUnref {
  void operator()(sd_bus_message* m) const { sd_bus_message_unref(m); }
};
using Message = std::unique_ptr<sd_bus_message, MessageUnref>;

class BusNotifier final : public Notifier {
 public:
  explicit BusNotifier(sd_bus* bus) : bus_(bus) {}
  ~BusNotifier() override {
    sd_bus_slot_unref(signals_);
    sd_bus_flush_close_unref(bus_);
  }
  BusNotifier(const BusNotifier&) = delete;
  BusNotifier& operator=(const BusNotifier&) = delete;

  // The service's signals, matched before anything is shown so that none is missed; only from
  // the service itself (the bus checks the sender owns its name), not any client's.
  Status Listen() {
    const int r = sd_bus_match_signal(bus_, &signals_, kService, kPath, kInterface, nullptr,
                                      &BusNotifier::OnSignal, this);
    if (r < 0) return Status::Io("the session bus took no signal match: " + Errno(r));
    return Status::Ok();
  }

  Result<std::uint32_t> Show(const Notification& n) override {
    sd_bus_message* raw = nullptr;
    int r = sd_bus_message_new_method_call(bus_, &raw, kService, kPath, kInterface, "Notify");
    if (r < 0) return Status::Io("no Notify call could be made: " + Errno(r));
    Message m(raw);
    const std::string summary = n.summary.substr(0, 200);
    const std::string body = n.body.substr(0, 1000);
    r = sd_bus_message_append(m.get(), "susss", n.app_name.c_str(), 0u, n.icon.c_str(),
                              summary.c_str(), body.c_str());
    if (r >= 0) r = sd_bus_message_open_container(m.get(), 'a', "s");
    for (std::size_t i = 0; r >= 0 && i < std::min(kMaxActions, n.actions.size()); ++i) {
      r = sd_bus_message_append(m.get(), "ss", n.actions[i].first.c_str(),
                                n.actions[i].second.c_str());
    }
    if (r >= 0) r = sd_bus_message_close_container(m.get());
    // Hints: urgency normal (1), and the desktop entry whose icon and name the service shows.
    if (r >= 0) {
      r = sd_bus_message_append(m.get(), "a{sv}", 2, "urgency", "y", std::uint8_t{1},
                                "desktop-entry", "s", n.desktop_entry.c_str());
    }
    if (r >= 0) r = sd_bus_message_append(m.get(), "i", std::int32_t{-1});  // the service's timeout
    if (r < 0) return Status::Io("the Notify call could not be written: " + Errno(r));
    BusError error;
    sd_bus_message* reply_raw = nullptr;
    r = sd_bus_call(bus_, m.get(), kCallTimeoutUs, &error.e, &reply_raw);
    if (r < 0) {
      return Status::FailedPrecondition("the notification service (" + std::string(kService) +
                                        ") did not show it: " + error.Text(r));
    }
    Message reply(reply_raw);
    std::uint32_t id = 0;
    r = sd_bus_message_read(reply.get(), "u", &id);
    if (r < 0) return Status::Io("the notification service's answer is not an id: " + Errno(r));
    return id;
  }

  Result<NotificationOutcome> Await(std::uint32_t id, std::chrono::milliseconds timeout) override {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      if (auto it = outcomes_.find(id); it != outcomes_.end()) return it->second;
      const int r = sd_bus_process(bus_, nullptr);
      if (r < 0) return Status::Io("the session bus broke: " + Errno(r));
      if (r > 0) continue;  // more may be queued
      const auto left = deadline - std::chrono::steady_clock::now();
      if (left <= std::chrono::milliseconds(0)) return NotificationOutcome{};
      const auto us = std::chrono::duration_cast<std::chrono::microseconds>(left).count();
      if (const int w = sd_bus_wait(bus_, static_cast<std::uint64_t>(us)); w < 0)
        return Status::Io("the session bus broke: " + Errno(w));
    }
  }

  Status Close(std::uint32_t id) override {
    BusError error;
    const int r = sd_bus_call_method(bus_, kService, kPath, kInterface, "CloseNotification",
                                     &error.e, nullptr, "u", id);
    if (r < 0) {
      return Status::FailedPrecondition("the notification service did not close it: " +
                                        error.Text(r));
    }
    return Status::Ok();
  }

 private:
  // ActionInvoked (id, key) and NotificationClosed (id, reason), for any notification: Await
  // looks for its own. A button pressed is kept when the closing follows it, as it does.
  static int OnSignal(sd_bus_message* m, void* self_ptr, sd_bus_error* /*error*/) {
    auto* self = static_cast<BusNotifier*>(self_ptr);
    const char* member = sd_bus_message_get_member(m);
    if (member == nullptr || self->outcomes_.size() > 1000) return 0;
    std::uint32_t id = 0;
    if (std::string(member) == "ActionInvoked") {
      const char* key = nullptr;
      if (sd_bus_message_read(m, "us", &id, &key) >= 0 && key != nullptr) {
        NotificationOutcome& o = self->outcomes_[id];
        o.action = std::string(key).substr(0, 64);
      }
    } else if (std::string(member) == "NotificationClosed") {
      std::uint32_t reason = 0;
      if (sd_bus_message_read(m, "uu", &id, &reason) >= 0) self->outcomes_[id].closed = true;
    }
    return 0;
  }

  sd_bus* bus_;
  sd_bus_slot* signals_ = nullptr;
  std::map<std::uint32_t, NotificationOutcome> outcomes_;
};

}  // namespace

Result<std::unique_ptr<Notifier>> Notifier::Connect() {
  sd_bus* bus = nullptr;
  const int r = sd_bus_open_user(&bus);
  if (r < 0) {
    return Status::FailedPrecondition(
        "no session bus to show a notification on (DBUS_SESSION_BUS_ADDRESS): " + Errno(r));
  }
  auto notifier = std::make_unique<BusNotifier>(bus);
  if (Status s = notifier->Listen(); !s.ok()) return s;
  return std::unique_ptr<Notifier>(std::move(notifier));
}

}  // namespace emotion::ctl

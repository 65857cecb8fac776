// A D-Bus session bus of the test's own (a real dbus-daemon on a socket in a temporary folder),
// and on it a notification service that behaves as the desktop's do under the Desktop
// Notifications Specification: Notify answers an id; a button pressed is ActionInvoked, then
// NotificationClosed with reason 2 (dismissed by the user); closing without a button is only the
// latter. The test says which button its "user" presses. No desktop runs here, so this service
// stands in for GNOME's or dunst.
#pragma once

#include <sys/types.h>
#include <systemd/sd-bus.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "temp_dir.h"

namespace emotion::testing {

class SessionBus {
 public:
  SessionBus();  // REQUIREs that the daemon runs
  ~SessionBus();
  SessionBus(const SessionBus&) = delete;
  SessionBus& operator=(const SessionBus&) = delete;
  const std::string& address() const { return address_; }  // for DBUS_SESSION_BUS_ADDRESS

 private:
  TempDir dir_;
  std::string address_;
  pid_t pid_ = -1;
};

struct ShownNotification {
  std::string app_name, icon, summary, body;
  std::vector<std::string> action_keys, action_labels;
  std::vector<std::string> hint_keys;
  std::string desktop_entry;  // the hint's value
};

class FakeNotificationService {
 public:
  explicit FakeNotificationService(const SessionBus& bus);  // REQUIREs the name
  ~FakeNotificationService();
  FakeNotificationService(const FakeNotificationService&) = delete;
  FakeNotificationService& operator=(const FakeNotificationService&) = delete;

  // The button the user presses on the next notifications ("" closes them without one).
  void Press(const std::string& key);
  // The next notifications stay on screen unanswered until CloseNotification.
  void LeaveUnanswered();
  // Runs `f` once, when the next notification is shown and before it is answered (what the
  // user does meanwhile).
  void BeforeAnswer(std::function<void()> f);
  std::vector<ShownNotification> shown() const;
  // The ids CloseNotification was called with.
  std::vector<std::uint32_t> closed() const;

 private:
  static int OnCall(sd_bus_message* m, void* self, sd_bus_error* error);
  int Notify(sd_bus_message* m);
  int CloseNotification(sd_bus_message* m);
  void Serve();

  sd_bus* bus_ = nullptr;
  sd_bus_slot* object_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;
  std::string press_;
  bool unanswered_ = false;
  std::function<void()> before_answer_;
  std::vector<ShownNotification> shown_;
  std::vector<std::uint32_t> closed_;
  std::uint32_t next_id_ = 41;
};

}  // namespace emotion::testing

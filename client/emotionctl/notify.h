// Desktop notifications through the freedesktop notification service on the session bus
// (org.freedesktop.Notifications, the Desktop Notifications Specification 1.2), with sd-bus:
// GNOME, KDE, Xfce and the small daemons (dunst, mako) all answer it, on the PC itself, with
// nothing from the internet. Used by `emotionctl reminder check` (docs/programme.md,
// "Reminders").
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "emotion/status.h"

namespace emotion::ctl {

struct Notification {
  std::string app_name = "E-Motion";
  std::string icon = "applications-games";
  std::string summary;  // at most 200 bytes
  std::string body;     // at most 1000 bytes
  // Buttons: (key, label) pairs; the key comes back when one is pressed. At most 4.
  std::vector<std::pair<std::string, std::string>> actions;
  std::string desktop_entry = "emotion-client";  // the "desktop-entry" hint
};

// What became of a notification shown.
struct NotificationOutcome {
  std::string action;   // the key of the button pressed; empty when none was
  bool closed = false;  // closed (dismissed, expired) without a button
};

class Notifier {
 public:
  virtual ~Notifier() = default;
  // The session bus of $DBUS_SESSION_BUS_ADDRESS (else the user's). Fails with what was wrong
  // when there is no bus or no notification service on it.
  static Result<std::unique_ptr<Notifier>> Connect();
  // Shows `n`: its id.
  virtual Result<std::uint32_t> Show(const Notification& n) = 0;
  // Waits up to `timeout` for a button of notification `id` or its closing; neither within it is
  // an outcome with no action and not closed.
  virtual Result<NotificationOutcome> Await(std::uint32_t id,
                                            std::chrono::milliseconds timeout) = 0;
  // Takes notification `id` off the screen (CloseNotification), as when nobody answered it.
  virtual Status Close(std::uint32_t id) = 0;
};

}  // namespace emotion::ctl

#include "session_bus.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <utility>

extern char** environ;

namespace emotion::testing {
namespace {

constexpr const char* kPath = "/org/freedesktop/Notifications";
constexpr const char* kInterface = "org.freedesktop.Notifications";

// Reads a{sv}: the keys, and the "desktop-entry" string.
int ReadHints(sd_bus_message* m, ShownNotification& n) {
  int r = sd_bus_message_enter_container(m, 'a', "{sv}");
  if (r < 0) return r;
  while ((r = sd_bus_message_enter_container(m, 'e', "sv")) > 0) {
    const char* key = nullptr;
    if ((r = sd_bus_message_read(m, "s", &key)) < 0) return r;
    n.hint_keys.emplace_back(key);
    if (std::string(key) == "desktop-entry") {
      const char* value = nullptr;
      if ((r = sd_bus_message_read(m, "v", "s", &value)) < 0) return r;
      n.desktop_entry = value;
    } else if ((r = sd_bus_message_skip(m, "v")) < 0) {
      return r;
    }
    if ((r = sd_bus_message_exit_container(m)) < 0) return r;
  }
  if (r < 0) return r;
  return sd_bus_message_exit_container(m);
}

}  // namespace

SessionBus::SessionBus() {
  const std::string socket = dir_.file("bus");
  const std::string address_arg = "--address=unix:path=" + socket;
  const char* argv[] = {"dbus-daemon", "--session",   address_arg.c_str(),
                        "--nofork",    "--nopidfile", nullptr};
  // Its complaints (it may not raise its descriptor limit here) go to a file, not the log.
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 2, dir_.file("daemon.log").c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0600);
  const int spawned =
      posix_spawnp(&pid_, "dbus-daemon", &files, nullptr, const_cast<char* const*>(argv), environ);
  posix_spawn_file_actions_destroy(&files);
  REQUIRE(spawned == 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!std::filesystem::exists(socket) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  REQUIRE(std::filesystem::exists(socket));
  address_ = "unix:path=" + socket;
}

SessionBus::~SessionBus() {
  if (pid_ > 0) {
    kill(pid_, SIGTERM);
    waitpid(pid_, nullptr, 0);
  }
}

FakeNotificationService::FakeNotificationService(const SessionBus& bus) {
  REQUIRE(sd_bus_new(&bus_) >= 0);
  REQUIRE(sd_bus_set_address(bus_, bus.address().c_str()) >= 0);
  REQUIRE(sd_bus_set_bus_client(bus_, 1) >= 0);
  REQUIRE(sd_bus_start(bus_) >= 0);
  REQUIRE(sd_bus_add_object(bus_, &object_, kPath, &FakeNotificationService::OnCall, this) >= 0);
  REQUIRE(sd_bus_request_name(bus_, "org.freedesktop.Notifications", 0) >= 0);
  thread_ = std::thread([this] { Serve(); });
}

FakeNotificationService::~FakeNotificationService() {
  stop_ = true;
  thread_.join();
  sd_bus_slot_unref(object_);
  sd_bus_flush_close_unref(bus_);
}

void FakeNotificationService::Press(const std::string& key) {
  std::lock_guard<std::mutex> lock(mu_);
  press_ = key;
  unanswered_ = false;
}

void FakeNotificationService::BeforeAnswer(std::function<void()> f) {
  std::lock_guard<std::mutex> lock(mu_);
  before_answer_ = std::move(f);
}

void FakeNotificationService::LeaveUnanswered() {
  std::lock_guard<std::mutex> lock(mu_);
  unanswered_ = true;
}

std::vector<std::uint32_t> FakeNotificationService::closed() const {
  std::lock_guard<std::mutex> lock(mu_);
  return closed_;
}

std::vector<ShownNotification> FakeNotificationService::shown() const {
  std::lock_guard<std::mutex> lock(mu_);
  return shown_;
}

void FakeNotificationService::Serve() {
  while (!stop_) {
    const int r = sd_bus_process(bus_, nullptr);
    if (r < 0) return;
    if (r == 0) sd_bus_wait(bus_, 50'000);
  }
}

int FakeNotificationService::OnCall(sd_bus_message* m, void* self, sd_bus_error* error) {
  if (sd_bus_message_is_method_call(m, kInterface, "Notify") > 0)
    return static_cast<FakeNotificationService*>(self)->Notify(m);
  if (sd_bus_message_is_method_call(m, kInterface, "CloseNotification") > 0)
    return static_cast<FakeNotificationService*>(self)->CloseNotification(m);
  if (sd_bus_message_is_method_call(m, kInterface, "GetCapabilities") > 0) {
    sd_bus_message* reply = nullptr;
    int r = sd_bus_message_new_method_return(m, &reply);
    if (r >= 0) r = sd_bus_message_append(reply, "as", 2, "actions", "body");
    if (r >= 0) r = sd_bus_send(nullptr, reply, nullptr);
    sd_bus_message_unref(reply);
    return r < 0 ? r : 1;
  }
  return sd_bus_error_set(error, SD_BUS_ERROR_UNKNOWN_METHOD, "not a method of this service");
}

int FakeNotificationService::Notify(sd_bus_message* m) {
  ShownNotification n;
  const char *app = nullptr, *icon = nullptr, *summary = nullptr, *body = nullptr;
  std::uint32_t replaces = 0;
  int r = sd_bus_message_read(m, "susss", &app, &replaces, &icon, &summary, &body);
  if (r < 0) return r;
  n.app_name = app;
  n.icon = icon;
  n.summary = summary;
  n.body = body;
  if ((r = sd_bus_message_enter_container(m, 'a', "s")) < 0) return r;
  const char* word = nullptr;
  for (int i = 0; (r = sd_bus_message_read(m, "s", &word)) > 0; ++i)
    (i % 2 == 0 ? n.action_keys : n.action_labels).emplace_back(word);
  if (r < 0 || (r = sd_bus_message_exit_container(m)) < 0) return r;
  if ((r = ReadHints(m, n)) < 0) return r;
  std::int32_t timeout = 0;
  if ((r = sd_bus_message_read(m, "i", &timeout)) < 0) return r;
  std::string press;
  std::uint32_t id = 0;
  bool unanswered = false;
  std::function<void()> before;
  {
    std::lock_guard<std::mutex> lock(mu_);
    shown_.push_back(n);
    press = press_;
    unanswered = unanswered_;
    id = next_id_++;
    before = std::exchange(before_answer_, nullptr);
  }
  if ((r = sd_bus_reply_method_return(m, "u", id)) < 0) return r;
  if (before) before();
  if (unanswered) return 1;
  // The user's answer comes after the id, as it does on a desktop.
  if (!press.empty())
    sd_bus_emit_signal(bus_, kPath, kInterface, "ActionInvoked", "us", id, press.c_str());
  sd_bus_emit_signal(bus_, kPath, kInterface, "NotificationClosed", "uu", id, std::uint32_t{2});
  return 1;
}

// CloseNotification (id): the notification goes, and NotificationClosed says so (reason 3,
// closed by a call).
int FakeNotificationService::CloseNotification(sd_bus_message* m) {
  std::uint32_t id = 0;
  int r = sd_bus_message_read(m, "u", &id);
  if (r < 0) return r;
  {
    std::lock_guard<std::mutex> lock(mu_);
    closed_.push_back(id);
  }
  if ((r = sd_bus_reply_method_return(m, "")) < 0) return r;
  sd_bus_emit_signal(bus_, kPath, kInterface, "NotificationClosed", "uu", id, std::uint32_t{3});
  return 1;
}

}  // namespace emotion::testing

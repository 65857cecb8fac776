#include "reminder.h"

#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "emotion/file_read.h"
#include "emotion/programme.h"

namespace emotion::ctl {
namespace {

constexpr std::uintmax_t kMaxFileBytes = 4096;

Status BadLine(const std::string& path, int line, const std::string& what) {
  return Status::InvalidArgument(path + ":" + std::to_string(line) + ": " + what);
}

}  // namespace

std::string DefaultReminderFile() {
  const char* config = std::getenv("XDG_CONFIG_HOME");
  if (config != nullptr && config[0] == '/') return std::string(config) + "/emotion/reminder";
  const char* home = std::getenv("HOME");
  return std::string(home != nullptr ? home : ".") + "/.config/emotion/reminder";
}

Result<int> ParseClockTime(const std::string& text) {
  auto digit = [&](std::size_t i) { return text[i] >= '0' && text[i] <= '9' ? text[i] - '0' : -1; };
  const bool shaped = text.size() == 5 && text[2] == ':' && digit(0) >= 0 && digit(1) >= 0 &&
                      digit(3) >= 0 && digit(4) >= 0;
  const int h = shaped ? digit(0) * 10 + digit(1) : -1;
  const int m = shaped ? digit(3) * 10 + digit(4) : -1;
  if (!shaped || h > 23 || m > 59) {
    return Status::InvalidArgument("'" + text.substr(0, 40) +
                                   "' is not a time of day as HH:MM (00:00 to 23:59)");
  }
  return h * 60 + m;
}

std::string ClockTime(int minute) {
  char text[8];
  std::snprintf(text, sizeof text, "%02d:%02d", (minute / 60) % 24, minute % 60);
  return text;
}

Result<ReminderSettings> ParseReminderSettings(std::string_view text, const std::string& name) {
  if (text.size() > kMaxFileBytes) {
    return Status::InvalidArgument(name + ": " + std::to_string(text.size()) + " bytes, over 4096");
  }
  ReminderSettings s;
  std::istringstream in{std::string(text)};
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::string key, value, more;
    words >> key >> value;
    if (key.empty() || value.empty() || (words >> more))
      return BadLine(name, n, "'" + line.substr(0, 80) + "' is not 'key value'");
    if (key == "enabled") {
      if (value != "yes" && value != "no") return BadLine(name, n, "enabled is yes or no");
      s.enabled = value == "yes";
    } else if (key == "at") {
      Result<int> at = ParseClockTime(value);
      if (!at.ok()) return BadLine(name, n, "at: " + at.status().message());
      s.at_minute = *at;
    } else if (key == "snoozed_until") {
      std::int64_t v = -1;
      const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), v);
      if (ec != std::errc() || end != value.data() + value.size() || v < 0 ||
          v > 1'000'000'000'000) {
        return BadLine(name, n, "snoozed_until: '" + value.substr(0, 40) + "' is not Unix seconds");
      }
      s.snoozed_until = v;
    } else if (key == "reminded_on") {
      if (!ParseDay(value).ok())
        return BadLine(name, n, "reminded_on: '" + value.substr(0, 40) + "' is not a day");
      s.reminded_on = value;
    } else {
      return BadLine(name, n, "unknown key '" + key.substr(0, 40) + "'");
    }
  }
  return s;
}

std::string ReminderSettingsText(const ReminderSettings& s) {
  std::string text =
      "# emotionctl reminder (docs/programme.md, \"Reminders\"): change it with\n"
      "# emotionctl reminder on HH:MM | off | snooze MINUTES\n";
  text += std::string("enabled ") + (s.enabled ? "yes" : "no") + "\n";
  text += "at " + ClockTime(s.at_minute) + "\n";
  if (s.snoozed_until != 0) text += "snoozed_until " + std::to_string(s.snoozed_until) + "\n";
  if (!s.reminded_on.empty()) text += "reminded_on " + s.reminded_on + "\n";
  return text;
}

Result<ReminderSettings> ReadReminderSettings(const std::string& path) {
  Result<std::string> text = ReadFileAtMost(path, kMaxFileBytes);
  if (text.status().code() == ErrorCode::kNotFound) return ReminderSettings();  // none set yet
  if (!text.ok()) return text.status();
  return ParseReminderSettings(*text, path);
}

Status WriteReminderSettings(const std::string& path, const ReminderSettings& s) {
  std::error_code ec;
  const std::filesystem::path target(path);
  if (target.has_parent_path()) {
    std::filesystem::create_directories(target.parent_path(), ec);
    if (ec) return Status::Io(target.parent_path().string() + ": " + ec.message());
  }
  // A temporary name of this process's own: two emotionctl writing at once never share one.
  const std::string temp = path + ".new." + std::to_string(getpid());
  {
    std::ofstream out(temp, std::ios::trunc);
    if (!out) return Status::Io(temp + ": cannot be created: " + std::strerror(errno));
    out << ReminderSettingsText(s);
    out.flush();
    if (!out) return Status::Io(temp + ": cannot be written: " + std::strerror(errno));
  }
  std::filesystem::rename(temp, target, ec);
  if (ec) {
    const std::string why = ec.message();
    std::filesystem::remove(temp, ec);
    return Status::Io(path + ": " + why);
  }
  return Status::Ok();
}

LocalNow LocalTimeNow() {
  LocalNow now;
  const std::time_t t = std::time(nullptr);
  std::tm local{};
  localtime_r(&t, &local);
  now.unix_s = static_cast<std::int64_t>(t);
  char day[16];
  std::strftime(day, sizeof day, "%Y-%m-%d", &local);
  now.day = day;
  now.minute = local.tm_hour * 60 + local.tm_min;
  return now;
}

ReminderGate GateReminder(const ReminderSettings& s, const LocalNow& now) {
  if (!s.enabled) return ReminderGate::kOff;
  if (s.snoozed_until != 0 && now.unix_s < s.snoozed_until) return ReminderGate::kSnoozed;
  // A snooze only ever puts the reminder off: never before the planned time, and only on the
  // day it was set (one that ran out overnight, or while the PC was off, is forgotten).
  if (now.minute < s.at_minute) return ReminderGate::kNotYet;
  const bool snooze_ran_out_today = s.snoozed_until != 0 && s.reminded_on == now.day;
  if (s.reminded_on == now.day && !snooze_ran_out_today) return ReminderGate::kShown;
  return ReminderGate::kAsk;
}

std::string GateText(ReminderGate gate, const ReminderSettings& s) {
  switch (gate) {
    case ReminderGate::kOff:
      return "reminders are off (emotionctl reminder on HH:MM)";
    case ReminderGate::kSnoozed: {
      const std::time_t t = static_cast<std::time_t>(s.snoozed_until);
      std::tm local{};
      localtime_r(&t, &local);
      return "snoozed until " + ClockTime(local.tm_hour * 60 + local.tm_min);
    }
    case ReminderGate::kShown:
      return "shown today already";
    case ReminderGate::kNotYet:
      return "not before " + ClockTime(s.at_minute);
    case ReminderGate::kAsk:
      return "asking the server";
  }
  return "";
}

void ApplyChoice(ReminderSettings& s, const std::string& action, const LocalNow& now,
                 int snooze_min) {
  s.reminded_on = now.day;
  s.snoozed_until =
      action == "snooze" ? now.unix_s + static_cast<std::int64_t>(snooze_min) * 60 : 0;
}

}  // namespace emotion::ctl

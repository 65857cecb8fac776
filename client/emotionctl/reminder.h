// The home reminder (docs/programme.md, "Reminders"): a systemd user timer runs `emotionctl
// reminder check` every quarter of an hour; from the patient's planned time on, while a session
// is due today and none is done, it shows one desktop notification (Start now, In 30 minutes,
// Not today). The patient's settings and what was shown live in one small file; the decision is
// a pure function of it and the time, so that tests give it any day.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "emotion/status.h"

namespace emotion::ctl {

struct ReminderSettings {
  bool enabled = true;
  int at_minute = 18 * 60;         // the planned time: minutes after local midnight
  std::int64_t snoozed_until = 0;  // Unix seconds; 0: not snoozed
  std::string reminded_on;         // the local day ("2027-01-06") a reminder was last shown
  bool operator==(const ReminderSettings&) const = default;
};

// $XDG_CONFIG_HOME/emotion/reminder, else ~/.config/emotion/reminder.
std::string DefaultReminderFile();
// The file's settings; a file that does not exist is the defaults. A file over 4 KiB, a line
// that is not "key value" or a value out of range is an error naming the file and the line.
Result<ReminderSettings> ReadReminderSettings(const std::string& path);
// The same from the file's text; `name` (the path) goes in front of an error.
Result<ReminderSettings> ParseReminderSettings(std::string_view text, const std::string& name);
// The file's text, as ParseReminderSettings reads it back.
std::string ReminderSettingsText(const ReminderSettings& s);
// Written whole to a temporary file beside it, then renamed over it.
Status WriteReminderSettings(const std::string& path, const ReminderSettings& s);

// "18:30" into minutes after midnight, or an error saying what is wrong.
Result<int> ParseClockTime(const std::string& text);
std::string ClockTime(int minute);

// The local time a check runs at.
struct LocalNow {
  std::int64_t unix_s = 0;
  std::string day;  // "2027-01-06"
  int minute = 0;   // after local midnight
};
// The machine's local time now (its TZ).
LocalNow LocalTimeNow();

// What a check does before it asks the server anything.
enum class ReminderGate {
  kOff,      // turned off
  kSnoozed,  // snoozed, and the snooze has not run out
  kShown,    // shown today already (and not snoozed since)
  kNotYet,   // before the planned time
  kAsk,      // ask the server whether a session is due
};
// A snooze only puts the reminder off: once it runs out the check asks again that day, but
// never before the planned time, and a snooze that ran out on another day is forgotten.
ReminderGate GateReminder(const ReminderSettings& s, const LocalNow& now);
// What the check says of `gate` ("snoozed until 18:45", ...).
std::string GateText(ReminderGate gate, const ReminderSettings& s);

// What a choice on the notification does to the settings at `now`: "snooze" asks again after
// `snooze_min` minutes; any other (Start now, Not today, closed, nothing) not again today.
void ApplyChoice(ReminderSettings& s, const std::string& action, const LocalNow& now,
                 int snooze_min);

}  // namespace emotion::ctl

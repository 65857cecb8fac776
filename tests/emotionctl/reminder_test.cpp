// The home reminder's rules and its settings file (client/emotionctl/reminder.h): when a check
// asks the server, and what each answer on the notification does; the check itself, with the
// server and a session bus, is in tests/server/emotionctl_test.cpp.
#include "reminder.h"

#include <catch2/catch.hpp>
#include <fstream>

#include "temp_dir.h"

namespace emotion::ctl {
namespace {

LocalNow At(const std::string& day, int hour, int minute, std::int64_t unix_s) {
  return {unix_s, day, hour * 60 + minute};
}

}  // namespace

TEST_CASE("reminder: asked from the planned time, once a day, again when a snooze runs out") {
  ReminderSettings s;
  s.at_minute = 18 * 60 + 30;
  const std::int64_t t0 = 1'799'280'000;
  CHECK(GateReminder(s, At("2027-01-06", 18, 29, t0)) == ReminderGate::kNotYet);
  CHECK(GateReminder(s, At("2027-01-06", 18, 30, t0)) == ReminderGate::kAsk);
  CHECK(GateText(ReminderGate::kNotYet, s) == "not before 18:30");

  // Shown, then snoozed for 30 minutes: quiet until then, asked again after.
  ApplyChoice(s, "snooze", At("2027-01-06", 18, 31, t0), 30);
  CHECK(s.reminded_on == "2027-01-06");
  CHECK(s.snoozed_until == t0 + 1800);
  CHECK(GateReminder(s, At("2027-01-06", 18, 45, t0 + 1799)) == ReminderGate::kSnoozed);
  CHECK(GateReminder(s, At("2027-01-06", 19, 1, t0 + 1800)) == ReminderGate::kAsk);
  const ReminderSettings snoozed = s;

  // Not today, Start now, a closed one or none, each from the snooze that ran out: not again
  // today; the next day from 18:30.
  for (const char* choice : {"skip", "start", ""}) {
    INFO("choice '" << choice << "'");
    s = snoozed;
    ApplyChoice(s, choice, At("2027-01-06", 19, 1, t0 + 1800), 30);
    CHECK(s.snoozed_until == 0);
    CHECK(GateReminder(s, At("2027-01-06", 23, 59, t0 + 20000)) == ReminderGate::kShown);
    CHECK(GateReminder(s, At("2027-01-07", 8, 0, t0 + 50000)) == ReminderGate::kNotYet);
    CHECK(GateReminder(s, At("2027-01-07", 18, 30, t0 + 86400)) == ReminderGate::kAsk);
  }

  // A snooze never brings the reminder before the planned time: not one that runs out the next
  // morning (snoozed late at night, or the PC was off), nor one set in the morning by hand.
  ReminderSettings late;
  late.at_minute = 23 * 60 + 30;
  ApplyChoice(late, "snooze", At("2027-01-06", 23, 45, t0), 30);
  CHECK(GateReminder(late, At("2027-01-07", 0, 15, t0 + 1800)) == ReminderGate::kNotYet);
  CHECK(GateReminder(late, At("2027-01-07", 23, 30, t0 + 85500)) == ReminderGate::kAsk);
  ReminderSettings morning;
  morning.at_minute = 18 * 60 + 30;
  ApplyChoice(morning, "snooze", At("2027-01-06", 8, 0, t0), 60);
  CHECK(GateReminder(morning, At("2027-01-06", 9, 0, t0 + 3600)) == ReminderGate::kNotYet);
  CHECK(GateReminder(morning, At("2027-01-06", 18, 30, t0 + 37800)) == ReminderGate::kAsk);
  s.enabled = false;
  CHECK(GateReminder(s, At("2027-01-07", 18, 30, t0 + 86400)) == ReminderGate::kOff);
}

TEST_CASE("reminder: times of day as HH:MM only") {
  CHECK(*ParseClockTime("00:00") == 0);
  CHECK(*ParseClockTime("07:05") == 7 * 60 + 5);
  CHECK(*ParseClockTime("23:59") == 23 * 60 + 59);
  for (const char* bad : {"24:00", "12:60", "7:05", " 7:05", "07-05", "07:05 ", "0a:00", ""}) {
    INFO(bad);
    const Result<int> r = ParseClockTime(bad);
    REQUIRE_FALSE(r.ok());
    CHECK(r.status().message().find("is not a time of day as HH:MM") != std::string::npos);
  }
  CHECK(ClockTime(7 * 60 + 5) == "07:05");
}

TEST_CASE("reminder: the settings file is written whole and read back, and a bad one named") {
  testing::TempDir dir;
  const std::string path = dir.file("sub/reminder");
  Result<ReminderSettings> none = ReadReminderSettings(path);
  REQUIRE(none.ok());
  CHECK(*none == ReminderSettings());  // no file: the defaults

  ReminderSettings s;
  s.enabled = false;
  s.at_minute = 9 * 60 + 15;
  s.snoozed_until = 1'799'280'000;
  s.reminded_on = "2027-01-06";
  REQUIRE(WriteReminderSettings(path, s).ok());
  Result<ReminderSettings> back = ReadReminderSettings(path);
  REQUIRE(back.ok());
  CHECK(*back == s);

  const std::vector<std::pair<std::string, std::string>> bad = {
      {"enabled maybe\n", ":1: enabled is yes or no"},
      {"# comment\nat 9\n", ":2: at: '9' is not a time of day"},
      {"snoozed_until -4\n", ":1: snoozed_until: '-4' is not Unix seconds"},
      {"snoozed_until 12x\n", ":1: snoozed_until: '12x' is not Unix seconds"},
      {"reminded_on 2027-02-30\n", ":1: reminded_on: '2027-02-30' is not a day"},
      {"colour blue\n", ":1: unknown key 'colour'"},
      {"at 09:00 10:00\n", ":1: 'at 09:00 10:00' is not 'key value'"},
      {"enabled\n", ":1: 'enabled' is not 'key value'"},
      {std::string(5000, '#') + "\n", ": larger than 4096 bytes"},
  };
  for (const auto& [text, what] : bad) {
    std::ofstream(path) << text;
    const Result<ReminderSettings> r = ReadReminderSettings(path);
    INFO(what);
    REQUIRE_FALSE(r.ok());
    CHECK(r.status().message().rfind(path + what, 0) == 0);  // begins with it
  }
}

}  // namespace emotion::ctl

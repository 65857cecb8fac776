// `emotionctl reminder`: the patient's reminder at home (docs/programme.md, "Reminders"). `on`,
// `off`, `snooze` and `status` change or read the settings file; `check`, which the systemd user
// timer runs, asks the server whether a session is due today and shows the notification.
#include <spawn.h>
#include <sys/types.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <string>

#include "commands.h"
#include "notify.h"
#include "reminder.h"
#include "remote.h"

extern char** environ;

namespace emotion::ctl {
namespace {

constexpr const char* kDefaultClient = "emotion-client --today";

// The patient's client, in a session of its own so that it outlives the timer's service.
Status StartClient(const std::string& command) {
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSID);
  const char* argv[] = {"/bin/sh", "-c", command.c_str(), nullptr};
  pid_t pid = 0;
  const int r =
      posix_spawn(&pid, "/bin/sh", nullptr, &attr, const_cast<char* const*>(argv), environ);
  posix_spawnattr_destroy(&attr);
  if (r != 0) return Status::Io("'" + command + "' did not start: " + std::strerror(r));
  return Status::Ok();
}

// "Reach and bend is due today; 2 of 3 sessions left this week."
std::string DueText(Remote& r, const v1::Programme& p) {
  std::map<std::string, std::string> titles;
  v1::ListRoutinesResponse listed;
  auto ctx = r.Ctx();
  if (r.routines()->ListRoutines(ctx.get(), v1::ListRoutinesRequest(), &listed).ok()) {
    for (const v1::Routine& routine : listed.routines()) titles[routine.id()] = routine.title();
  }
  std::string names;
  for (int i = 0; i < p.routines_size() && i < 3; ++i) {
    const std::string& id = p.routines(i).routine_id();
    const auto it = titles.find(id);
    if (!names.empty()) names += i + 1 == std::min(p.routines_size(), 3) ? " or " : ", ";
    names += it != titles.end() && !it->second.empty() ? it->second : id;
  }
  return names + " is due today; " + std::to_string(p.left_this_week()) + " of " +
         std::to_string(p.due_this_week()) + " sessions left this week.";
}

int Check(Remote& r, const std::string& path, ReminderSettings s) {
  std::string error;
  const auto wait_s = NumberOption(r.args(), "--wait", 300, 0, 3600, error);
  const auto snooze_min = NumberOption(r.args(), "--snooze-minutes", 30, 1, 720, error);
  if (!wait_s || !snooze_min) return UsageError(r.err(), "reminder check: " + error, kRemoteUsage);
  const LocalNow now = LocalTimeNow();
  const ReminderGate gate = GateReminder(s, now);
  if (gate != ReminderGate::kAsk) {
    r.out() << "reminder: " << GateText(gate, s) << "\n";
    return kExitOk;
  }
  if (!r.logged_in()) return Fail(r.err(), "reminder check: not logged in (emotionctl login)");
  v1::Programme p;
  {
    auto ctx = r.Ctx();
    if (grpc::Status st = r.programmes()->GetProgramme(ctx.get(), v1::GetProgrammeRequest(), &p);
        !st.ok()) {
      return r.Failed(st);
    }
  }
  if (!p.has_current() || !p.in_programme() || !p.due_today()) {
    ApplyChoice(s, "", now, 0);  // nothing to remind of today: no more questions today
    if (Status w = WriteReminderSettings(path, s); !w.ok()) return Fail(r.err(), w.message());
    r.out() << "reminder: nothing due today\n";
    return kExitOk;
  }
  Result<std::unique_ptr<Notifier>> notifier = Notifier::Connect();
  if (!notifier.ok()) return Fail(r.err(), "reminder check: " + notifier.status().message());
  Notification n;
  n.summary = "Time for your exercises";
  n.body = DueText(r, p);
  n.actions = {{"start", "Start now"},
               {"snooze", "In " + std::to_string(static_cast<int>(*snooze_min)) + " minutes"},
               {"skip", "Not today"}};
  Result<std::uint32_t> id = (*notifier)->Show(n);
  if (!id.ok()) return Fail(r.err(), "reminder check: " + id.status().message());
  // Shown: not again today unless snoozed, whatever happens next.
  ApplyChoice(s, "", now, 0);
  if (Status w = WriteReminderSettings(path, s); !w.ok()) return Fail(r.err(), w.message());
  r.out() << "reminder: shown: " << n.body << "\n";
  Result<NotificationOutcome> outcome =
      (*notifier)->Await(*id, std::chrono::milliseconds(static_cast<std::int64_t>(*wait_s * 1000)));
  if (!outcome.ok()) return Fail(r.err(), "reminder check: " + outcome.status().message());
  if (outcome->action == "snooze") {
    // The settings as they are now: the patient may have changed them while the check waited.
    Result<ReminderSettings> latest = ReadReminderSettings(path);
    if (!latest.ok()) return Fail(r.err(), latest.status().message());
    ApplyChoice(*latest, "snooze", LocalTimeNow(), static_cast<int>(*snooze_min));
    if (Status w = WriteReminderSettings(path, *latest); !w.ok()) return Fail(r.err(), w.message());
    r.out() << "reminder: " << GateText(ReminderGate::kSnoozed, *latest) << "\n";
  } else if (outcome->action == "start") {
    const std::string client = r.args().Option("--client").value_or(kDefaultClient);
    if (Status st = StartClient(client); !st.ok()) return Fail(r.err(), st.message());
    r.out() << "reminder: started " << client << "\n";
  } else if (outcome->action == "skip") {
    r.out() << "reminder: not today\n";
  } else if (!outcome->closed) {
    // No answer within --wait: as Not today, and its buttons, which nothing would hear any more,
    // go off the screen.
    const Status closed = (*notifier)->Close(*id);
    r.out() << "reminder: no answer; not today"
            << (closed.ok() ? std::string() : " (" + closed.message() + ")") << "\n";
  }
  return kExitOk;
}

}  // namespace

int ReminderCommand(Remote& r) {
  const std::string verb = r.args().Next().value_or("status");
  const std::string path = r.args().Option("--settings").value_or(DefaultReminderFile());
  Result<ReminderSettings> read = ReadReminderSettings(path);
  if (!read.ok()) return Fail(r.err(), read.status().message());
  ReminderSettings s = *read;
  if (verb == "check") return Check(r, path, s);
  if (verb == "on") {
    if (auto at = r.args().Positional()) {
      Result<int> minute = ParseClockTime(*at);
      if (!minute.ok())
        return UsageError(r.err(), "reminder on: " + minute.status().message(), kRemoteUsage);
      s.at_minute = *minute;
    }
    s.enabled = true;
    s.snoozed_until = 0;
  } else if (verb == "off") {
    s.enabled = false;
  } else if (verb == "snooze") {
    int minutes = 30;
    if (auto text = r.args().Positional()) {
      const auto v = ParseNumber(*text);
      if (!v || *v < 1 || *v > 720 || *v != static_cast<int>(*v))
        return UsageError(r.err(), "reminder snooze: minutes are a whole number, 1 to 720",
                          kRemoteUsage);
      minutes = static_cast<int>(*v);
    }
    ApplyChoice(s, "snooze", LocalTimeNow(), minutes);
  } else if (verb != "status") {
    return UsageError(r.err(), "reminder: unknown verb '" + verb + "'", kRemoteUsage);
  }
  if (verb != "status") {
    if (Status w = WriteReminderSettings(path, s); !w.ok()) return Fail(r.err(), w.message());
  }
  r.out() << "reminders " << (s.enabled ? "on at " + ClockTime(s.at_minute) : std::string("off"));
  const ReminderGate gate = GateReminder(s, LocalTimeNow());
  if (s.enabled && (gate == ReminderGate::kSnoozed || gate == ReminderGate::kShown))
    r.out() << "; " << GateText(gate, s);
  r.out() << " (" << path << ")\n";
  return kExitOk;
}

}  // namespace emotion::ctl

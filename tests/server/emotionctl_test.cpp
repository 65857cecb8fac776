// emotionctl's remote commands, the real program against the real server.
#include <sys/stat.h>

#include <catch2/catch.hpp>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "emotion/routine.h"
#include "server_fixture.h"
#include "session_bus.h"

namespace emotion::testing {
namespace {

struct Ctl {
  TestServer& server;
  TempDir dir;
  std::string env = {};  // "NAME=value " words before the command
  // Runs emotionctl with `args`, standard input from `input`; returns the exit code, and the
  // output (stdout and stderr together) in *output.
  int Run(const std::string& args, const std::string& input, std::string* output) {
    {
      std::ofstream in(dir.file("stdin"));
      in << input;
    }
    const std::string command =
        env + "XDG_CONFIG_HOME=" + dir.file("config") + " " + EMOTIONCTL_PATH +
        " --server 127.0.0.1:" + std::to_string(server.port()) + " " + args + " < " +
        dir.file("stdin") + " > " + dir.file("out") + " 2>&1";
    const int status = std::system(command.c_str());
    std::ifstream out(dir.file("out"));
    std::stringstream text;
    text << out.rdbuf();
    *output = text.str();
    return WEXITSTATUS(status);
  }
};

TEST_CASE("emotionctl: log in and manage accounts and sessions on the server") {
  TestServer server;
  Ctl ctl{server, {}};
  std::string out;
  REQUIRE(ctl.Run(std::string("login --user ") + kAdminName, std::string(kPassword) + "\n", &out) ==
          0);
  CHECK(out.find("as admin (admin)") != std::string::npos);
  struct stat st {};
  REQUIRE(stat(ctl.dir.file("config/emotion/token").c_str(), &st) == 0);
  CHECK((st.st_mode & 0777) == 0600);

  REQUIRE(ctl.Run("account create ann --role player", std::string(kPassword) + "\n", &out) == 0);
  REQUIRE(ctl.Run("account create tom --role therapist", std::string(kPassword) + "\n", &out) == 0);
  REQUIRE(ctl.Run("assign tom ann", "", &out) == 0);
  REQUIRE(ctl.Run("patients", "", &out) == 0);
  CHECK(out.find("ann") != std::string::npos);
  // Tom sees ann until she is unassigned.
  auto tom_sees = [&] {
    v1::ListAccountsResponse list;
    auto ctx = Ctx(server.Login("tom"));
    REQUIRE(server.accounts()->ListAccounts(ctx.get(), v1::ListAccountsRequest(), &list).ok());
    return list.accounts_size();
  };
  CHECK(tom_sees() == 1);
  REQUIRE(ctl.Run("unassign tom ann", "", &out) == 0);
  CHECK(out.find("ann is no longer assigned to tom") != std::string::npos);
  CHECK(tom_sees() == 0);
  REQUIRE(ctl.Run("assign tom ann", "", &out) == 0);
  CHECK(tom_sees() == 1);
  CHECK(ctl.Run("unassign tom", "", &out) == 2);
  REQUIRE(ctl.Run("session start sun-salutation --patient ann", "", &out) == 0);
  CHECK(out.find("session 1 started (live") != std::string::npos);
  REQUIRE(ctl.Run("sessions ann", "", &out) == 0);
  CHECK(out.find("sun-salutation    live      active") != std::string::npos);
  REQUIRE(ctl.Run("session show 1", "", &out) == 0);
  CHECK(out.find("not finished") != std::string::npos);
  REQUIRE(ctl.Run("session export 1 --format csv -o " + ctl.dir.file("t.csv"), "", &out) == 0);
  std::ifstream csv(ctl.dir.file("t.csv"));
  std::string header;
  std::getline(csv, header);
  CHECK(header.rfind("time_s,milestone,pelvis_qw", 0) == 0);
  CHECK(ctl.Run("session show 99", "", &out) == 1);
  CHECK(out.find("there is no session 99 that you may see") != std::string::npos);

  // The therapist sees the patient; the player only themselves.
  REQUIRE(ctl.Run("login --user tom", std::string(kPassword) + "\n", &out) == 0);
  REQUIRE(ctl.Run("progress ann", "", &out) == 0);
  // Tom records himself as an expert, and lists and exports his recording.
  REQUIRE(ctl.Run("session start sun-salutation-a --mode record", "", &out) == 0);
  CHECK(out.find("session 2 started (expert recording of sun-salutation-a): start your agent") !=
        std::string::npos);
  REQUIRE(ctl.Run("sessions", "", &out) == 0);
  CHECK(out.find("sun-salutation-a  record    active") != std::string::npos);
  REQUIRE(ctl.Run("session end 2", "", &out) == 0);
  REQUIRE(ctl.Run("session export 2 --format take -o " + ctl.dir.file("r.take"), "", &out) == 0);
  // He checks a routine file before he uploads it: nothing is stored until the upload.
  {
    std::string text(BuiltinRoutineText("sun-salutation"));
    text.replace(text.find("routine sun-salutation"), 22, "routine toms-salute");
    std::ofstream(ctl.dir.file("toms.routine")) << text;
  }
  REQUIRE(ctl.Run("routine upload " + ctl.dir.file("toms.routine") + " --check", "", &out) == 0);
  CHECK(out.find("checked toms-salute (12 milestones): it would upload") != std::string::npos);
  REQUIRE(ctl.Run("routine assign ann toms-salute", "", &out) == 1);
  REQUIRE(ctl.Run("routine upload " + ctl.dir.file("toms.routine"), "", &out) == 0);
  CHECK(out.find("uploaded toms-salute") != std::string::npos);
  CHECK(ctl.Run("routine upload " + ctl.dir.file("toms.routine") + " --check", "", &out) == 1);
  CHECK(out.find("exists already") != std::string::npos);
  REQUIRE(ctl.Run("login --user ann", std::string(kPassword) + "\n", &out) == 0);
  REQUIRE(ctl.Run("sessions ann", "", &out) == 0);
  CHECK(ctl.Run("sessions tom", "", &out) == 1);
  CHECK(ctl.Run("session start sun-salutation --mode record", "", &out) == 1);
  CHECK(out.find("a player records no expert takes") != std::string::npos);
  CHECK(ctl.Run("session show 2", "", &out) == 1);
  CHECK(ctl.Run("account create eve --role player", std::string(kPassword) + "\n", &out) == 1);
  CHECK(out.find("may not create accounts") != std::string::npos);
  REQUIRE(ctl.Run("logout", "", &out) == 0);
  CHECK(ctl.Run("whoami", "", &out) == 1);
  CHECK(out.find("not logged in") != std::string::npos);
  CHECK(ctl.Run("login --user ann", "wrong password\n", &out) == 1);
  CHECK(out.find("wrong name or password") != std::string::npos);
}

TEST_CASE(
    "emotionctl: a broken log-in file is named when the server refuses, and login writes a good "
    "one") {
  TestServer server;
  Ctl ctl{server, {}};
  std::filesystem::create_directories(ctl.dir.file("config/emotion"));
  std::ofstream(ctl.dir.file("config/emotion/token")) << "only one line\n";
  std::string out;
  CHECK(ctl.Run("patients", "", &out) != 0);
  CHECK(out.find("token file") != std::string::npos);
  CHECK(out.find("login") != std::string::npos);
  REQUIRE(ctl.Run(std::string("login --user ") + kAdminName, std::string(kPassword) + "\n", &out) ==
          0);
  CHECK(ctl.Run("whoami", "", &out) == 0);
  CHECK(out.find(kAdminName) != std::string::npos);
}

TEST_CASE("emotionctl: health says SERVING while the server runs, and fails once it stopped") {
  TestServer server;
  Ctl ctl{server, {}};
  std::string out;
  CHECK(ctl.Run("health", "", &out) == 0);  // no log-in needed
  CHECK(out.find(": SERVING") != std::string::npos);
  server.server().Shutdown();
  CHECK(ctl.Run("health", "", &out) == 1);
  CHECK(out.find("SERVING") == std::string::npos);
}

}  // namespace
}  // namespace emotion::testing

namespace emotion::testing {
namespace {

TEST_CASE("emotionctl: a therapist prescribes, and the patient reads the programme and rates") {
  TestServer server;
  const std::int64_t ann = server.CreateAccount("ann", v1::ROLE_PLAYER);
  const std::int64_t tom = server.CreateAccount("tom", v1::ROLE_THERAPIST);
  server.Assign(tom, ann);
  Ctl therapist{server, {}};
  Ctl patient{server, {}};
  std::string out;
  REQUIRE(therapist.Run("login --user tom", std::string(kPassword) + "\n", &out) == 0);
  REQUIRE(patient.Run("login --user ann", std::string(kPassword) + "\n", &out) == 0);
  const std::string dates = " --from 2027-01-04 --until 2027-03-28";

  REQUIRE(therapist.Run("programme set ann --routines sun-salutation:20:1.5 --days mon,wed,fri" +
                            dates + " --time-zone Europe/Amsterdam --note 'Slowly, please.'" +
                            " --progression --bounds 10:30",
                        "", &out) == 0);
  INFO(out);
  CHECK(out.find("prescribed version 1") != std::string::npos);
  CHECK(out.find("on mon,wed,fri, 2027-01-04 to 2027-03-28 (Europe/Amsterdam)") !=
        std::string::npos);
  CHECK(out.find("sun-salutation: tolerance 20 deg, hold 1.5 s; progression 2 deg after 3 over "
                 "85 or 2 under 60, within 10 to 30 deg") != std::string::npos);
  CHECK(out.find("note: Slowly, please.") != std::string::npos);
  // The server's rules name the field; the words are checked here.
  CHECK(therapist.Run("programme set ann --routines sun-salutation:0 --times-per-week 3" + dates,
                      "", &out) == 1);
  CHECK(out.find("routines[0].tolerance_deg") != std::string::npos);
  CHECK(therapist.Run("programme set ann --routines sun-salutation --days mon,xyz" + dates, "",
                      &out) == 2);
  CHECK(out.find("--days: 'xyz' is not a day") != std::string::npos);
  CHECK(therapist.Run("programme set ann --routines sun-salutation:x --times-per-week 2" + dates,
                      "", &out) == 2);
  CHECK(therapist.Run(
            "programme set ann --routines sun-salutation --step 3 --times-per-week 2" + dates, "",
            &out) == 2);
  REQUIRE(therapist.Run("programme set ann --routines sun-salutation:25 --times-per-week 2" + dates,
                        "", &out) == 0);
  REQUIRE(therapist.Run("programme history ann", "", &out) == 0);
  const std::size_t second = out.find("version 2");
  const std::size_t first = out.find("version 1");
  CHECK(second != std::string::npos);
  CHECK(first != std::string::npos);
  CHECK(second < first);
  CHECK(out.find("2 sessions a week") != std::string::npos);
  // Another therapist's patient is not tom's to prescribe for.
  server.CreateAccount("bob", v1::ROLE_PLAYER);
  CHECK(therapist.Run("programme set bob --routines sun-salutation --times-per-week 2" + dates, "",
                      &out) == 1);

  REQUIRE(patient.Run("programme", "", &out) == 0);
  CHECK(out.find("version 2") != std::string::npos);
  CHECK(out.find("sun-salutation next: tolerance 25 deg, hold 1 s (0 sessions") !=
        std::string::npos);
  CHECK(out.find("this week: ") != std::string::npos);

  // The patient rates a session that is over.
  const v1::Session session = server.StartSession(server.Login("ann"), v1::SESSION_MODE_LIVE);
  const std::string id = std::to_string(session.id());
  CHECK(patient.Run("session rate " + id + " --exertion 4 --pain 1", "", &out) == 1);
  CHECK(out.find("not over yet") != std::string::npos);
  REQUIRE(patient.Run("session end " + id, "", &out) == 0);
  REQUIRE(patient.Run("session rate " + id + " --exertion 4 --pain 1", "", &out) == 0);
  CHECK(out.find("exertion 4, pain 1") != std::string::npos);
  CHECK(patient.Run("session rate " + id + " --exertion 11 --pain 0", "", &out) == 1);
  CHECK(out.find("Borg CR10") != std::string::npos);
  CHECK(patient.Run("session rate " + id + " --pain 1", "", &out) == 2);
  v1::GetProgrammeRequest req;
  v1::Programme programme;
  auto ctx = Ctx(server.Login("ann"));
  REQUIRE(server.programmes()->GetProgramme(ctx.get(), req, &programme).ok());
  REQUIRE(programme.recent_size() == 1);
  CHECK(programme.recent(0).exertion() == 4);
  CHECK(programme.recent(0).pain() == 1);
  REQUIRE(patient.Run("programme", "", &out) == 0);
  CHECK(out.find(id + "       ") != std::string::npos);
}

}  // namespace
namespace {

// The local day now ("2026-12-25"), as the reminder counts days.
std::string LocalDay() {
  const std::time_t t = std::time(nullptr);
  std::tm local{};
  localtime_r(&t, &local);
  char day[16];
  std::strftime(day, sizeof day, "%Y-%m-%d", &local);
  return day;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

TEST_CASE(
    "emotionctl: the reminder shows a notification while a session is due, then snoozes, "
    "starts the client, or keeps quiet") {
  TestServer server{[](server::ServerOptions& o) { o.accounts.token_ttl_s = 30 * 86400; }};
  server.clock().now = 1'799'247'600;  // Wednesday 2027-01-06 15:00 UTC
  const std::int64_t ann = server.CreateAccount("ann", v1::ROLE_PLAYER);
  server.CreateAccount("bob", v1::ROLE_PLAYER);
  const std::int64_t tom = server.CreateAccount("tom", v1::ROLE_THERAPIST);
  server.Assign(tom, ann);
  SessionBus bus;
  auto service = std::make_unique<FakeNotificationService>(bus);
  Ctl therapist{server, {}};
  Ctl patient{server, {}, "DBUS_SESSION_BUS_ADDRESS=" + bus.address() + " "};
  Ctl other{server, {}, "DBUS_SESSION_BUS_ADDRESS=" + bus.address() + " "};
  std::string out;
  REQUIRE(therapist.Run("login --user tom", std::string(kPassword) + "\n", &out) == 0);
  REQUIRE(patient.Run("login --user ann", std::string(kPassword) + "\n", &out) == 0);
  REQUIRE(other.Run("login --user bob", std::string(kPassword) + "\n", &out) == 0);
  REQUIRE(therapist.Run("programme set ann --routines sun-salutation:20 --times-per-week 3 "
                        "--from 2027-01-04 --until 2027-03-28",
                        "", &out) == 0);
  const std::string settings = patient.dir.file("config") + "/emotion/reminder";

  // The defaults, then the patient's own time; a time that is none is refused.
  REQUIRE(patient.Run("reminder", "", &out) == 0);
  CHECK(out.find("reminders on at 18:00 (" + settings + ")") != std::string::npos);
  CHECK(patient.Run("reminder on 25:00", "", &out) == 2);
  CHECK(out.find("'25:00' is not a time of day as HH:MM") != std::string::npos);
  REQUIRE(patient.Run("reminder on 00:00", "", &out) == 0);
  CHECK(out.find("reminders on at 00:00") != std::string::npos);

  // Due: the notification, with its buttons; the user presses "In 45 minutes", after changing
  // the planned time while it was on screen (once the check has marked the day shown).
  service->Press("snooze");
  service->BeforeAnswer([&] {
    for (int i = 0; i < 200 && ReadAll(settings).find("reminded_on") == std::string::npos; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::ofstream(settings) << "enabled yes\nat 00:05\nreminded_on " << LocalDay() << "\n";
  });
  const std::int64_t before = std::time(nullptr);
  REQUIRE(patient.Run("reminder check --wait 10 --snooze-minutes 45", "", &out) == 0);
  INFO(out);
  CHECK(out.find("reminder: shown: Sun salutation (Surya Namaskar) is due today; 3 of 3 sessions "
                 "left this week.") != std::string::npos);
  CHECK(out.find("reminder: snoozed until ") != std::string::npos);
  std::vector<ShownNotification> shown = service->shown();
  REQUIRE(shown.size() == 1);
  CHECK(shown[0].app_name == "E-Motion");
  CHECK(shown[0].summary == "Time for your exercises");
  CHECK(shown[0].action_keys == std::vector<std::string>{"start", "snooze", "skip"});
  CHECK(shown[0].action_labels ==
        std::vector<std::string>{"Start now", "In 45 minutes", "Not today"});
  CHECK(shown[0].desktop_entry == "emotion-client");
  CHECK(shown[0].hint_keys == std::vector<std::string>{"urgency", "desktop-entry"});
  std::string text = ReadAll(settings);
  INFO(text);
  CHECK(text.find("reminded_on " + LocalDay() + "\n") != std::string::npos);
  CHECK(text.find("at 00:05\n") != std::string::npos);  // the change made meanwhile is kept
  const std::size_t at = text.find("snoozed_until ");
  REQUIRE(at != std::string::npos);
  const std::int64_t until = std::stoll(text.substr(at + 14));
  CHECK(until >= before + 45 * 60);
  CHECK(until <= std::time(nullptr) + 45 * 60);
  // While snoozed nothing is asked or shown.
  REQUIRE(patient.Run("reminder check", "", &out) == 0);
  CHECK(out.find("reminder: snoozed until ") != std::string::npos);
  CHECK(service->shown().size() == 1);

  // The snooze ran out: shown again, and Start now starts the client.
  std::ofstream(settings) << "enabled yes\nat 00:00\nsnoozed_until 1000\nreminded_on " << LocalDay()
                          << "\n";
  service->Press("start");
  const std::string marker = patient.dir.file("client-started");
  REQUIRE(patient.Run("reminder check --wait 10 --client 'touch " + marker + "'", "", &out) == 0);
  CHECK(out.find("reminder: started touch ") != std::string::npos);
  for (int i = 0; i < 500 && !std::filesystem::exists(marker); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  CHECK(std::filesystem::exists(marker));
  CHECK(service->shown().size() == 2);
  // Nobody answers within --wait: as Not today, and the notification is taken off the screen.
  std::ofstream(settings) << "enabled yes\nat 00:00\n";
  service->LeaveUnanswered();
  REQUIRE(patient.Run("reminder check --wait 1", "", &out) == 0);
  CHECK(out.find("reminder: no answer; not today\n") != std::string::npos);
  REQUIRE(service->shown().size() == 3);
  CHECK(service->closed().size() == 1);
  CHECK(ReadAll(settings).find("reminded_on " + LocalDay()) != std::string::npos);
  service->Press("skip");

  // Once a day: the next check keeps quiet, and so does one with reminders off.
  REQUIRE(patient.Run("reminder check", "", &out) == 0);
  CHECK(out.find("reminder: shown today already") != std::string::npos);
  REQUIRE(patient.Run("reminder off", "", &out) == 0);
  CHECK(out.find("reminders off") != std::string::npos);
  REQUIRE(patient.Run("reminder check", "", &out) == 0);
  CHECK(out.find("reminder: reminders are off") != std::string::npos);
  CHECK(service->shown().size() == 3);

  // Nothing prescribed: nothing to remind of.
  REQUIRE(other.Run("reminder on 00:00", "", &out) == 0);
  REQUIRE(other.Run("reminder check", "", &out) == 0);
  CHECK(out.find("reminder: nothing due today") != std::string::npos);
  CHECK(service->shown().size() == 3);

  // No notification service on the bus: a failure that says so, and the day is not marked, so
  // the next quarter's check tries again.
  service.reset();
  std::ofstream(settings) << "enabled yes\nat 00:00\n";
  CHECK(patient.Run("reminder check", "", &out) == 1);
  CHECK(out.find("the notification service (org.freedesktop.Notifications) did not show it") !=
        std::string::npos);
  CHECK(ReadAll(settings) == "enabled yes\nat 00:00\n");

  // A settings file that does not read names its line.
  std::ofstream(settings) << "enabled yes\nat 7pm\n";
  CHECK(patient.Run("reminder check", "", &out) == 1);
  CHECK(out.find(settings + ":2: at: '7pm' is not a time of day") != std::string::npos);
}

}  // namespace emotion::testing

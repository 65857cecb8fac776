// The remote commands: emotionctl as a client of the session server (docs/server.md). Each
// command parses its arguments, makes one or a few gRPC calls and prints the answer; the server
// decides what the caller may do.
#include <fcntl.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <future>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "emotion/client/connection.h"
#include "emotion/client/report_source.h"
#include "emotion/client/token_file.h"
#include "emotion/feedback_json.h"
#include "emotion/routine.h"
#include "emotion/take_file.h"
#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/history.grpc.pb.h"
#include "emotion/v1/names.h"
#include "emotion/v1/routines.grpc.pb.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "files.h"
#include "remote.h"

namespace emotion::ctl {

const char* const kRemoteUsage =
    R"(Remote commands (emotionctl [--server HOST:PORT] [--ca FILE] [--token-file F] ...):
  login [--user NAME] [--password-file F]   log in; the token is kept in the token file
  logout | whoami | passwd
  patients                                  the patients you may see
  sessions [PATIENT]                        a patient's sessions (PATIENT: name or id); without one,
                                            your own (a therapist's: their expert recordings)
  session show ID [--json]                  a session and its feedback table
  session export ID --format csv|bvh|opensense|take -o FILE
  session report ID -o FILE.html            the therapist's report, one self-contained page
  session start ROUTINE [--mode live|calibrate|expert|playback|record] [--patient NAME] [--source ID]
                                            record: you, wearing the sensors, record the routine as
                                            an expert (a therapist or admin); end it with session end
  session end ID
  session rate ID --exertion 0-10 --pain 0-10
                                            how hard it felt (Borg CR10) and how much it hurt
  health                                    the server's gRPC health check (no log-in needed)
  progress PATIENT                          scores per finished session
  account create NAME --role player|therapist|admin [--password-file F]
  assign THERAPIST PATIENT                  (admin)
  unassign THERAPIST PATIENT                (admin)
  routine upload FILE [--expert-take F.take] [--check]
                                            --check: the server checks it, stores nothing
  routine assign PATIENT ROUTINE
  programme [show] [PATIENT]                the home programme today: what is due, adherence,
                                            the streak, each routine's next gate, the last sessions
  programme history PATIENT                 every version of the patient's prescription
  programme set PATIENT --routines ID[:TOLERANCE_DEG[:HOLD_S]],... --from DAY --until DAY
                (--times-per-week N | --days mon,wed,fri) [--time-zone ZONE] [--note TEXT]
                [--progression [--step DEG] [--bounds MIN:MAX]]
                                            a new version of the prescription (docs/programme.md)
  reminder [status]                         the home reminder's settings (docs/programme.md)
  reminder on [HH:MM] | off | snooze [MINUTES]
                                            remind from HH:MM while a session is due; stop; later
  reminder check [--wait S] [--snooze-minutes N] [--client CMD] [--settings FILE]
                                            what the timer runs: a notification if one is due
The token file is $XDG_CONFIG_HOME/emotion/token (default ~/.config/emotion/token), mode 0600:
the server address on line 1, the token on line 2.
)";

namespace {

std::string Date(std::int64_t unix_s) { return client::DateText(unix_s); }

const std::set<std::string> kGroups = {"health",   "login",    "logout",    "whoami",   "passwd",
                                       "patients", "sessions", "session",   "progress", "account",
                                       "assign",   "unassign", "programme", "reminder", "help"};

// A line from the terminal without echo, or from standard input when it is not a terminal.
std::string ReadSecret(const std::string& prompt, std::ostream& err) {
  std::string line;
  if (isatty(STDIN_FILENO)) {
    err << prompt << std::flush;
    termios old{};
    tcgetattr(STDIN_FILENO, &old);
    termios quiet = old;
    quiet.c_lflag &= ~static_cast<tcflag_t>(ECHO);
    tcsetattr(STDIN_FILENO, TCSANOW, &quiet);
    std::getline(std::cin, line);
    tcsetattr(STDIN_FILENO, TCSANOW, &old);
    err << "\n";
  } else {
    std::getline(std::cin, line);
  }
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return line;
}

// The standard grpc.health.v1.Health/Check for the whole server (service ""), through the
// generic stub: the request is then empty on the wire and the reply is field 1, a varint status
// (1 SERVING, 2 NOT_SERVING), so no copy of the health proto is needed. For container health
// checks and monitoring: exit 0 only when serving.
int Health(Remote& r) {
  grpc::GenericStub stub(r.channel());
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  grpc::ByteBuffer request(nullptr, 0), response;
  std::promise<grpc::Status> done;
  stub.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &response,
                 [&](grpc::Status s) { done.set_value(std::move(s)); });
  const grpc::Status s = done.get_future().get();
  if (!s.ok()) return r.Failed(s);
  std::vector<grpc::Slice> slices;
  std::string bytes;
  if (response.Dump(&slices).ok()) {
    for (const grpc::Slice& slice : slices) {
      bytes.append(reinterpret_cast<const char*>(slice.begin()), slice.size());
    }
  }
  // proto3 leaves out a zero value: an empty reply is UNKNOWN.
  const int status = bytes.size() == 2 && bytes[0] == 0x08 ? bytes[1] : bytes.empty() ? 0 : -1;
  const char* names[] = {"UNKNOWN", "SERVING", "NOT_SERVING", "SERVICE_UNKNOWN"};
  if (status < 0 || status > 3) return Fail(r.err(), "the health check's reply is not understood");
  r.out() << r.server() << ": " << names[status] << "\n";
  return status == 1 ? kExitOk : kExitFailure;
}

int Login(Remote& r) {
  std::string name;
  if (auto user = r.args().Option("--user")) {
    name = *user;
  } else {
    if (isatty(STDIN_FILENO)) r.err() << "name: " << std::flush;
    std::getline(std::cin, name);
  }
  std::string password;
  if (auto file = r.args().Option("--password-file")) {
    auto text = ReadWholeFile(*file, kMaxSecretFileBytes);
    if (!text.ok()) return Fail(r.err(), text.status().message());
    password = text->substr(0, text->find('\n'));
  } else {
    password = ReadSecret("password: ", r.err());
  }
  v1::LoginRequest req;
  req.set_name(name);
  req.set_password(password);
  v1::LoginResponse resp;
  auto ctx = r.Ctx(false);
  if (grpc::Status s = r.accounts()->Login(ctx.get(), req, &resp); !s.ok()) return r.Failed(s);
  if (Status s = client::WriteTokenFile(r.token_file(), {r.server(), resp.token()}); !s.ok()) {
    return Fail(r.err(), s.message());
  }
  r.out() << "logged in to " << r.server() << " as " << resp.account().name() << " ("
          << v1::RoleName(resp.account().role()) << ") until " << Date(resp.expires_unix())
          << " UTC\n";
  return kExitOk;
}

int Logout(Remote& r) {
  auto ctx = r.Ctx();
  v1::LogoutResponse resp;
  const grpc::Status s = r.accounts()->Logout(ctx.get(), v1::LogoutRequest(), &resp);
  std::error_code ec;
  std::filesystem::remove(r.token_file(), ec);
  if (!s.ok() && s.error_code() != grpc::StatusCode::UNAUTHENTICATED) return r.Failed(s);
  r.out() << "logged out\n";
  return kExitOk;
}

int WhoAmI(Remote& r) {
  v1::Account me;
  auto ctx = r.Ctx();
  if (grpc::Status s = r.accounts()->WhoAmI(ctx.get(), v1::WhoAmIRequest(), &me); !s.ok()) {
    return r.Failed(s);
  }
  r.out() << me.name() << " (" << v1::RoleName(me.role()) << ", id " << me.id() << ") on "
          << r.server() << "\n";
  return kExitOk;
}

int Passwd(Remote& r) {
  v1::ChangePasswordRequest req;
  req.set_old_password(ReadSecret("current password: ", r.err()));
  req.set_new_password(ReadSecret("new password: ", r.err()));
  v1::ChangePasswordResponse resp;
  auto ctx = r.Ctx();
  if (grpc::Status s = r.accounts()->ChangePassword(ctx.get(), req, &resp); !s.ok()) {
    return r.Failed(s);
  }
  r.out() << "password changed; your other log-ins have ended\n";
  return kExitOk;
}

int Patients(Remote& r) {
  v1::ListAccountsRequest req;
  req.set_role(v1::ROLE_PLAYER);
  v1::ListAccountsResponse resp;
  auto ctx = r.Ctx();
  if (grpc::Status s = r.accounts()->ListAccounts(ctx.get(), req, &resp); !s.ok()) {
    return r.Failed(s);
  }
  r.out() << std::left << std::setw(6) << "id" << std::setw(24) << "name"
          << "display name\n";
  for (const auto& a : resp.accounts()) {
    r.out() << std::setw(6) << a.id() << std::setw(24) << a.name() << a.display_name() << "\n";
  }
  return kExitOk;
}

void PrintSessionHeader(std::ostream& out) {
  out << std::left << std::setw(6) << "id" << std::setw(18) << "started (UTC)" << std::setw(18)
      << "routine" << std::setw(10) << "mode" << std::setw(13) << "state" << std::setw(8)
      << "frames"
      << "score\n";
}

void PrintSession(std::ostream& out, const v1::Session& s) {
  const bool recording = s.kind() == v1::SESSION_KIND_EXPERT_RECORDING;
  out << std::left << std::setw(6) << s.id() << std::setw(18) << Date(s.started_unix())
      << std::setw(18) << s.routine_id() << std::setw(10)
      << (recording ? "record" : v1::SessionModeName(s.mode())) << std::setw(13)
      << v1::SessionStateName(s.state()) << std::setw(8) << s.frame_count();
  if (s.state() == v1::SESSION_STATE_FINISHED) {
    out << std::fixed << std::setprecision(1) << s.score();
  } else {
    out << "-";
  }
  out << "\n";
}

int Sessions(Remote& r) {
  auto who = r.args().Next();
  int code = kExitFailure;
  v1::ListSessionsRequest req;  // no PATIENT: the caller's own
  if (who) {
    auto patient = r.Patient(*who, &code);
    if (!patient) return code;
    req.set_patient_id(*patient);
  }
  v1::ListSessionsResponse resp;
  auto ctx = r.Ctx();
  if (grpc::Status s = r.history()->ListSessions(ctx.get(), req, &resp); !s.ok()) {
    return r.Failed(s);
  }
  PrintSessionHeader(r.out());
  for (const auto& s : resp.sessions()) PrintSession(r.out(), s);
  return kExitOk;
}

int Progress(Remote& r) {
  auto who = r.args().Next();
  if (!who) return UsageError(r.err(), "progress needs a PATIENT", kRemoteUsage);
  int code = kExitFailure;
  auto patient = r.Patient(*who, &code);
  if (!patient) return code;
  v1::GetProgressRequest req;
  req.set_patient_id(*patient);
  req.set_routine_id(r.args().Option("--routine").value_or(""));
  v1::GetProgressResponse resp;
  auto ctx = r.Ctx();
  if (grpc::Status s = r.history()->GetProgress(ctx.get(), req, &resp); !s.ok()) {
    return r.Failed(s);
  }
  r.out() << std::left << std::setw(18) << "date (UTC)" << std::setw(9) << "session"
          << std::setw(18) << "routine" << std::right << std::setw(7) << "score" << std::setw(7)
          << "pose" << std::setw(8) << "timing" << std::setw(8) << "smooth"
          << "\n";
  for (const auto& p : resp.points()) {
    r.out() << std::left << std::setw(18) << Date(p.started_unix()) << std::setw(9)
            << p.session_id() << std::setw(18) << p.routine_id() << std::right << std::fixed
            << std::setprecision(1) << std::setw(7) << p.score() << std::setw(7) << p.pose_score()
            << std::setw(8) << p.timing_score() << std::setw(8) << p.smoothness_score() << "\n";
  }
  return kExitOk;
}

std::optional<std::int64_t> SessionId(Remote& r, const char* what, int* code) {
  auto text = r.args().Next();
  std::int64_t id = 0;
  if (!text || !ParseId(*text, &id)) {
    *code = UsageError(r.err(), std::string(what) + " needs a session ID", kRemoteUsage);
    return std::nullopt;
  }
  return id;
}

// `session report ID -o FILE`: the therapist's report (report.h) from what the server stores: the
// session, its feedback, the player's take, the routine with its expert take, and the progress.
int SessionReport(Remote& r, std::int64_t id) {
  const auto file = r.args().Option("-o");
  if (!file) return UsageError(r.err(), "session report needs -o FILE", kRemoteUsage);
  client::ReportInput in;
  client::ReportError error;
  if (!client::FetchReport(r.channel(), r.token(), id, in, error)) {
    return error.status.ok() ? Fail(r.err(), error.message) : r.Failed(error.status);
  }
  if (auto s = WriteWholeFile(*file, client::RenderReportHtml(in)); !s.ok())
    return Fail(r.err(), s.message());
  r.out() << "wrote " << *file << "\n";
  return kExitOk;
}

int SessionCommand(Remote& r) {
  auto sub = r.args().Next();
  if (!sub)
    return UsageError(r.err(), "session needs show, export, report, start, end or rate",
                      kRemoteUsage);
  int code = kExitFailure;
  if (*sub == "show") {
    auto id = SessionId(r, "session show", &code);
    if (!id) return code;
    v1::GetSessionRequest req;
    req.set_session_id(*id);
    v1::Session session;
    auto ctx = r.Ctx();
    if (grpc::Status s = r.history()->GetSession(ctx.get(), req, &session); !s.ok()) {
      return r.Failed(s);
    }
    v1::FeedbackResponse feedback;
    auto ctx2 = r.Ctx();
    const grpc::Status fs = r.history()->GetFeedback(ctx2.get(), req, &feedback);
    if (r.args().Has("--json")) {
      if (!fs.ok()) return r.Failed(fs);
      r.out() << feedback.json() << "\n";
      return kExitOk;
    }
    PrintSessionHeader(r.out());
    PrintSession(r.out(), session);
    if (fs.ok()) {
      r.out() << "\n" << feedback.table();
    } else if (fs.error_code() == grpc::StatusCode::NOT_FOUND) {
      r.out() << "\nno feedback: the session is not finished\n";
    } else {
      return r.Failed(fs);
    }
    return kExitOk;
  }
  if (*sub == "report") {
    auto id = SessionId(r, "session report", &code);
    if (!id) return code;
    return SessionReport(r, *id);
  }
  if (*sub == "export") {
    auto id = SessionId(r, "session export", &code);
    if (!id) return code;
    auto format = r.args().Option("--format");
    auto file = r.args().Option("-o");
    if (!format || !file) {
      return UsageError(r.err(), "session export needs --format and -o FILE", kRemoteUsage);
    }
    v1::ExportTakeRequest req;
    req.set_session_id(*id);
    req.set_format(*format);
    v1::ExportTakeResponse resp;
    auto ctx = r.Ctx();
    if (grpc::Status s = r.history()->ExportTake(ctx.get(), req, &resp); !s.ok()) {
      return r.Failed(s);
    }
    std::ofstream out(*file, std::ios::binary | std::ios::trunc);
    out << resp.content();
    if (!out) return Fail(r.err(), "cannot write " + *file);
    r.out() << "wrote " << *file << " (" << resp.content().size() << " bytes)\n";
    return kExitOk;
  }
  if (*sub == "start") {
    auto routine = r.args().Next();
    if (!routine) return UsageError(r.err(), "session start needs a ROUTINE", kRemoteUsage);
    v1::StartSessionRequest req;
    req.set_routine_id(*routine);
    const std::string mode = r.args().Option("--mode").value_or("live");
    if (mode == "live")
      req.set_mode(v1::SESSION_MODE_LIVE);
    else if (mode == "calibrate")
      req.set_mode(v1::SESSION_MODE_CALIBRATE);
    else if (mode == "expert")
      req.set_mode(v1::SESSION_MODE_EXPERT_PLAYBACK);
    else if (mode == "playback")
      req.set_mode(v1::SESSION_MODE_PLAYER_PLAYBACK);
    else if (mode == "record")
      req.set_kind(v1::SESSION_KIND_EXPERT_RECORDING);
    else
      return UsageError(r.err(), "--mode must be live, calibrate, expert, playback or record",
                        kRemoteUsage);
    if (auto who = r.args().Option("--patient")) {
      auto patient = r.Patient(*who, &code);
      if (!patient) return code;
      req.set_patient_id(*patient);
    }
    if (auto source = r.args().Option("--source")) {
      std::int64_t id = 0;
      if (!ParseId(*source, &id))
        return UsageError(r.err(), "--source needs a session ID", kRemoteUsage);
      req.set_source_session_id(id);
    }
    v1::Session session;
    auto ctx = r.Ctx();
    if (grpc::Status s = r.sessions()->StartSession(ctx.get(), req, &session); !s.ok()) {
      return r.Failed(s);
    }
    if (session.kind() == v1::SESSION_KIND_EXPERT_RECORDING) {
      r.out() << "session " << session.id() << " started (expert recording of "
              << session.routine_id()
              << "): start your agent, perform, then `emotionctl session end " << session.id()
              << "`\n";
    } else {
      r.out() << "session " << session.id() << " started (" << v1::SessionModeName(session.mode())
              << ", " << session.routine_id() << ")\n";
    }
    return kExitOk;
  }
  if (*sub == "end") {
    auto id = SessionId(r, "session end", &code);
    if (!id) return code;
    v1::EndSessionRequest req;
    req.set_session_id(*id);
    v1::Session session;
    auto ctx = r.Ctx();
    if (grpc::Status s = r.sessions()->EndSession(ctx.get(), req, &session); !s.ok()) {
      return r.Failed(s);
    }
    r.out() << "session " << session.id() << " " << v1::SessionStateName(session.state()) << "\n";
    return kExitOk;
  }
  if (*sub == "rate") {
    auto id = SessionId(r, "session rate", &code);
    if (!id) return code;
    return RateSession(r, *id);
  }
  return UsageError(r.err(), "unknown session command '" + *sub + "'", kRemoteUsage);
}

int Account(Remote& r) {
  auto sub = r.args().Next();
  auto name = r.args().Next();
  if (!sub || *sub != "create" || !name) {
    return UsageError(r.err(), "account create NAME --role ROLE", kRemoteUsage);
  }
  v1::RegisterRequest req;
  req.set_name(*name);
  const std::string role = r.args().Option("--role").value_or("player");
  if (role == "player")
    req.set_role(v1::ROLE_PLAYER);
  else if (role == "therapist")
    req.set_role(v1::ROLE_THERAPIST);
  else if (role == "admin")
    req.set_role(v1::ROLE_ADMIN);
  else
    return UsageError(r.err(), "--role must be player, therapist or admin", kRemoteUsage);
  if (auto display = r.args().Option("--display-name")) req.set_display_name(*display);
  if (auto file = r.args().Option("--password-file")) {
    auto text = ReadWholeFile(*file, kMaxSecretFileBytes);
    if (!text.ok()) return Fail(r.err(), text.status().message());
    req.set_password(text->substr(0, text->find('\n')));
  } else {
    req.set_password(ReadSecret("password for " + *name + ": ", r.err()));
  }
  v1::Account account;
  auto ctx = r.Ctx();
  if (grpc::Status s = r.accounts()->Register(ctx.get(), req, &account); !s.ok()) {
    return r.Failed(s);
  }
  r.out() << "created " << v1::RoleName(account.role()) << " " << account.name() << " (id "
          << account.id() << ")\n";
  return kExitOk;
}

// `assign` and `unassign`: the same request, to AssignPatient or UnassignPatient.
int Assign(Remote& r, bool assign) {
  const char* command = assign ? "assign" : "unassign";
  auto therapist_name = r.args().Next();
  auto patient_name = r.args().Next();
  if (!therapist_name || !patient_name) {
    return UsageError(r.err(), std::string(command) + " needs THERAPIST and PATIENT", kRemoteUsage);
  }
  int code = kExitFailure;
  auto therapist = r.Patient(*therapist_name, &code);  // any account name resolves the same way
  if (!therapist) return code;
  auto patient = r.Patient(*patient_name, &code);
  if (!patient) return code;
  v1::AssignPatientRequest req;
  req.set_therapist_id(*therapist);
  req.set_patient_id(*patient);
  v1::AssignPatientResponse resp;
  auto ctx = r.Ctx();
  auto accounts = r.accounts();
  const grpc::Status s = assign ? accounts->AssignPatient(ctx.get(), req, &resp)
                                : accounts->UnassignPatient(ctx.get(), req, &resp);
  if (!s.ok()) return r.Failed(s);
  r.out() << *patient_name << (assign ? " is now assigned to " : " is no longer assigned to ")
          << *therapist_name << "\n";
  return kExitOk;
}

int Routine(Remote& r) {
  auto sub = r.args().Next();
  int code = kExitFailure;
  if (sub && *sub == "upload") {
    auto file = r.args().Next();
    if (!file) return UsageError(r.err(), "routine upload needs a FILE", kRemoteUsage);
    auto text = ReadWholeFile(*file, kMaxRoutineFileBytes);
    if (!text.ok()) return Fail(r.err(), text.status().message());
    v1::UploadRoutineRequest req;
    req.set_routine_file(*text);
    if (auto take = r.args().Option("--expert-take")) {
      auto bytes = ReadWholeFile(*take, kMaxUploadTakeBytes);
      if (!bytes.ok()) return Fail(r.err(), bytes.status().message());
      req.set_expert_take(*bytes);
    }
    req.set_check_only(r.args().Has("--check"));
    v1::Routine routine;
    auto ctx = r.Ctx();
    if (grpc::Status s = r.routines()->UploadRoutine(ctx.get(), req, &routine); !s.ok()) {
      return r.Failed(s);
    }
    r.out() << (req.check_only() ? "checked " : "uploaded ") << routine.id() << " ("
            << routine.milestones_size() << " milestones)"
            << (req.check_only() ? ": it would upload; nothing is stored\n" : "\n");
    return kExitOk;
  }
  if (sub && *sub == "assign") {
    auto who = r.args().Next();
    auto routine = r.args().Next();
    if (!who || !routine) {
      return UsageError(r.err(), "routine assign needs PATIENT and ROUTINE", kRemoteUsage);
    }
    auto patient = r.Patient(*who, &code);
    if (!patient) return code;
    v1::AssignRoutineRequest req;
    req.set_patient_id(*patient);
    req.set_routine_id(*routine);
    v1::AssignRoutineResponse resp;
    auto ctx = r.Ctx();
    if (grpc::Status s = r.routines()->AssignRoutine(ctx.get(), req, &resp); !s.ok()) {
      return r.Failed(s);
    }
    r.out() << *routine << " assigned to " << *who << "\n";
    return kExitOk;
  }
  return UsageError(r.err(), "routine upload FILE | routine assign PATIENT ROUTINE", kRemoteUsage);
}

}  // namespace

bool IsRemoteCommand(const std::string& group) { return kGroups.count(group) > 0; }

int RunRemoteCommand(const std::string& group, Args& args, std::ostream& out, std::ostream& err) {
  if (group == "help" || args.WantsHelp()) {
    out << kRemoteUsage;
    return kExitOk;
  }
  // Each group's flags (its verbs', together); the connection's come with every group.
  static const std::map<std::string, std::vector<FlagSpec>> kFlags = {
      {"login", {{"--user", "NAME"}, {"--password-file", "FILE"}}},
      {"progress", {{"--routine", "ID"}}},
      {"session",
       {{"--json", nullptr},
        {"--format", "FORMAT"},
        {"--mode", "MODE"},
        {"--patient", "PATIENT"},
        {"--source", "SPEC"},
        {"--exertion", "0-10"},
        {"--pain", "0-10"},
        {"-o", "FILE"}}},
      {"programme",
       {{"--routines", "ID[:TOL[:HOLD]],..."},
        {"--times-per-week", "N"},
        {"--days", "mon,wed,..."},
        {"--from", "DAY"},
        {"--until", "DAY"},
        {"--time-zone", "ZONE"},
        {"--note", "TEXT"},
        {"--progression", nullptr},
        {"--step", "DEG"},
        {"--bounds", "MIN:MAX"}}},
      {"account", {{"--role", "ROLE"}, {"--display-name", "NAME"}, {"--password-file", "FILE"}}},
      {"routine", {{"--expert-take", "FILE.take"}, {"--check", nullptr}}},
      {"reminder",
       {{"--settings", "FILE"},
        {"--wait", "SECONDS"},
        {"--snooze-minutes", "N"},
        {"--client", "CMD"}}},
  };
  const auto flags = kFlags.find(group);
  if (Status s = args.Parse(group, flags == kFlags.end() ? std::vector<FlagSpec>{} : flags->second);
      !s.ok()) {
    return UsageError(err, s.message(), kRemoteUsage);
  }
  Remote remote(args, out, err);
  if (!remote.error().empty()) return Fail(err, remote.error());
  if (group == "login") return Login(remote);
  if (group == "health") return Health(remote);
  if (group == "reminder") return ReminderCommand(remote);  // only its check needs the log-in
  if (!remote.logged_in()) {
    const std::string why =
        remote.token_problem().empty() ? "no " + remote.token_file() : remote.token_problem();
    return Fail(
        err, "not logged in (" + why + "); run emotionctl --server " + remote.server() + " login");
  }
  if (group == "logout") return Logout(remote);
  if (group == "whoami") return WhoAmI(remote);
  if (group == "passwd") return Passwd(remote);
  if (group == "patients") return Patients(remote);
  if (group == "sessions") return Sessions(remote);
  if (group == "session") return SessionCommand(remote);
  if (group == "progress") return Progress(remote);
  if (group == "account") return Account(remote);
  if (group == "assign") return Assign(remote, true);
  if (group == "unassign") return Assign(remote, false);
  if (group == "routine") return Routine(remote);
  if (group == "programme") return ProgrammeCommand(remote);
  return UsageError(err, "unknown command '" + group + "'", kRemoteUsage);
}

}  // namespace emotion::ctl

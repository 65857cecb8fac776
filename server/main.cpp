// emotion-server: parses flags and runs the session server until SIGTERM or SIGINT
// (docs/server.md, operations).
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <string>

#include "ops/flags.h"
#include "ops/log.h"
#include "ops/program.h"
#include "server/server.h"
#include "server/storage/database.h"

namespace {

// What the command line says beyond ServerOptions.
struct Command {
  std::string port_file;
  std::string create_admin;  // a name: create this admin and exit
};

// Every flag of emotion-server, into `options` and `command` (docs/server.md).
void DeclareFlags(emotion::ops::Flags& flags, emotion::server::ServerOptions& options,
                  Command& command) {
  using emotion::server::PasswordLimits;
  constexpr std::int64_t kYear = 365LL * 24 * 3600;
  flags
      .Text("--listen", &options.listen, "HOST:PORT",
            "where to listen (default 127.0.0.1:50051; port 0: any free port)")
      .Text("--db", &options.db_path, "PATH|URL",
            "the database: an SQLite file (default var/emotion.db), or PostgreSQL as "
            "postgresql://USER@HOST:PORT/DB or a libpq \"host=... dbname=...\" string "
            "(docs/storage.md)")
      .Text("--port-file", &command.port_file, "FILE",
            "write the bound port there once the server accepts connections")
      .Text("--metrics-listen", &options.metrics_listen, "[HOST:]PORT",
            "serve /metrics for Prometheus there (a bare port: 127.0.0.1; no authentication: "
            "keep it on loopback or a private network)")
      .Text("--advertise", &options.advertise, "HOST:PORT",
            "one of several replicas on one database: the address clients and the other "
            "replicas reach this one at (port 0: the bound port); live sessions then run under "
            "leases (docs/server.md)")
      .Text("--peer-ca", &options.peer_ca_file, "FILE",
            "the CA (PEM) of the other replicas' advertised addresses when they are TLS, for "
            "the calls forwarded to them")
      .Text("--tls-cert", &options.tls_cert_file, "FILE", "serve TLS (PEM), with --tls-key")
      .Text("--tls-key", &options.tls_key_file, "FILE", "the key of --tls-cert (PEM)")
      .Switch("--allow-remote", &options.allow_remote,
              "listen on a non-loopback address without TLS")
      .Switch("--allow-self-registration", &options.service.allow_self_registration,
              "anyone may create a player account")
      .Integer("--token-ttl-s", &options.accounts.token_ttl_s, 1, kYear, "N",
               "log-ins last N seconds (default 43200, 12 h)")
      .Switch("--synchronous-normal", &options.database.synchronous_full,
              "no fsync per commit: faster, but a power cut may lose frames the agents were "
              "told are stored (the default fsyncs every commit)",
              false)
      .Switch("--synchronous-full", &options.database.synchronous_full,
              "the default; kept so that older service files still run")
      .Integer(
          "--db-max-mb", 1, 16LL * 1024 * 1024,
          [&](std::int64_t mb) { options.database.max_bytes = mb * 1024 * 1024; }, "N",
          "let the database grow to at most N MiB, then refuse new frames")
      .Integer(
          "--patient-quota-hours", 1, 100000,
          [&](std::int64_t h) { options.service.max_stored_frames_per_patient = h * 3600 * 100; },
          "N", "frames one patient may store, in hours at 100 Hz (default 10)")
      .Integer("--patient-sessions-per-day", &options.service.max_sessions_per_patient_per_day, 1,
               100000, "N", "sessions one patient may start in 24 hours (default 200)")
      .Integer(
          "--commit-interval-ms", 0, 10000,
          [&](std::int64_t ms) { options.commit_interval = std::chrono::milliseconds(ms); }, "N",
          "shortest time between two group commits (default 50)")
      .Action(
          "--insecure-fast-password-hashing",
          [&] { options.accounts.password_limits = PasswordLimits::Minimum(); },
          "the weakest Argon2 limits: for tests only")
      .Text("--create-admin", &command.create_admin, "NAME",
            "create an admin account in --db (the password on standard input) and exit");
}

}  // namespace

int main(int argc, char** argv) {
  using namespace emotion::server;
  ServerOptions options;
  Command command;
  emotion::ops::Flags flags("emotion-server",
                            "usage: emotion-server [options]\n"
                            "       emotion-server --create-admin NAME [--db PATH|URL]   "
                            "(password on standard input)");
  DeclareFlags(flags, options, command);
  if (const int exit_code = flags.Finish(flags.Parse(argc, argv)); exit_code >= 0) return exit_code;
  const std::string& port_file = command.port_file;
  const std::string& create_admin = command.create_admin;
  const bool db_given = flags.given("--db");
  if (!db_given) {
    std::error_code ec;
    std::filesystem::create_directories("var", ec);
  }

  if (!create_admin.empty()) {
    if (isatty(STDIN_FILENO)) std::cerr << "password for " << create_admin << ": " << std::flush;
    std::string password;
    std::getline(std::cin, password);
    if (!password.empty() && password.back() == '\r') password.pop_back();
    const ApiStatus s =
        CreateAdmin(options.db_path, create_admin, password, options.accounts.password_limits);
    if (!s.ok()) {
      std::cerr << "emotion-server: " << s.message() << "\n";
      return 1;
    }
    std::cout << "admin '" << create_admin << "' created in "
              << emotion::storage::Redacted(options.db_path) << "\n";
    return 0;
  }

  const sigset_t stop_signals = emotion::ops::BlockStopSignals();

  using emotion::ops::Log;
  using emotion::ops::Severity;
  emotion::ops::SetProgram("emotion-server");
  auto server = Server::Start(options);
  if (!server.ok()) {
    Log(Severity::kError, "start_failed", server.status().message());
    return 1;
  }
  const std::string database = emotion::storage::Redacted(options.db_path);
  const std::string port = std::to_string((*server)->port());
  Log(Severity::kInfo, "listening", "listening on port " + port + ", database " + database,
      {{"port", port}, {"database", database}});
  if ((*server)->metrics_port() != 0) {
    const std::string metrics = std::to_string((*server)->metrics_port());
    Log(Severity::kInfo, "metrics_listening", "metrics on port " + metrics, {{"port", metrics}});
  }
  if (!port_file.empty()) {
    if (const emotion::Status s = emotion::ops::WritePortFile(port_file, (*server)->port());
        !s.ok()) {
      Log(Severity::kError, "start_failed", s.message());
      return 1;
    }
  }
  const std::string signal_name = emotion::ops::WaitForStopSignal(stop_signals);
  Log(Severity::kInfo, "stopping", "stopping (" + signal_name + ")");
  (*server)->Shutdown();
  Log(Severity::kInfo, "stopped", "stopped");
  return 0;
}

// emotion-server: parses flags and runs the session server until SIGTERM or SIGINT
// (docs/server.md, operations).
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "ops/log.h"
#include "server/server.h"
#include "server/storage/database.h"

namespace {

constexpr const char* kUsage = R"(usage: emotion-server [options]
       emotion-server --create-admin NAME [--db PATH|URL]   (password on standard input)

  --listen HOST:PORT          where to listen (default 127.0.0.1:50051; port 0: any free port)
  --db PATH|URL               the database: an SQLite file (default var/emotion.db), or
                              PostgreSQL as postgresql://USER@HOST:PORT/DB or a libpq
                              "host=... dbname=..." string (docs/storage.md)
  --port-file FILE            write the bound port there once the server accepts connections
  --metrics-listen [HOST:]PORT   serve /metrics for Prometheus there (a bare port: 127.0.0.1;
                              no authentication: keep it on loopback or a private network)
  --advertise HOST:PORT       one of several replicas on one database: the address clients
                              and the other replicas reach this one at (port 0: the bound
                              port); live sessions then run under leases (docs/server.md)
  --peer-ca FILE              the CA (PEM) of the other replicas' advertised addresses when
                              they are TLS, for the calls forwarded to them
  --tls-cert FILE --tls-key FILE   serve TLS (PEM)
  --allow-remote              listen on a non-loopback address without TLS
  --allow-self-registration   anyone may create a player account
  --token-ttl-s N             log-ins last N seconds (default 43200, 12 h)
  --synchronous-normal        no fsync per commit: faster, but a power cut may lose frames the
                              agents were told are stored (the default fsyncs every commit)
  --db-max-mb N               let the database grow to at most N MiB, then refuse new frames
  --patient-quota-hours N     frames one patient may store, in hours at 100 Hz (default 10)
  --patient-sessions-per-day N   sessions one patient may start in 24 hours (default 200)
  --commit-interval-ms N      shortest time between two group commits (default 50)
  --insecure-fast-password-hashing   the weakest Argon2 limits: for tests only
)";

int Usage(const std::string& what) {
  std::cerr << "emotion-server: " << what << "\n" << kUsage;
  return 2;
}

bool ParseInt(const std::string& text, long long min, long long max, long long* out) {
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (errno != 0 || end == text.c_str() || *end != '\0' || v < min || v > max) return false;
  *out = v;
  return true;
}

// Writes the port to `path` whole or not at all (a temporary file renamed), so a reader that
// sees the file sees the number.
bool WritePortFile(const std::string& path, int port) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << port << "\n";
    if (!out) return false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  return !ec;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace emotion::server;
  ServerOptions options;
  std::string port_file, create_admin;
  bool db_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    long long n = 0;
    std::string v;
    if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--listen") {
      if (!value(&options.listen)) return Usage("--listen needs HOST:PORT");
    } else if (a == "--db") {
      if (!value(&options.db_path)) return Usage("--db needs a path");
      db_given = true;
    } else if (a == "--metrics-listen") {
      if (!value(&options.metrics_listen)) return Usage("--metrics-listen needs [HOST:]PORT");
    } else if (a == "--peer-ca") {
      if (!value(&options.peer_ca_file)) return Usage("--peer-ca needs a file");
    } else if (a == "--advertise") {
      if (!value(&options.advertise)) return Usage("--advertise needs HOST:PORT");
    } else if (a == "--port-file") {
      if (!value(&port_file)) return Usage("--port-file needs a path");
    } else if (a == "--tls-cert") {
      if (!value(&options.tls_cert_file)) return Usage("--tls-cert needs a file");
    } else if (a == "--tls-key") {
      if (!value(&options.tls_key_file)) return Usage("--tls-key needs a file");
    } else if (a == "--allow-remote") {
      options.allow_remote = true;
    } else if (a == "--allow-self-registration") {
      options.service.allow_self_registration = true;
    } else if (a == "--synchronous-full") {
      options.database.synchronous_full =
          true;  // the default; kept so that older service files still run
    } else if (a == "--synchronous-normal") {
      options.database.synchronous_full = false;
    } else if (a == "--db-max-mb") {
      if (!value(&v) || !ParseInt(v, 1, 16LL * 1024 * 1024, &n)) {
        return Usage("--db-max-mb needs mebibytes between 1 and 16777216");
      }
      options.database.max_bytes = n * 1024 * 1024;
    } else if (a == "--patient-quota-hours") {
      if (!value(&v) || !ParseInt(v, 1, 100000, &n)) {
        return Usage("--patient-quota-hours needs hours between 1 and 100000");
      }
      options.service.max_stored_frames_per_patient = n * 3600 * 100;
    } else if (a == "--patient-sessions-per-day") {
      if (!value(&v) || !ParseInt(v, 1, 100000, &n)) {
        return Usage("--patient-sessions-per-day needs a count between 1 and 100000");
      }
      options.service.max_sessions_per_patient_per_day = n;
    } else if (a == "--insecure-fast-password-hashing") {
      options.accounts.password_limits = PasswordLimits::Minimum();
    } else if (a == "--token-ttl-s") {
      if (!value(&v) || !ParseInt(v, 1, 365LL * 24 * 3600, &n)) {
        return Usage("--token-ttl-s needs seconds between 1 and a year");
      }
      options.accounts.token_ttl_s = n;
    } else if (a == "--commit-interval-ms") {
      if (!value(&v) || !ParseInt(v, 0, 10000, &n)) {
        return Usage("--commit-interval-ms needs milliseconds between 0 and 10000");
      }
      options.commit_interval = std::chrono::milliseconds(n);
    } else if (a == "--create-admin") {
      if (!value(&create_admin)) return Usage("--create-admin needs a name");
    } else {
      return Usage("unknown option '" + a + "'");
    }
  }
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

  // Signals are taken by sigwait() below; every thread started from here on inherits the mask.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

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
  if (!port_file.empty() && !WritePortFile(port_file, (*server)->port())) {
    std::cerr << "emotion-server: cannot write " << port_file << "\n";
    return 1;
  }
  int signal_number = 0;
  sigwait(&stop_signals, &signal_number);
  Log(Severity::kInfo, "stopping", std::string("stopping (") + strsignal(signal_number) + ")");
  (*server)->Shutdown();
  Log(Severity::kInfo, "stopped", "stopped");
  return 0;
}

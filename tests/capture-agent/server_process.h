// The emotion-server program as a child process for the agent's tests: start it on a port
// (0: any), stop it with a signal, start it again on the same port and database.
#pragma once

#include <sys/types.h>

#include <memory>
#include <string>
#include <vector>

#include "temp_dir.h"

namespace emotion::agent::testing {

class ServerProcess {
 public:
  // Runs `emotion-server --listen 127.0.0.1:<port> --db <db> --port-file <dir>/port` and waits
  // (deadline 20 s) until the port file names the port it accepts connections on.
  // `extra`: more flags (--tls-cert F --tls-key F, say).
  ServerProcess(const std::string& db, const std::string& dir, int port = 0,
                std::vector<std::string> extra = {});
  ~ServerProcess();  // SIGKILL if still running

  int port() const { return port_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  // Sends `signal` and waits for the process to end.
  void Stop(int signal);

  // `emotion-server --create-admin NAME --db DB` with the password on standard input.
  static void CreateAdmin(const std::string& db, const std::string& name, const std::string& password);

 private:
  pid_t pid_ = -1;
  int port_ = 0;
};

// A temporary folder with a database that has the admin ("admin", "admin-password-1"), and
// emotion-server running on it (a test may stop it and start another on the same port).
struct FreshServer {
  emotion::testing::TempDir dir;
  std::string db = dir.file("x.db");
  std::unique_ptr<ServerProcess> server;
  FreshServer();
  std::string address() const { return server->address(); }
};

}  // namespace emotion::agent::testing

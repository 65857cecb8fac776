// The emotion-server program as a child process, for the tests that kill it (kill -9, SIGTERM),
// restart it on the same port and database, or run it as a clinic does (the load generator).
// Test-only: it always passes --insecure-fast-password-hashing. Throws std::runtime_error when
// the program cannot be started (a test reports that as failed; the load generator exits).
// No Catch in here: the load generator uses it too.
#pragma once

#include <grpcpp/grpcpp.h>
#include <sys/types.h>

#include <memory>
#include <string>
#include <vector>

namespace emotion::testing {

class ServerProcess {
 public:
  // Runs `emotion-server --listen 127.0.0.1:<port> --db <db> --port-file <dir>/port <extra>`
  // (port 0: any) and waits, with a deadline of 20 s, until the port file names the port it
  // accepts connections on.
  ServerProcess(const std::string& db, const std::string& dir, int port = 0,
                std::vector<std::string> extra = {});
  ~ServerProcess();  // SIGKILLs it if still running
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  int port() const { return port_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  pid_t pid() const { return pid_; }
  // A plain-text channel to it that takes messages up to 64 MiB (whole takes).
  std::shared_ptr<grpc::Channel> channel() const;

  void Kill(int signal);
  // Waits for the process to end; its status as from waitpid (-1 when it was not running).
  int Wait();
  // Kill, then Wait.
  void Stop(int signal);

  // `emotion-server --create-admin NAME --db DB` with the password on standard input.
  static void CreateAdmin(const std::string& db, const std::string& name,
                          const std::string& password);

 private:
  pid_t pid_ = -1;
  int port_ = 0;
};

}  // namespace emotion::testing

// The emotion-server program as a child process, for the tests that kill it (kill -9, SIGTERM).
#pragma once

#include <sys/types.h>

#include <grpcpp/grpcpp.h>

#include <string>
#include <vector>

namespace emotion::testing {

class ChildServer {
 public:
  // Starts `emotion-server --listen 127.0.0.1:0 --db <db> --port-file ... <extra>` and waits
  // (with a deadline) until it has written its port. Throws std::runtime_error when it cannot
  // (a test reports it as failed; the load generator exits). No Catch in here: the load
  // generator uses it too.
  ChildServer(const std::string& db, const std::string& dir, std::vector<std::string> extra = {});
  ~ChildServer();  // SIGKILLs it if still running

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  std::shared_ptr<grpc::Channel> channel() const;
  void Kill(int signal);
  // Waits for the process to end; its exit status as from waitpid (-1 on failure).
  int Wait();

 private:
  pid_t pid_ = -1;
  int port_ = 0;
};

}  // namespace emotion::testing

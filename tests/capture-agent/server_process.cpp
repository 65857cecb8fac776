#include "server_process.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>
#include <vector>

namespace emotion::agent::testing {

namespace {

pid_t Spawn(const std::vector<std::string>& args, int stdin_fd) {
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    if (stdin_fd >= 0) {
      dup2(stdin_fd, STDIN_FILENO);
      close(stdin_fd);
    }
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

}  // namespace

ServerProcess::ServerProcess(const std::string& db, const std::string& dir, int port,
                             std::vector<std::string> extra) {
  const std::string port_file = dir + "/port";
  std::filesystem::remove(port_file);
  std::vector<std::string> args = {EMOTION_SERVER_PATH, "--listen", "127.0.0.1:" + std::to_string(port),
                                   "--db", db, "--port-file", port_file};
  args.insert(args.end(), extra.begin(), extra.end());
  pid_ = Spawn(args, -1);
  // Poll for the real condition (the file with the port), with a deadline; the server writes it
  // once it accepts connections.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream f(port_file);
    int p = 0;
    if (f >> p && p > 0) {
      port_ = p;
      return;
    }
    int status;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      throw std::runtime_error("emotion-server exited before writing its port");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  throw std::runtime_error("emotion-server did not write its port within 20 s");
}

ServerProcess::~ServerProcess() {
  if (pid_ > 0) Stop(SIGKILL);
}

void ServerProcess::Stop(int signal) {
  if (pid_ <= 0) return;
  kill(pid_, signal);
  int status;
  waitpid(pid_, &status, 0);
  pid_ = -1;
}

void ServerProcess::CreateAdmin(const std::string& db, const std::string& name, const std::string& password) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe failed");
  const pid_t pid = Spawn({EMOTION_SERVER_PATH, "--create-admin", name, "--db", db}, fds[0]);
  close(fds[0]);
  const std::string line = password + "\n";
  if (write(fds[1], line.data(), line.size()) != static_cast<ssize_t>(line.size())) throw std::runtime_error("write failed");
  close(fds[1]);
  int status;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) throw std::runtime_error("emotion-server --create-admin failed");
}

FreshServer::FreshServer() {
  ServerProcess::CreateAdmin(db, "admin", "admin-password-1");
  server = std::make_unique<ServerProcess>(db, dir.path().string());
}

}  // namespace emotion::agent::testing

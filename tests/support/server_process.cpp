#include "server_process.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>

namespace emotion::testing {

namespace {

constexpr const char* kFastHashing = "--insecure-fast-password-hashing";

// fork and exec; `stdin_fd` (when not -1) becomes the child's standard input.
pid_t Spawn(std::vector<std::string> args, int stdin_fd) {
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("cannot fork for emotion-server");
  if (pid == 0) {
    if (stdin_fd >= 0) {
      dup2(stdin_fd, STDIN_FILENO);
      close(stdin_fd);
    }
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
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
  std::vector<std::string> args = {EMOTION_SERVER_PATH,
                                   "--listen",
                                   "127.0.0.1:" + std::to_string(port),
                                   "--db",
                                   db,
                                   "--port-file",
                                   port_file,
                                   kFastHashing};
  args.insert(args.end(), extra.begin(), extra.end());
  pid_ = Spawn(std::move(args), -1);
  // The port file appears (whole: written, then renamed) once the server accepts connections.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream in(port_file);
    int p = 0;
    if (in >> p && p > 0) {
      port_ = p;
      return;
    }
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      throw std::runtime_error("emotion-server exited before it listened");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  Stop(SIGKILL);
  throw std::runtime_error("emotion-server did not write its port within 20 s");
}

ServerProcess::~ServerProcess() { Stop(SIGKILL); }

std::shared_ptr<grpc::Channel> ServerProcess::channel() const {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  return grpc::CreateCustomChannel(address(), grpc::InsecureChannelCredentials(), args);
}

void ServerProcess::Kill(int signal) {
  if (pid_ > 0) kill(pid_, signal);
}

int ServerProcess::Wait() {
  if (pid_ <= 0) return -1;
  int status = 0;
  const pid_t r = waitpid(pid_, &status, 0);
  pid_ = -1;
  return r < 0 ? -1 : status;
}

void ServerProcess::Stop(int signal) {
  Kill(signal);
  (void)Wait();
}

void ServerProcess::CreateAdmin(const std::string& db, const std::string& name,
                                const std::string& password) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe failed");
  const pid_t pid =
      Spawn({EMOTION_SERVER_PATH, "--create-admin", name, "--db", db, kFastHashing}, fds[0]);
  close(fds[0]);
  const std::string line = password + "\n";
  const bool written = write(fds[1], line.data(), line.size()) == static_cast<ssize_t>(line.size());
  close(fds[1]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (!written) throw std::runtime_error("cannot write the password to emotion-server");
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error("emotion-server --create-admin failed");
  }
}

}  // namespace emotion::testing

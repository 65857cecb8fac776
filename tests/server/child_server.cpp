#include "child_server.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>

namespace emotion::testing {

ChildServer::ChildServer(const std::string& db, const std::string& dir,
                         std::vector<std::string> extra) {
  const std::string port_file = dir + "/port";
  std::filesystem::remove(port_file);
  std::vector<std::string> args = {EMOTION_SERVER_PATH, "--listen", "127.0.0.1:0", "--db", db,
                                   "--port-file", port_file, "--insecure-fast-password-hashing"};
  args.insert(args.end(), extra.begin(), extra.end());
  pid_ = fork();
  if (pid_ < 0) throw std::runtime_error("cannot fork for emotion-server");
  if (pid_ == 0) {
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  // The port file appears (whole: written and renamed) once the server accepts connections.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream in(port_file);
    if (in >> port_) break;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) != 0) {  // it must not have died
      pid_ = -1;
      throw std::runtime_error("emotion-server exited before it listened");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (port_ <= 0) throw std::runtime_error("emotion-server did not write its port in 20 s");
}

ChildServer::~ChildServer() {
  if (pid_ > 0) {
    kill(pid_, SIGKILL);
    Wait();
  }
}

std::shared_ptr<grpc::Channel> ChildServer::channel() const {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  return grpc::CreateCustomChannel("127.0.0.1:" + std::to_string(port_),
                                   grpc::InsecureChannelCredentials(), args);
}

void ChildServer::Kill(int signal) { kill(pid_, signal); }

int ChildServer::Wait() {
  if (pid_ <= 0) return -1;
  int status = 0;
  const pid_t r = waitpid(pid_, &status, 0);
  pid_ = -1;
  return r < 0 ? -1 : status;
}

}  // namespace emotion::testing

#include "emotion/client/token_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "emotion/file_read.h"

namespace emotion::client {

std::string DefaultTokenPath() {
  if (const char* xdg = std::getenv("XDG_CONFIG_HOME"); xdg && *xdg) {
    return std::string(xdg) + "/emotion/token";
  }
  if (const char* home = std::getenv("HOME"); home && *home) {
    return std::string(home) + "/.config/emotion/token";
  }
  return "";
}

Result<Login> ReadTokenFile(const std::string& path) {
  Result<std::string> read = ReadFileAtMost(path, kMaxTokenFileBytes);
  if (read.status().code() == ErrorCode::kNotFound) {
    return Status::NotFound("no log-in at " + path + ": run `emotionctl login` first");
  }
  if (read.status().code() == ErrorCode::kInvalidArgument) {
    return Status::InvalidArgument(path + " is larger than 4 KiB or not a file; not a token file");
  }
  if (!read.ok()) return read.status();
  const std::string& text = *read;
  std::size_t at = 0;
  auto line = [&] {
    if (at > text.size()) return std::string();
    std::size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    std::string l = text.substr(at, end - at);
    if (!l.empty() && l.back() == '\r') l.pop_back();
    at = end + 1;
    return l;
  };
  Login login;
  login.server = line();
  login.token = line();
  if (login.server.empty() || login.token.empty()) {
    return Status::InvalidArgument(
        path + ": expected the server address on line 1 and the token on line 2");
  }
  for (char c : login.token) {
    if (c <= ' ' || c > '~') {
      return Status::InvalidArgument(
          path + ": the token on line 2 has a character that is not printable ASCII");
    }
  }
  return login;
}

Status WriteTokenFile(const std::string& path, const Login& login) {
  std::error_code ec;
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  const std::string tmp = path + ".tmp";
  std::filesystem::remove(tmp, ec);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd < 0) return Status::Io("cannot write " + tmp);
  const std::string text = login.server + "\n" + login.token + "\n";
  const bool written = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  const bool closed = ::close(fd) == 0;
  if (!written || !closed) {
    std::filesystem::remove(tmp, ec);
    return Status::Io("cannot write " + tmp);
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    const std::string why = ec.message();
    std::filesystem::remove(tmp, ec);
    return Status::Io("cannot write " + path + ": " + why);
  }
  return Status::Ok();
}

}  // namespace emotion::client

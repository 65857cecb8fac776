#include "token_file.h"

#include <cstdlib>
#include <fstream>

namespace emotion::agent {

std::string DefaultTokenPath() {
  if (const char* xdg = std::getenv("XDG_CONFIG_HOME"); xdg && *xdg) return std::string(xdg) + "/emotion/token";
  if (const char* home = std::getenv("HOME"); home && *home) return std::string(home) + "/.config/emotion/token";
  return "";
}

Result<Login> ReadTokenFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return Status::NotFound("no log-in at " + path + ": run `emotionctl login` as the player first");
  std::string text(4097, '\0');
  f.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<std::size_t>(f.gcount()));
  if (text.size() > 4096) return Status::InvalidArgument(path + " is larger than 4 KiB; not a token file");
  auto line = [&](std::size_t& at) {
    std::size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    std::string l = text.substr(at, end - at);
    if (!l.empty() && l.back() == '\r') l.pop_back();
    at = end + 1;
    return l;
  };
  std::size_t at = 0;
  Login login;
  login.server = line(at);
  login.token = at <= text.size() ? line(at) : "";
  if (login.server.empty() || login.token.empty()) {
    return Status::InvalidArgument(path + ": expected the server address on line 1 and the token on line 2");
  }
  for (char c : login.token) {
    if (c <= ' ' || c > '~') return Status::InvalidArgument(path + ": the token on line 2 has a character that is not printable ASCII");
  }
  return login;
}

}  // namespace emotion::agent

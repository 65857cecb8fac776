// A log-in as `emotionctl login` keeps it for every program of the player's PC (emotionctl, the
// capture agent, the rendering client): a text file with the server address on line 1 and the
// session token on line 2, mode 0600, at $XDG_CONFIG_HOME/emotion/token (default
// ~/.config/emotion/token). `--token-file F` names another file of the same format.
#pragma once

#include <string>

#include "emotion/status.h"

namespace emotion::client {

struct Login {
  std::string server;  // host:port
  std::string token;
};

inline constexpr std::size_t kMaxTokenFileBytes = 4096;

// The default path from the environment; empty when neither XDG_CONFIG_HOME nor HOME is set.
std::string DefaultTokenPath();

// Reads and checks the file: at most 4 KiB, two non-empty lines (a trailing CR is dropped), the
// token printable ASCII without spaces. kNotFound when there is no file (the message says to run
// `emotionctl login`), kInvalidArgument naming the file and the line otherwise.
Result<Login> ReadTokenFile(const std::string& path);

// Writes the file with mode 0600 from the start (the umask cannot widen it), creating its folder,
// then renames it into place, so a reader never sees half a file.
Status WriteTokenFile(const std::string& path, const Login& login);

}  // namespace emotion::client

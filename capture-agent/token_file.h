// The player's log-in, as `emotionctl login` keeps it: a text file with the server address on
// line 1 and the session token on line 2, at $XDG_CONFIG_HOME/emotion/token (default
// ~/.config/emotion/token). `--token-file F` names another file of the same format.
#pragma once

#include <string>

#include "emotion/status.h"

namespace emotion::agent {

struct Login {
  std::string server;  // host:port
  std::string token;
};

// The default path from the environment; empty when neither XDG_CONFIG_HOME nor HOME is set.
std::string DefaultTokenPath();

// Reads and checks the file: at most 4 KiB, two non-empty lines, the token printable ASCII
// without spaces. Errors name the file and what to do ("run emotionctl login").
Result<Login> ReadTokenFile(const std::string& path);

}  // namespace emotion::agent

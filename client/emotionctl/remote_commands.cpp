// Placeholder until the server lands: the remote commands.
#include <ostream>
#include <string>

#include "commands.h"

namespace emotion::ctl {

bool IsRemoteCommand(const std::string&) { return false; }
int RunRemoteCommand(const std::string& group, Args&, std::ostream&, std::ostream& err) {
  return Fail(err, "'" + group + "' needs the session server, which is not built yet");
}

}  // namespace emotion::ctl

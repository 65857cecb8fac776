// Placeholder until the coach lands: `feedback` and `synth`.
#include <ostream>

#include "commands.h"

namespace emotion::ctl {

int RunFeedbackCommand(Args&, std::ostream&, std::ostream& err) {
  return Fail(err, "feedback is not built yet");
}
int RunSynthCommand(Args&, std::ostream&, std::ostream& err) {
  return Fail(err, "synth is not built yet");
}

}  // namespace emotion::ctl

// The today screen's calls to the server (docs/client.md, "Today"): the patient's programme,
// starting a live session of a routine, ending it, and the rating afterwards (how hard it felt on
// Borg's CR10 scale, and pain, 0 to 10). The steps are a small state machine the tests drive with
// their own clock, as for Record expert (remote/recording.h); the calls are behind HomeProgramme.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "emotion/status.h"
#include "model/today.h"
#include "remote/watch_session.h"

namespace emotion::render {

// The logged-in patient's programme on the server of `options` (token file, server, CA as for
// watching).
class HomeProgramme {
 public:
  virtual ~HomeProgramme() = default;
  static Result<std::unique_ptr<HomeProgramme>> Connect(const RemoteOptions& options);
  virtual Result<TodayView> Fetch() = 0;
  // A live session of `routine_id`, which the capture agent on this PC finds and streams to:
  // its id.
  virtual Result<std::int64_t> Start(const std::string& routine_id) = 0;
  virtual Status End(std::int64_t session_id) = 0;
  // kFailedPrecondition while the session is not over yet (its feedback still being stored).
  virtual Status Rate(std::int64_t session_id, int exertion, int pain) = 0;
};

struct TodayStep {
  std::optional<std::int64_t> watch;  // a session just started: watch it
  bool home = false;                  // back on the today screen, the programme read again
  std::string say;  // to speak once: the comparison with the patient's own sessions
};

// One step of the app's loop at time `now`. `session_over`: the view says the routine is finished,
// which counts only while state.watching. Start runs a session; End or the routine's end asks for
// the rating; Save stores it (tried again for up to 30 s while the server is still storing the
// session's feedback) and, like Not now, goes back to the programme, read again, with the
// comparison to say.
TodayStep StepToday(TodayState& state, HomeProgramme& programme, const TodayPress& press,
                    bool session_over, double now);

}  // namespace emotion::render

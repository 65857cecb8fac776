// Where the client's view comes from: takes on disk (OfflineSession) or a live session on the
// server (remote/WatchSession). The app asks for the view of a mode at a time once per frame.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "model/view.h"

namespace emotion::render {

// A spoken prompt, produced when the coach reaches or completes a milestone.
struct Prompt {
  double time_s = 0;
  std::string text;
};

enum class ResetKind { kFull, kHeading };

class ViewSource {
 public:
  virtual ~ViewSource() = default;
  // The view of `mode` at time t of its timeline (sources without a timeline ignore t). New
  // prompts since the previous call are appended to `prompts` when it is given.
  virtual ViewState View(Mode mode, double t, std::vector<Prompt>* prompts) = 0;
  // Length of the mode's timeline, 0 when the source has none (live).
  virtual double Duration(Mode mode) const = 0;
  // A time that shows the mode well, for a screenshot without --at.
  virtual double TypicalTime(Mode mode) const = 0;
  // The mode to open in when the command line names none.
  virtual Mode DefaultMode() const = 0;
  virtual bool CanCalibrate() const { return false; }
  // --history: shows another of the player's sessions; the text says what went wrong, empty
  // when it opened.
  virtual std::string OpenSession(std::int64_t id) {
    (void)id;
    return "no history here";
  }
  // Sends a reset to the capture agent through the server; the text says what happened.
  virtual std::string RequestReset(ResetKind kind, double countdown_s) {
    (void)kind;
    (void)countdown_s;
    return "offline: no agent to reset";
  }
};

}  // namespace emotion::render

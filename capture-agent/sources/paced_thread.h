// The thread of a source that plays readings at their own times (the simulator, a replayed take,
// an .mtb log): `play` runs on it and waits for each reading's time with WaitUntil, `speed`
// times faster than the source's clock, until it returns or Stop() is called.
#pragma once

#include <chrono>
#include <functional>
#include <thread>

#include "emotion/mutex.h"

namespace emotion::agent {

class PacedThread {
 public:
  PacedThread() = default;
  ~PacedThread() { Stop(); }
  PacedThread(const PacedThread&) = delete;
  PacedThread& operator=(const PacedThread&) = delete;

  // Stops a run still going, then starts `play` on the thread, its clock at 0 now.
  void Start(double speed, std::function<void(PacedThread&)> play);
  // On the thread: waits until `t` seconds of the source's clock have passed since the start.
  // False when the thread is being stopped: `play` should return.
  bool WaitUntil(double t);
  // Ends the run and waits for it. Safe to call again, and from no run.
  void Stop();

 private:
  std::thread thread_;
  std::chrono::steady_clock::time_point begin_;
  double speed_ = 1;
  Mutex mu_;
  CondVar cv_;
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace emotion::agent

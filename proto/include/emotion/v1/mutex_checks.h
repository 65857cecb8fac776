// Debian builds Abseil with its mutex deadlock detection on. gRPC's own locks are Abseil mutexes,
// so every lock it takes then updates a lock-order graph: about 3% of the server's processor time
// under load, and more in a client that streams (docs/benchmarks.md, "Server"). Every program
// that streams calls this once, before its first channel or server. Our own locks are std::mutex
// and never had the check.
#pragma once

namespace emotion::v1 {

void DisableMutexDeadlockDetection();

}  // namespace emotion::v1

#include "emotion/v1/mutex_checks.h"

#include <absl/synchronization/mutex.h>

namespace emotion::v1 {

void DisableMutexDeadlockDetection() {
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
}

}  // namespace emotion::v1

// Locks the compiler checks. Mutex, MutexLock and CondVar are std::mutex, std::unique_lock and
// std::condition_variable with Abseil's thread-safety attributes, so that clang's
// -Wthread-safety proves every ABSL_GUARDED_BY member is touched only under its lock (the CI's
// clang builds turn that into errors; docs/development.md, "Locks"). GCC ignores the attributes.
//
//   class Queue {
//     void Push(int v) ABSL_LOCKS_EXCLUDED(mu_) {
//       MutexLock lock(mu_);
//       items_.push_back(v);
//       changed_.NotifyAll();
//     }
//     int Pop() {
//       MutexLock lock(mu_);
//       changed_.Wait(lock, [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return !items_.empty(); });
//       ...
//     }
//     Mutex mu_;
//     CondVar changed_;
//     std::vector<int> items_ ABSL_GUARDED_BY(mu_);
//   };
//
// A wait's predicate runs with the lock held: annotate the lambda as above.
//
// A helper that lets go of its caller's lock for a while takes the MutexLock& and is annotated
// ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu); it names the mutex when it unlocks and locks again
// (lock.Unlock(mu), lock.Lock(mu)), since the analysis cannot see which mutex a MutexLock& holds.
#pragma once

#include <absl/base/thread_annotations.h>

#include <cassert>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <utility>

namespace emotion {

class ABSL_LOCKABLE Mutex {
 public:
  Mutex() = default;
  Mutex(const Mutex&) = delete;
  Mutex& operator=(const Mutex&) = delete;

  void Lock() ABSL_EXCLUSIVE_LOCK_FUNCTION() { mu_.lock(); }
  void Unlock() ABSL_UNLOCK_FUNCTION() { mu_.unlock(); }
  // Tells the analysis the lock is held where it cannot see it (a callback run under it).
  void AssertHeld() const ABSL_ASSERT_EXCLUSIVE_LOCK() {}

 private:
  friend class MutexLock;
  std::mutex mu_;
};

// Holds a Mutex for its scope; Unlock() lets go early and Lock() takes it again.
class ABSL_SCOPED_LOCKABLE MutexLock {
 public:
  explicit MutexLock(Mutex& mu) ABSL_EXCLUSIVE_LOCK_FUNCTION(mu) : lock_(mu.mu_) {}
  ~MutexLock() ABSL_UNLOCK_FUNCTION() {}
  MutexLock(const MutexLock&) = delete;
  MutexLock& operator=(const MutexLock&) = delete;

  void Unlock() ABSL_UNLOCK_FUNCTION() { lock_.unlock(); }
  void Lock() ABSL_EXCLUSIVE_LOCK_FUNCTION() { lock_.lock(); }
  // The same in a helper handed this lock, naming the Mutex it holds (asserted). Unchecked
  // inside: the analysis cannot tie lock_ to `mu`.
  void Unlock([[maybe_unused]] Mutex& mu) ABSL_UNLOCK_FUNCTION(mu) ABSL_NO_THREAD_SAFETY_ANALYSIS {
    assert(lock_.mutex() == &mu.mu_);
    lock_.unlock();
  }
  void Lock([[maybe_unused]] Mutex& mu)
      ABSL_EXCLUSIVE_LOCK_FUNCTION(mu) ABSL_NO_THREAD_SAFETY_ANALYSIS {
    assert(lock_.mutex() == &mu.mu_);
    lock_.lock();
  }

 private:
  friend class CondVar;
  std::unique_lock<std::mutex> lock_;
};

// Waits release the MutexLock's mutex while they sleep and hold it again when they return.
class CondVar {
 public:
  void NotifyOne() { cv_.notify_one(); }
  void NotifyAll() { cv_.notify_all(); }

  template <typename Predicate>
  void Wait(MutexLock& lock, Predicate ready) ABSL_NO_THREAD_SAFETY_ANALYSIS {
    cv_.wait(lock.lock_, std::move(ready));
  }
  // False when the time ran out with `ready` still false.
  template <typename Rep, typename Period, typename Predicate>
  bool WaitFor(MutexLock& lock, std::chrono::duration<Rep, Period> timeout,
               Predicate ready) ABSL_NO_THREAD_SAFETY_ANALYSIS {
    return cv_.wait_for(lock.lock_, timeout, std::move(ready));
  }
  template <typename Clock, typename Duration, typename Predicate>
  bool WaitUntil(MutexLock& lock, std::chrono::time_point<Clock, Duration> deadline,
                 Predicate ready) ABSL_NO_THREAD_SAFETY_ANALYSIS {
    return cv_.wait_until(lock.lock_, deadline, std::move(ready));
  }
  // Without a predicate: may also return spuriously.
  template <typename Rep, typename Period>
  void WaitFor(MutexLock& lock,
               std::chrono::duration<Rep, Period> timeout) ABSL_NO_THREAD_SAFETY_ANALYSIS {
    cv_.wait_for(lock.lock_, timeout);
  }
  template <typename Clock, typename Duration>
  void WaitUntil(MutexLock& lock,
                 std::chrono::time_point<Clock, Duration> deadline) ABSL_NO_THREAD_SAFETY_ANALYSIS {
    cv_.wait_until(lock.lock_, deadline);
  }

 private:
  std::condition_variable cv_;
};

}  // namespace emotion

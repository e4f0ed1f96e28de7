#pragma once
/// @file
/// A persistent helper thread for the real-time path (the second core of the filter step).
///
/// Created once (with the workspace that uses it), it runs one posted job at a time: `post()`
/// hands it a plain function pointer and context (no allocation, no std::function) and returns
/// the job's ticket; `wait()` blocks the caller until that job has finished. Between jobs the
/// thread spins for `spin_us` microseconds (so back-to-back steps see no wake-up latency), then
/// sleeps on a condition variable. Destruction stops and joins it. Not copyable; one poster.
///
/// A posted job can also be **revoked**: `revoke(ticket)` cancels it with one CAS if the worker
/// has not started it (it then never runs), and otherwise reports that the worker has started
/// it. A job may be posted while the worker is still running an earlier, started one (it runs
/// after it); `finished(ticket)` tells whether a started job is done. This is what lets the
/// filter's caller never wait for a worker that was descheduled (moment_matching.hpp).
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>

namespace tandem::filter {

class WorkerThread {
 public:
  /// Starts the thread. @param spin_us busy-wait time after each job before sleeping.
  explicit WorkerThread(int spin_us = 500);
  ~WorkerThread();
  WorkerThread(const WorkerThread&) = delete;
  WorkerThread& operator=(const WorkerThread&) = delete;

  /// Runs fn(ctx) on the worker and returns the job's ticket (1, 2, …). The previous job must
  /// have been waited for, revoked, or found started by `revoke()`; if it is still running, the
  /// new one runs after it.
  std::uint64_t post(void (*fn)(void*), void* ctx);
  /// Returns once the last posted job has finished (spinning; the job is short), or at once if
  /// it was revoked.
  void wait();
  /// If the worker has not started job `ticket` (the last posted), cancels it and returns true:
  /// fn(ctx) will never run. Returns false when the worker has started it (it may still run).
  bool revoke(std::uint64_t ticket);
  /// True once the started job `ticket` (and every earlier one) has finished.
  bool finished(std::uint64_t ticket) const {
    return finished_.load(std::memory_order_acquire) >= ticket;
  }
  /// Spins until finished(ticket).
  void wait_finished(std::uint64_t ticket) const;

 private:
  void run();
  // slot_: 2·t = job t posted and not started, 2·t + 1 = job t started, 0 = none (or revoked).
  std::atomic<std::uint64_t> slot_{0}, finished_{0};
  std::atomic<bool> sleeping_{false}, stop_{false};
  // Written by post() before slot_, read by the worker before it claims the job (atomics: a
  // revoked job's fields may be rewritten while a worker that lost the claim still reads them).
  std::atomic<void (*)(void*)> fn_{nullptr};
  std::atomic<void*> ctx_{nullptr};
  std::uint64_t posted_ = 0;   // poster's side: last ticket
  bool last_revoked_ = false;  // poster's side: was it revoked
  int spin_us_;
  std::mutex m_;
  std::condition_variable cv_;
  std::thread th_;
};

}  // namespace tandem::filter

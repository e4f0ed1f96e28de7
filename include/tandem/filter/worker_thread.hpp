#pragma once
/// @file
/// A persistent helper thread for the real-time path (the second core of the filter step).
///
/// Created once (with the workspace that uses it), it runs one posted job at a time: `post()`
/// hands it a plain function pointer and context (no allocation, no std::function), `wait()`
/// blocks the caller until that job has finished. Between jobs the thread spins for
/// `spin_us` microseconds (so back-to-back steps see no wake-up latency), then sleeps on a
/// condition variable. Destruction stops and joins it. Not copyable; one poster at a time.
#include <atomic>
#include <condition_variable>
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

  /// Runs fn(ctx) on the worker. The previous job must have been waited for.
  void post(void (*fn)(void*), void* ctx);
  /// Returns once the last posted job has finished (spinning; the job is short).
  void wait();

 private:
  void run();
  std::atomic<unsigned> posted_{0}, finished_{0};
  std::atomic<bool> sleeping_{false}, stop_{false};
  void (*fn_)(void*) = nullptr;
  void* ctx_ = nullptr;
  int spin_us_;
  std::mutex m_;
  std::condition_variable cv_;
  std::thread th_;
};

}  // namespace tandem::filter

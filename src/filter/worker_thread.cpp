// The filter's persistent helper thread. Contract: the header.
#include "tandem/filter/worker_thread.hpp"

#include <chrono>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define TANDEM_PAUSE() _mm_pause()
#else
#define TANDEM_PAUSE() std::this_thread::yield()
#endif

namespace tandem::filter {

WorkerThread::WorkerThread(int spin_us) : spin_us_(spin_us < 0 ? 0 : spin_us), th_([this] { run(); }) {}

WorkerThread::~WorkerThread() {
  {
    std::lock_guard<std::mutex> lk(m_);
    stop_.store(true);
  }
  cv_.notify_one();
  th_.join();
}

void WorkerThread::post(void (*fn)(void*), void* ctx) {
  fn_ = fn;
  ctx_ = ctx;
  posted_.fetch_add(1);  // seq_cst: ordered with the read of sleeping_ below
  if (sleeping_.load()) {
    std::lock_guard<std::mutex> lk(m_);
    cv_.notify_one();
  }
}

void WorkerThread::wait() {
  const unsigned target = posted_.load(std::memory_order_relaxed);
  while (finished_.load(std::memory_order_acquire) != target) TANDEM_PAUSE();
}

void WorkerThread::run() {
  unsigned seen = 0;
  using clock = std::chrono::steady_clock;
  for (;;) {
    const auto until = clock::now() + std::chrono::microseconds(spin_us_);
    unsigned now = posted_.load(std::memory_order_acquire);
    int polls = 0;
    while (now == seen && !stop_.load(std::memory_order_relaxed)) {
      TANDEM_PAUSE();
      if (++polls % 64 == 0 && clock::now() > until) {
        std::unique_lock<std::mutex> lk(m_);
        sleeping_.store(true);  // seq_cst: ordered with the re-read of posted_
        cv_.wait(lk, [&] { return posted_.load() != seen || stop_.load(); });
        sleeping_.store(false);
      }
      now = posted_.load(std::memory_order_acquire);
    }
    if (stop_.load()) return;
    seen = now;
    fn_(ctx_);
    finished_.store(seen, std::memory_order_release);
  }
}

}  // namespace tandem::filter

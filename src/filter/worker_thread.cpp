// The filter's persistent helper thread. Contract: the header.
#include "tandem/filter/worker_thread.hpp"

#include "tandem/core/flush_denormals.hpp"

#include <chrono>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define TANDEM_PAUSE() _mm_pause()
#else
#define TANDEM_PAUSE() std::this_thread::yield()
#endif

namespace tandem::filter {

namespace {
bool available(std::uint64_t slot) { return slot != 0 && (slot & 1u) == 0; }
}  // namespace

WorkerThread::WorkerThread(int spin_us) : spin_us_(spin_us < 0 ? 0 : spin_us), th_([this] { run(); }) {}

WorkerThread::~WorkerThread() {
  {
    std::lock_guard<std::mutex> lk(m_);
    stop_.store(true);
  }
  cv_.notify_one();
  th_.join();
}

std::uint64_t WorkerThread::post(void (*fn)(void*), void* ctx) {
  const std::uint64_t t = ++posted_;
  last_revoked_ = false;
  fn_.store(fn, std::memory_order_relaxed);
  ctx_.store(ctx, std::memory_order_relaxed);
  slot_.store(2 * t);  // seq_cst: publishes fn_/ctx_, ordered with the read of sleeping_ below
  if (sleeping_.load()) {
    std::lock_guard<std::mutex> lk(m_);
    cv_.notify_one();
  }
  return t;
}

bool WorkerThread::revoke(std::uint64_t ticket) {
  std::uint64_t expect = 2 * ticket;
  // acq_rel: on failure (the worker claimed it) the acquire orders the worker's reads of
  // fn_/ctx_ before any later post() rewrites them.
  if (slot_.compare_exchange_strong(expect, 0, std::memory_order_acq_rel, std::memory_order_acquire)) {
    if (ticket == posted_) last_revoked_ = true;
    return true;
  }
  return false;
}

void WorkerThread::wait() {
  if (last_revoked_) return;
  wait_finished(posted_);
}

void WorkerThread::wait_finished(std::uint64_t ticket) const {
  while (finished_.load(std::memory_order_acquire) < ticket) TANDEM_PAUSE();
}

void WorkerThread::run() {
  using clock = std::chrono::steady_clock;
  set_flush_denormals();  // its half of the moment matching as the caller's (flush_denormals.hpp)
  for (;;) {
    const auto until = clock::now() + std::chrono::microseconds(spin_us_);
    std::uint64_t s = slot_.load(std::memory_order_acquire);
    int polls = 0;
    while (!available(s) && !stop_.load(std::memory_order_relaxed)) {
      TANDEM_PAUSE();
      if (++polls % 64 == 0 && clock::now() > until) {
        std::unique_lock<std::mutex> lk(m_);
        sleeping_.store(true);  // seq_cst: ordered with the re-read of slot_
        cv_.wait(lk, [&] { return available(slot_.load()) || stop_.load(); });
        sleeping_.store(false);
      }
      s = slot_.load(std::memory_order_acquire);
    }
    if (stop_.load()) return;
    // Read the job before claiming it: once the claim succeeds the poster may post the next
    // job (rewriting fn_/ctx_) as soon as its revoke() fails.
    void (*fn)(void*) = fn_.load(std::memory_order_relaxed);
    void* ctx = ctx_.load(std::memory_order_relaxed);
    if (!slot_.compare_exchange_strong(s, s + 1, std::memory_order_acq_rel, std::memory_order_relaxed))
      continue;  // revoked (or replaced) before the worker got to it
    fn(ctx);
    finished_.store(s / 2, std::memory_order_release);
  }
}

}  // namespace tandem::filter

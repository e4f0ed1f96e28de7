#pragma once
/// @file
/// Bounded lock-free single-producer single-consumer queue: the real-time loop pushes every
/// message it publishes (targets, beliefs, status), the LCM I/O thread pops and sends them, in
/// order. Storage is fixed at construction; push and pop never block and never allocate. A push
/// into a full ring fails (and the caller counts it) rather than wait for the I/O thread.

#include <atomic>
#include <cstddef>
#include <type_traits>
#include <vector>

namespace tandem::runtime {

template <typename T>
class SpscRing {
  static_assert(std::is_trivially_copyable<T>::value, "SpscRing holds trivially copyable values");

 public:
  /// Room for `capacity` values (≥ 1).
  explicit SpscRing(std::size_t capacity) : buf_(capacity + 1) {}
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  /// Producer side. False when full (the value is not queued).
  bool push(const T& v) {
    const std::size_t h = head_.load(std::memory_order_relaxed);
    const std::size_t next = h + 1 == buf_.size() ? 0 : h + 1;
    if (next == tail_.load(std::memory_order_acquire)) return false;
    buf_[h] = v;
    head_.store(next, std::memory_order_release);
    return true;
  }

  /// Consumer side. False when empty (`out` untouched).
  bool pop(T& out) {
    const std::size_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_.load(std::memory_order_acquire)) return false;
    out = buf_[t];
    tail_.store(t + 1 == buf_.size() ? 0 : t + 1, std::memory_order_release);
    return true;
  }

  /// Consumer side: true when nothing is queued (a value being pushed may appear at once after).
  bool empty() const {
    return tail_.load(std::memory_order_relaxed) == head_.load(std::memory_order_acquire);
  }

  std::size_t capacity() const { return buf_.size() - 1; }

 private:
  std::vector<T> buf_;
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
};

}  // namespace tandem::runtime

#pragma once
/// @file
/// Lock-free hand-off of the latest value from one thread to another (a triple buffer).
///
/// The LCM I/O thread `put()`s each accepted human pose; the real-time loop `take()`s the newest
/// one once per cycle. Neither side ever blocks or waits for the other, nothing is allocated
/// after construction, and a value is never read while it is being written: the writer owns one
/// slot, the reader another, and the third ("middle") slot changes hands by one atomic exchange
/// of an index that carries a "fresh" bit. Values the reader did not take in time are dropped:
/// the loop always works on the latest pose, which is what a tracking controller wants.
/// Single producer, single consumer. T must be trivially copyable.

#include <array>
#include <atomic>
#include <cstdint>
#include <type_traits>

namespace tandem::runtime {

template <typename T>
class LatestBox {
  static_assert(std::is_trivially_copyable<T>::value, "LatestBox holds trivially copyable values");

 public:
  LatestBox() = default;
  LatestBox(const LatestBox&) = delete;
  LatestBox& operator=(const LatestBox&) = delete;

  /// Writer side: publishes `value` as the latest. Wait-free.
  void put(const T& value) {
    slots_[back_] = value;
    const std::uint8_t prev = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = prev & kIndex;
    puts_.fetch_add(1, std::memory_order_relaxed);
  }

  /// Reader side: when a value newer than the last one taken exists, copies it to `out` and
  /// returns true; otherwise leaves `out` alone and returns false. Wait-free.
  bool take(T& out) {
    if (!(middle_.load(std::memory_order_acquire) & kFresh)) return false;
    const std::uint8_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = prev & kIndex;
    out = slots_[front_];
    return true;
  }

  /// Number of values put so far (for counting values the reader never saw).
  std::uint64_t puts() const { return puts_.load(std::memory_order_relaxed); }

 private:
  static constexpr std::uint8_t kFresh = 0x4, kIndex = 0x3;
  std::array<T, 3> slots_{};
  std::uint8_t back_ = 0;                 // writer-owned slot
  std::uint8_t front_ = 1;                // reader-owned slot
  std::atomic<std::uint8_t> middle_{2};   // slot in between, with the fresh bit
  std::atomic<std::uint64_t> puts_{0};
};

}  // namespace tandem::runtime

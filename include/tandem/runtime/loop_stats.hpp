#pragma once
/// @file
/// Fixed-capacity timing statistics for the real-time loop: the last `capacity` samples (µs),
/// their p50 / p99 / max on demand. Sized at construction; `add()` and `summarise()` never
/// allocate (the percentile works on a preallocated scratch copy).

#include <algorithm>
#include <cstddef>
#include <vector>

namespace tandem::runtime {

struct TimingSummary {
  double p50 = 0.0, p99 = 0.0, max = 0.0;
  std::size_t count = 0;  ///< samples summarised
};

class LoopStats {
 public:
  explicit LoopStats(std::size_t capacity) : ring_(capacity == 0 ? 1 : capacity), scratch_(ring_.size()) {}

  void add(double us) {
    ring_[next_] = us;
    next_ = (next_ + 1) % ring_.size();
    if (size_ < ring_.size()) ++size_;
  }

  /// Percentiles over the samples held (nearest-rank); `reset` empties the window afterwards.
  TimingSummary summarise(bool reset) {
    TimingSummary s;
    s.count = size_;
    if (size_ > 0) {
      std::copy(ring_.begin(), ring_.begin() + static_cast<std::ptrdiff_t>(size_), scratch_.begin());
      const auto first = scratch_.begin(), last = scratch_.begin() + static_cast<std::ptrdiff_t>(size_);
      s.p50 = rank(first, last, 0.50);
      s.p99 = rank(first, last, 0.99);
      s.max = *std::max_element(first, last);
    }
    if (reset) size_ = next_ = 0;
    return s;
  }

 private:
  template <typename It>
  static double rank(It first, It last, double q) {
    const auto n = static_cast<std::size_t>(last - first);
    std::size_t k = static_cast<std::size_t>(q * static_cast<double>(n) + 0.999999);  // ceil(q n)
    k = std::clamp<std::size_t>(k, 1, n) - 1;
    std::nth_element(first, first + static_cast<std::ptrdiff_t>(k), last);
    return first[static_cast<std::ptrdiff_t>(k)];
  }

  std::vector<double> ring_, scratch_;
  std::size_t next_ = 0, size_ = 0;
};

}  // namespace tandem::runtime

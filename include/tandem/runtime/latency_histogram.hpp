#pragma once
/// @file
/// A whole-run latency histogram for tandemd's pose → target path (docs/daemon.md, "Where the
/// time goes"): fixed 1 µs bins up to a ceiling (beyond it one overflow bin and the exact max),
/// so a run of any length keeps exact-to-1 µs percentiles in constant memory. Sized at
/// construction; `add()` and `quantile()` never allocate. One writer thread; read it after that
/// thread stopped.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace tandem::runtime {

class LatencyHistogram {
 public:
  /// Bins of 1 µs over [0, ceiling_us); samples at or above it go to the overflow bin.
  explicit LatencyHistogram(std::size_t ceiling_us = 20000) : bins_(std::max<std::size_t>(ceiling_us, 1) + 1, 0) {}

  /// One sample [µs]; negative (clock steps) and NaN samples count as 0.
  void add(double us) {
    const double v = us > 0.0 ? us : 0.0;
    const std::size_t last = bins_.size() - 1;
    const auto b = v < static_cast<double>(last) ? static_cast<std::size_t>(v) : last;
    ++bins_[b];
    ++count_;
    max_ = std::max(max_, v);
  }

  std::int64_t count() const { return count_; }
  double max() const { return max_; }

  /// Nearest-rank quantile q ∈ (0, 1] [µs]: the upper edge of the bin holding the ⌈q·n⌉-th
  /// smallest sample (the exact max when it falls in the overflow bin); 0 without samples.
  double quantile(double q) const {
    if (count_ == 0) return 0.0;
    const auto k = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(q * static_cast<double>(count_))));
    std::int64_t seen = 0;
    for (std::size_t b = 0; b + 1 < bins_.size(); ++b) {
      seen += bins_[b];
      if (seen >= k) return std::min(static_cast<double>(b + 1), max_);
    }
    return max_;
  }

 private:
  std::vector<std::int64_t> bins_;
  std::int64_t count_ = 0;
  double max_ = 0.0;
};

}  // namespace tandem::runtime

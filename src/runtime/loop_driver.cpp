#include "tandem/runtime/loop_driver.hpp"

#include <algorithm>
#include <string>

#include "tandem/core/error.hpp"

namespace tandem::runtime {

LoopDriver::LoopDriver(void* loop, IngestFn ingest, EmitFn emit, PublishClockOptions clock, int max_steps)
    : loop_(loop), ingest_(ingest), emit_(emit), period_s_(clock.period_s), clock_(clock), batch_(kMaxPosesPerWake), scratch_(kMaxPosesPerWake), max_steps_(max_steps) {
  if (!(clock.period_s > 0.0) || max_steps < 1 || max_steps > 4)
    throw Error("loop driver: the period must be > 0 and max_steps in [1, 4]");
}

void LoopDriver::start(double t0) {
  clock_.start(t0);
  head_ = n_ = 0;
  has_src_ = has_interval_ = false;
  src_interval_s_ = 0.0;
}

bool LoopDriver::wake(double now, SpscRing<PoseSample>& in, TargetSample& out) {
  ++counters_.wakes;
  clock_.advance(now);
  // Drain everything; keep the newest kMaxPosesPerWake (oldest overwritten first).
  PoseSample p;
  while (in.pop(p)) {
    clock_.on_arrival(p.recv_s);
    if (has_src_) {
      const double d = 1e-6 * static_cast<double>(std::max<std::int64_t>(0, p.utime - last_src_utime_));
      src_interval_s_ = has_interval_ ? src_interval_s_ + (d - src_interval_s_) / 8.0 : d;
      has_interval_ = true;
    }
    last_src_utime_ = p.utime;
    has_src_ = true;
    if (n_ == kMaxPosesPerWake) {
      head_ = (head_ + 1) % kMaxPosesPerWake;
      --n_;
      ++counters_.flooded;
    }
    batch_[static_cast<std::size_t>((head_ + n_) % kMaxPosesPerWake)] = p;
    ++n_;
  }
  if (!clock_.publish_now(now)) return false;
  answered_ = nullptr;
  // The newest waiting poses are stepped for this target; the older ones are superseded.
  if (n_ > 0) {
    // A tracker no faster than the loop (smoothed source interval ≥ 0.75 period) has at most
    // one pose per period but for scheduling jitter: then every waiting pose is stepped (up to
    // kMaxStepsWhenSlow), so the filter sees the whole stream; a faster tracker's older poses
    // are superseded by design (max_steps, default 1). Before the first interval is known the
    // tracker counts as slow: a burst of the first poses is stepped, not thinned.
    const bool slow = !has_interval_ || src_interval_s_ >= 0.75 * period_s_;
    const int cap = slow ? std::max(max_steps_, kMaxStepsWhenSlow) : max_steps_;
    const int k = std::min(n_, cap), skip = n_ - k;
    counters_.superseded += skip;
    for (int i = 0; i < k; ++i)
      scratch_[static_cast<std::size_t>(i)] = batch_[static_cast<std::size_t>((head_ + skip + i) % kMaxPosesPerWake)];
    ingest_(loop_, now, scratch_.data(), k);
    answered_ = &scratch_[static_cast<std::size_t>(k - 1)];
    head_ = n_ = 0;
  }
  emit_(loop_, now, out);
  out.seq = seq_++;
  clock_.on_published();
  ++counters_.published;
  return true;
}

}  // namespace tandem::runtime

#pragma once
// Where a recognizer's later window starts (RecognizerOptions::later_offset), shared by its
// training (task_recognizer_training.cpp) and the online observe() (task_recognizer.cpp), so
// that both cut the streams at the same point.
#include <Eigen/Core>
#include <algorithm>

#include "tandem/recognise/features.hpp"

namespace tandem::recognise::detail {

// Where the later window starts: at the point of the path where the first window has counted
// `offset` (the first window is complete by then at the latest, as offset ≤ L_w), interpolated
// on the segment from the first window's last counted sample `from` (its path then `before`) to
// the sample y just added, so that it starts at the same point of the path whatever the
// sampling. Returns false while the offset is not reached; else `from` becomes that point and
// `lambda` its place on the segment, in [0, 1].
inline bool later_start(const FeatureTracker& first, double offset, double before, Eigen::Ref<Eigen::VectorXd> from,
                        const Eigen::Ref<const Eigen::VectorXd>& y, double& lambda) {
  if (!(first.complete() || first.travelled() >= offset)) return false;
  const double seg = first.travelled() - before;
  lambda = seg > 0.0 ? std::clamp((offset - before) / seg, 0.0, 1.0) : 1.0;
  from += lambda * (y - from);
  return true;
}

}  // namespace tandem::recognise::detail

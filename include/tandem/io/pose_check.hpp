#pragma once
/// @file
/// Acceptance test of one incoming human pose (tandem::human_pose_t, lcmtypes/human_pose_t.lcm)
/// before the filter sees it. A rejected pose changes nothing; the caller counts the reason
/// (daemon_status_t has one counter per PoseCheck value).
///
/// Checks, in this order (the first failure is returned):
///  1. every double is finite (position, orientation, covariance);
///  2. the covariance is symmetric, |C_ij − C_ji| ≤ symmetry_tol · max(1e-300, max|C|);
///  3. it is positive semi-definite, λ_min ≥ −psd_tol · max(1e-300, max|λ|) (eigenvalues of
///     the symmetrised matrix, Eigen's closed-form 3×3 solver);
///  4. the orientation quaternion has norm 1 within quaternion_tol;
///  5. when check_time: not dated in the future, utime − now ≤ max_future_us;
///  6. when check_time: not stale, now − utime ≤ max_age_us;
///  7. in order with the previous accepted pose of the same source: seq strictly larger and
///     utime not smaller.
/// Allocation-free and noexcept (test/validate/test_no_alloc_validate.cpp).

#include <array>
#include <cstdint>
#include <string>
#include <tandem/human_pose_t.hpp>

namespace tandem::io {

/// Why a pose was refused (or ok).
enum class PoseCheck {
  ok = 0,
  non_finite,       ///< NaN or ±Inf in position, orientation or covariance
  not_symmetric,    ///< covariance not symmetric within symmetry_tol
  not_psd,          ///< covariance has a clearly negative eigenvalue
  bad_quaternion,   ///< | |q| − 1 | > quaternion_tol
  future,           ///< dated more than max_future_us after now
  stale,            ///< older than max_age_us
  out_of_order,     ///< seq not above, or utime below, the last accepted pose of its source
};

/// Short name of a PoseCheck ("ok", "non_finite", ...), for logs and status text.
const char* to_string(PoseCheck c) noexcept;

/// Tolerances and ages; validated once with validate().
struct PoseCheckConfig {
  bool check_time = true;          ///< apply the future/stale tests (needs synchronised clocks)
  std::int64_t max_age_us = 100000;  ///< 100 ms: 25 loop periods at 250 Hz
  std::int64_t max_future_us = 5000;  ///< 5 ms of clock skew tolerated
  double symmetry_tol = 1e-9;      ///< relative to the largest |entry|
  double psd_tol = 1e-9;           ///< relative to the largest |eigenvalue|
  double quaternion_tol = 1e-3;    ///< on the norm
  std::string validate() const;  ///< "" when valid, else the reason
};

/// The last accepted pose of one source (for the order test).
struct SourceOrder {
  bool seen = false;
  std::int64_t seq = 0;
  std::int64_t utime = 0;
};

/// The order state of up to `kSources` sources, in a fixed table (no allocation). A source
/// beyond the table's capacity is reported by `find()` as nullptr.
class SourceTable {
 public:
  static constexpr int kSources = 16;
  /// The entry of `source_id`, created on first use; nullptr when the table is full.
  SourceOrder* find(std::int32_t source_id) noexcept;
  void clear() noexcept { used_ = 0; }
  int size() const noexcept { return used_; }

 private:
  std::array<std::int32_t, kSources> ids_{};
  std::array<SourceOrder, kSources> order_{};
  int used_ = 0;
};

/// Checks `msg` as in the file comment with the receiver's clock `now_us` (µs since the Unix
/// epoch) and `last`, the last accepted pose of msg's source (nullptr or !seen: no order test).
/// Does not update `last`; call accept() for that once the pose is taken.
PoseCheck validate_pose(const tandem::human_pose_t& msg, const PoseCheckConfig& config, std::int64_t now_us,
                        const SourceOrder* last) noexcept;

/// Records msg as the last accepted pose of its source.
inline void accept(const tandem::human_pose_t& msg, SourceOrder& last) noexcept {
  last.seen = true;
  last.seq = msg.seq;
  last.utime = msg.utime;
}

}  // namespace tandem::io

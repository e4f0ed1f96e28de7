#include "tandem/io/pose_check.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>

namespace tandem::io {
namespace {

// a + b without signed overflow (saturating).
std::int64_t sat_add(std::int64_t a, std::int64_t b) noexcept {
  std::int64_t r = 0;
  if (__builtin_add_overflow(a, b, &r))
    return b > 0 ? std::numeric_limits<std::int64_t>::max() : std::numeric_limits<std::int64_t>::min();
  return r;
}

}  // namespace

const char* to_string(PoseCheck c) noexcept {
  switch (c) {
    case PoseCheck::ok: return "ok";
    case PoseCheck::non_finite: return "non_finite";
    case PoseCheck::not_symmetric: return "not_symmetric";
    case PoseCheck::not_psd: return "not_psd";
    case PoseCheck::bad_quaternion: return "bad_quaternion";
    case PoseCheck::future: return "future";
    case PoseCheck::stale: return "stale";
    case PoseCheck::out_of_order: return "out_of_order";
  }
  return "unknown";
}

std::string PoseCheckConfig::validate() const {
  constexpr std::int64_t kMax = 1000000000000LL;  // 10^12 µs ≈ 11.6 days
  if (!(max_age_us > 0 && max_age_us <= kMax)) return "pose check: max_age_us must be in (0, 1e12]";
  if (!(max_future_us >= 0 && max_future_us <= kMax)) return "pose check: max_future_us must be in [0, 1e12]";
  if (!(std::isfinite(symmetry_tol) && symmetry_tol >= 0)) return "pose check: symmetry_tol must be finite and >= 0";
  if (!(std::isfinite(psd_tol) && psd_tol >= 0)) return "pose check: psd_tol must be finite and >= 0";
  if (!(std::isfinite(quaternion_tol) && quaternion_tol > 0 && quaternion_tol < 1))
    return "pose check: quaternion_tol must be in (0, 1)";
  return "";
}

SourceOrder* SourceTable::find(std::int32_t source_id) noexcept {
  for (int i = 0; i < used_; ++i)
    if (ids_[static_cast<std::size_t>(i)] == source_id) return &order_[static_cast<std::size_t>(i)];
  if (used_ == kSources) return nullptr;
  const std::size_t k = static_cast<std::size_t>(used_++);
  ids_[k] = source_id;
  order_[k] = SourceOrder{};
  return &order_[k];
}

PoseCheck validate_pose(const tandem::human_pose_t& msg, const PoseCheckConfig& cfg, std::int64_t now_us,
                        const SourceOrder* last) noexcept {
  using Eigen::Map;
  using Eigen::Matrix3d;
  const Map<const Eigen::Vector3d> p(msg.position);
  const Map<const Eigen::Vector4d> q(msg.orientation);
  // position_cov is row-major in the message; symmetry is what is checked, so the storage
  // order does not matter for the eigenvalues of the symmetrised matrix.
  const Map<const Matrix3d> c(&msg.position_cov[0][0]);
  if (!p.allFinite() || !q.allFinite() || !c.allFinite()) return PoseCheck::non_finite;

  const double scale = std::max(1e-300, c.cwiseAbs().maxCoeff());
  if ((c - c.transpose()).cwiseAbs().maxCoeff() > cfg.symmetry_tol * scale) return PoseCheck::not_symmetric;
  const Matrix3d s = 0.5 * (c + c.transpose());
  Eigen::SelfAdjointEigenSolver<Matrix3d> eig;
  eig.computeDirect(s, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d& lam = eig.eigenvalues();  // ascending
  if (!lam.allFinite() || lam(0) < -cfg.psd_tol * std::max(1e-300, lam.cwiseAbs().maxCoeff())) return PoseCheck::not_psd;

  if (std::fabs(q.norm() - 1.0) > cfg.quaternion_tol) return PoseCheck::bad_quaternion;

  if (cfg.check_time) {
    if (msg.utime > sat_add(now_us, cfg.max_future_us)) return PoseCheck::future;
    if (msg.utime < sat_add(now_us, -cfg.max_age_us)) return PoseCheck::stale;
  }
  if (last != nullptr && last->seen && (msg.seq <= last->seq || msg.utime < last->utime)) return PoseCheck::out_of_order;
  return PoseCheck::ok;
}

}  // namespace tandem::io

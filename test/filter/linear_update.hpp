#pragma once
// The measurement update of an exactly linear h(ξ) = Hξ + b through the filter's own update code
// (src/filter/update_core.hpp), so the tests can check it against the conditioning formula.
#include <Eigen/Core>
#include <limits>

#include "../../src/filter/update_core.hpp"
#include "tandem/filter/gp_adf.hpp"

namespace tandem::test {

struct Linear {
  Eigen::MatrixXd H;   // F×D
  Eigen::VectorXd b;   // F
  Eigen::VectorXd rh;  // F, the noise variance of h
};

// update_core with h = Hξ + b and noise diag(rh): m_h = Hm + b, S_h = HPHᵀ + diag(rh), C_xh = PHᵀ,
// from the prediction N(m, P), with the update's gate, soften and phase-slip arguments.
inline filter::StepResult linear_update(filter::GpAdfWorkspace& ws, const Linear& L, const Eigen::VectorXd& m,
                                        const Eigen::MatrixXd& P, const Eigen::VectorXd& pi, const Eigen::MatrixXd& Spi,
                                        const filter::ProgressiveUpdate& opt, Eigen::VectorXd& mo, Eigen::MatrixXd& Po,
                                        double gate = std::numeric_limits<double>::infinity(),
                                        double soften = std::numeric_limits<double>::infinity(),
                                        const filter::PhaseSlip& slip = filter::PhaseSlip{}) {
  ws.mp = m;
  ws.Pp = P;
  auto mm = [&ws, &L](const auto& mu, const auto& S) {
    ws.mh = L.H * mu + L.b;
    ws.Sh = L.H * S * L.H.transpose();
    ws.Sh.diagonal() += L.rh;
    ws.Cxh = S * L.H.transpose();
    return filter::MomentStatus{};
  };
  auto noise = [&L](int i) { return L.rh(i); };
  const int F = static_cast<int>(L.H.rows()), D = static_cast<int>(L.H.cols());
  return filter::detail::update_core(ws, F, D, mm, noise, pi, Spi, opt, mo, Po, gate, soften, slip);
}

}  // namespace tandem::test

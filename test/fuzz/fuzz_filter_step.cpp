// libFuzzer target: filter::step on a small fixed GP-ADF model (D = 2, F = 1, N = 5), fed
// arbitrary beliefs, observations and observation covariances, finite and non-finite.
// Input: byte 0 picks the encoding of the doubles (bit 0: raw 8-byte doubles, else one byte
// per value, with NaN/Inf/huge specials; fuzz_util.hpp); the first 6 values are the belief
// (m, then P row-major), then every 2 values are one step's (π, Σ_π), at most 32 steps.
// Properties: step never throws (right dimensions); on ok the belief is finite; on any other
// status the belief is bit-for-bit what it was before the call; the log-likelihood of an ok
// step is never NaN.
#include <cstring>
#include <memory>

#include "fuzz_util.hpp"
#include "tandem/filter/gp_adf.hpp"

namespace {

using tandem::filter::GpAdfModel;

const GpAdfModel& model() {
  static const GpAdfModel m = [] {
    Eigen::MatrixXd X(5, 2);
    X << -1.0, 0.5, -0.5, -0.2, 0.0, 0.0, 0.6, 0.3, 1.1, -0.8;
    Eigen::MatrixXd Yf(5, 2);  // increments: a slow drift towards the origin
    Yf = -0.1 * X;
    Eigen::MatrixXd Yh(5, 1);
    Yh << 0.2, -0.4, 0.1, 0.7, 0.3;
    tandem::gp::GpHyper hf{Eigen::MatrixXd::Constant(2, 2, std::log(0.8)), Eigen::VectorXd::Constant(2, std::log(0.3)),
                           Eigen::VectorXd::Constant(2, std::log(0.02))};
    tandem::gp::GpHyper hh{Eigen::MatrixXd::Constant(1, 2, std::log(0.6)), Eigen::VectorXd::Constant(1, std::log(0.5)),
                           Eigen::VectorXd::Constant(1, std::log(0.05))};
    auto f = std::make_shared<const tandem::gp::GpModel>(X, Yf, hf, Eigen::VectorXd::Zero(2));
    auto h = std::make_shared<const tandem::gp::GpModel>(X, Yh, hh, Eigen::VectorXd::Zero(1));
    return GpAdfModel(f, h);
  }();
  return m;
}

bool same_bits(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(a.size())) == 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static tandem::filter::GpAdfWorkspace ws(model());
  tandem::fuzz::Doubles in(data + 1, size - 1, (data[0] & 1) != 0);
  Eigen::VectorXd m(2);
  Eigen::MatrixXd P(2, 2);
  m << in.next(), in.next();
  P << in.next(), in.next(), in.next(), in.next();
  Eigen::VectorXd pi(1);
  Eigen::MatrixXd S(1, 1);
  for (int k = 0; k < 32 && !in.empty(); ++k) {
    pi(0) = in.next();
    S(0, 0) = in.next();
    const Eigen::VectorXd m0 = m;
    const Eigen::MatrixXd P0 = P;
    const tandem::filter::StepResult r = tandem::filter::step(model(), ws, m, P, pi, S);
    if (r.ok()) {
      TANDEM_FUZZ_CHECK(m.allFinite());
      TANDEM_FUZZ_CHECK(P.allFinite());
      // log N(π | m_h, S) may overflow to −∞ for an absurd innovation; never NaN, never +∞.
      TANDEM_FUZZ_CHECK(!std::isnan(r.log_likelihood) && r.log_likelihood < std::numeric_limits<double>::infinity());
    } else {
      TANDEM_FUZZ_CHECK(same_bits(m, m0));
      TANDEM_FUZZ_CHECK(same_bits(P, P0));
    }
  }
  return 0;
}

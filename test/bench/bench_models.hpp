#pragma once
// Seeded random GP-ADF models for the filter benchmarks: (D, F, N) = state dim, observation dim,
// training points per GP. Per-output length-scales (the general path, as trained models have),
// delta-target dynamics, inputs and belief of unit scale so that Q has no underflowing bulk.
#include <Eigen/Dense>
#include <cmath>
#include <memory>
#include <random>

#include "tandem/filter/gp_adf.hpp"
#include "tandem/gp/gp_model.hpp"

namespace tandem::bench {

inline Eigen::MatrixXd randn(Eigen::Index r, Eigen::Index c, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::MatrixXd m(r, c);
  for (Eigen::Index j = 0; j < c; ++j)
    for (Eigen::Index i = 0; i < r; ++i) m(i, j) = n(rng);
  return m;
}

inline Eigen::MatrixXd random_cov(int D, double scale, std::mt19937_64& rng) {
  const Eigen::MatrixXd A = randn(D, D, rng);
  Eigen::MatrixXd S = scale * scale * (A * A.transpose() / D + 0.2 * Eigen::MatrixXd::Identity(D, D));
  return 0.5 * (S + S.transpose());
}

/// GP with N inputs ~ N(0, I_D), E outputs y = amp·sin(X W) + noise, per-output length-scales
/// ℓ_{a,d} = √D·(0.8 + 0.1a + 0.03d) (with `shared`, output 0's for all: one geometry, as
/// TrainOptions::shared_length_scales trains), α_a = 0.5 + 0.1a, σ_n = 0.05. The last
/// `static_tail` outputs have zero targets (β = 0): static in the filter, as a trained model's
/// phase advance, rate and style outputs are.
inline gp::GpModel random_gp(int N, int D, int E, double amp, std::mt19937_64& rng, bool shared = false,
                             int static_tail = 0) {
  Eigen::MatrixXd X = randn(N, D, rng);
  const Eigen::MatrixXd W = randn(D, E, rng) / std::sqrt(static_cast<double>(D));
  Eigen::MatrixXd Y = (amp * (X * W).array().sin() + 0.02 * randn(N, E, rng).array()).matrix();
  if (static_tail > 0) Y.rightCols(static_tail).setZero();
  gp::GpHyper h;
  h.log_ell.resize(E, D);
  h.log_sf.resize(E);
  h.log_sn.resize(E);
  for (int a = 0; a < E; ++a) {
    const double own = shared ? 0.0 : 0.1 * a;
    for (int d = 0; d < D; ++d) h.log_ell(a, d) = std::log(std::sqrt(double(D)) * (0.8 + own + 0.03 * d));
    h.log_sf(a) = std::log(0.5 + 0.1 * a);
    h.log_sn(a) = std::log(0.05);
  }
  return gp::GpModel(std::move(X), std::move(Y), std::move(h), Eigen::VectorXd::Zero(E));
}

struct FilterCase {
  std::shared_ptr<const gp::GpModel> f, h;
  std::shared_ptr<const filter::GpAdfModel> model;
  Eigen::VectorXd m0;
  Eigen::MatrixXd P0, pis, Spi;  // pis: F×16 observations
};

/// A (D, F, N) filter case; `shared` and `static_tail` as random_gp (static_tail outputs of f).
inline FilterCase make_case(int D, int F, int N, std::uint64_t seed = 1, bool shared = false, int static_tail = 0) {
  std::mt19937_64 rng(seed);
  FilterCase c;
  c.f = std::make_shared<const gp::GpModel>(random_gp(N, D, D, 0.2, rng, shared, static_tail));
  c.h = std::make_shared<const gp::GpModel>(random_gp(N, D, F, 1.0, rng, shared));
  c.model = std::make_shared<const filter::GpAdfModel>(c.f, c.h, filter::Targets::delta);
  c.m0 = 0.3 * randn(D, 1, rng);
  c.P0 = random_cov(D, 0.3, rng);
  c.pis = 0.5 * randn(F, 16, rng);
  c.Spi = random_cov(F, 0.1, rng);
  return c;
}

}  // namespace tandem::bench

#pragma once
/// @file
/// A bank of tandem filters over speed hypotheses (an option of `tandem evaluate`,
/// docs/evaluation.md "Speed bank"): a static multiple-model estimator (Magill 1965; Bar-Shalom,
/// Li & Kirubarajan 2001, §11.6.2) over K copies of one task's filter that differ only in the
/// initial phase rate. A Gaussian filter has one mode; a person at 2 × the demonstrations' speed
/// is far in the tail of the demonstrations' narrow rate prior, and a prior wide enough to hold
/// 0.5–2 × costs accuracy at 1 × (docs/model.md "Rate invariance and calibration"). The bank keeps
/// each member's prior narrow and lets the observations choose:
///  - member k: the task with m_0's rate × c_k and the rate's row and column of P_0 × c_k (the
///    demonstrations' relative spread and correlations, at speed c_k), run by its own
///    FilterPredictor (same period, same observations);
///  - weight w_k ∝ π_k · exp(Σ_updates log N(π | m_h, S)) (its filter's log evidence);
///  - command: the mixture's mean Σ w_k μ_k and sd from Σ w_k (σ_k² + μ_k²) − mean² per joint.
/// Costs K filters. observe() and command() allocate nothing after construction.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "tandem/eval/filter_predictor.hpp"

namespace tandem::eval {

class FilterBankPredictor : public OnlinePredictor {
 public:
  /// @param rate_index  state index of the phase rate ρ.
  /// @param speeds      c_k > 0 (K ≥ 1), multiples of the task's initial rate.
  /// @param prior       π_k > 0, one per speed (normalised here).
  /// @throws tandem::Error on bad arguments (as FilterPredictor's, and the above).
  FilterBankPredictor(const model::TaskModel& task, double period, int joints, int rate_index,
                      const std::vector<double>& speeds, const std::vector<double>& prior, double unit_s = 1.0);
  std::string name() const override { return label_; }
  void set_name(std::string name) { label_ = std::move(name); }
  void reset(double duration) override;
  bool observe(double t, const Eigen::Ref<const Eigen::VectorXd>& human,
               const Eigen::Ref<const Eigen::VectorXd>& sensor_var) override;
  void command(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) override;

  int members() const { return static_cast<int>(members_.size()); }
  /// Every member's FilterPredictor::set_gate_settings.
  void set_gate_settings(double false_alarm, double phase_slip) {
    for (auto& m : members_) m->set_gate_settings(false_alarm, phase_slip);
  }
  const FilterPredictor& member(int k) const { return *members_[static_cast<size_t>(k)]; }
  /// The members' current weights (normalised), as the last command used them.
  const Eigen::VectorXd& weights() const { return w_; }

 private:
  void update_weights();
  std::vector<std::unique_ptr<FilterPredictor>> members_;
  Eigen::VectorXd log_prior_, w_, mu_, sd_, m2_;
  std::string label_ = "tandem GP-ADF, speed bank (option)";
};

}  // namespace tandem::eval

#pragma once
/// @file
/// The last gate before the robot: every joint target is checked against the URDF's joint
/// limits, velocity and acceleration limits at the loop period, a Cartesian workspace box
/// (forward kinematics of each arm's tool point) and finiteness, and is clamped or replaced by
/// the last valid target when it fails (docs/validation.md).
///
/// Design (STYLE.md §2): `Validator` is immutable, built once from a URDF and a
/// `ValidatorConfig` (one KDL chain per arm, urdf_chain.hpp); `ValidatorWorkspace`, built from
/// it, owns the KDL solvers, joint arrays and frames, the output and the counters.
/// `validate()` allocates nothing on the heap (test/validate/test_no_alloc_validate.cpp) and
/// never throws except on wrong dimensions.
///
/// The safety property, for every input whatsoever (NaN, ±Inf, 1e300, any history):
///  - `ws.output` is finite and inside the effective position limits [lower, upper];
///  - when the history holds a finite last target q₁, |output − clamp(q₁)| ≤ v_max·T per joint
///    (a held target has velocity 0), clamp(q₁) being q₁ clamped into [lower, upper];
///  - the TCP of each arm is inside its box whenever the output is not a held target (a held
///    target is the last valid one, which passed the box, or the rest configuration, checked
///    at construction).
/// The acceleration limit is met by the clamp policy whenever it is compatible with the
/// position and velocity limits of that step. The velocity limit includes the braking distance
/// (a step towards a limit must leave room to stop before it within a_max), so from a history
/// of the validator's own outputs it always is; when it is not (a history from elsewhere, too
/// fast close to a limit), position and velocity win and the joint is counted in
/// `ValidationResult::acceleration_unmet`. A held target stops the joints at once (velocity 0)
/// and is not acceleration-limited.
///
/// Joint order: the arms in `ValidatorConfig::arms` order, each in chain order (base → tip);
/// for the YuMi defaults the 14 joints yumi_joint_{1,2,7,3,4,5,6}_r then the same _l.

#include <Eigen/Core>
#include <cstdint>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/frames.hpp>
#include <kdl/jntarray.hpp>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "tandem/validate/urdf_chain.hpp"

namespace tandem::validate {

/// What to do with a target that breaks a limit (a non-finite target is always held).
enum class Policy {
  clamp,  ///< clamp each joint to the acceleration, velocity and position limits (in that
          ///< order, so the result meets all three when they are compatible); a workspace
          ///< violation of the clamped target falls back to hold
  hold,   ///< publish the last valid target again (the rest configuration without history)
};

/// Per-joint bits of ValidatorWorkspace::flags. Bits 0–3 are joint_target_t::limit_flags.
enum LimitFlag : std::uint8_t {
  flag_position = 1,      ///< raw target outside [lower, upper]
  flag_velocity = 2,      ///< |raw − q₁| > v_max·T
  flag_acceleration = 4,  ///< |raw − 2q₁ + q₂| > a_max·T²
  flag_workspace = 8,     ///< this joint's arm had its TCP outside the box
  flag_nonfinite = 16,    ///< raw target NaN or ±Inf
};

/// A per-joint override of the effective limits; NaN keeps the value derived from the URDF and
/// the global settings. lower/upper/velocity may only tighten the URDF's own limits.
struct JointOverride {
  std::string joint;  ///< URDF joint name
  double lower = std::numeric_limits<double>::quiet_NaN();         ///< rad
  double upper = std::numeric_limits<double>::quiet_NaN();         ///< rad
  double velocity = std::numeric_limits<double>::quiet_NaN();      ///< rad/s
  double acceleration = std::numeric_limits<double>::quiet_NaN();  ///< rad/s²
};

/// One arm: a chain of the URDF and the box its tool point must stay in.
struct ArmConfig {
  ChainSpec chain;
  /// Tool centre point in the tip link's frame [m]; (0, 0, 0) checks the tip frame's origin.
  Eigen::Vector3d tcp_offset = Eigen::Vector3d::Zero();
  bool check_workspace = true;
  /// Axis-aligned box in the chain's base frame [m] (±Inf allowed for an open side).
  Eigen::Vector3d box_lower = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  Eigen::Vector3d box_upper = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
};

/// Everything a Validator is built from besides the URDF. Checked once by validate().
struct ValidatorConfig {
  /// The arms; default: the YuMi's right then left arm, yumi_body → yumi_link_7_{r,l}, with
  /// the default box of docs/validation.md.
  std::vector<ArmConfig> arms = yumi_arms();
  double period = 0.004;          ///< loop period T [s] (250 Hz, the EGM cycle)
  double position_margin = 0.0;   ///< [rad] shrinks every [lower, upper] by this on both sides
  double velocity_scale = 1.0;    ///< in (0, 1]: v_max = scale · URDF velocity
  double acceleration_limit = 40.0;  ///< a_max [rad/s²] for every joint; +Inf disables
  std::vector<JointOverride> overrides;
  /// Target held when there is no valid history (dim dof() or empty = the middle of the
  /// effective limits); must be inside the limits and, by FK, inside every box.
  std::vector<double> rest;

  /// The YuMi's two arms with tandem's default boxes (docs/validation.md).
  static std::vector<ArmConfig> yumi_arms();
  /// "" when usable, else the reason. Checks what can be checked without the URDF (the
  /// Validator constructor checks the rest).
  std::string validate() const;
};

/// Immutable limits and chains of the robot (see file comment).
class Validator {
 public:
  /// @param chains  one chain per arm, in the order of config.arms (urdf_chain.hpp).
  /// @throws tandem::Error if the config is invalid (validate()), a chain does not match its
  ///         arm, an override names an unknown joint, widens a URDF limit or leaves
  ///         lower ≥ upper, or the rest configuration is outside the limits or a box.
  Validator(std::vector<UrdfChain> chains, ValidatorConfig config);
  /// Parses the URDF file with urdfdom and reads config.arms' chains from it.
  static Validator from_urdf_file(const std::string& path, ValidatorConfig config = {});
  /// The same from URDF text.
  static Validator from_urdf(const std::string& xml, ValidatorConfig config = {});

  int dof() const { return static_cast<int>(names_.size()); }  ///< n, all arms
  int num_arms() const { return static_cast<int>(chains_.size()); }
  const UrdfChain& arm(int a) const { return chains_[static_cast<std::size_t>(a)]; }
  int arm_offset(int a) const { return offsets_[static_cast<std::size_t>(a)]; }  ///< first joint index
  const ValidatorConfig& config() const { return config_; }
  double period() const { return config_.period; }

  const std::vector<std::string>& joint_names() const { return names_; }
  const std::vector<JointLimits>& urdf_limits() const { return urdf_; }  ///< as the URDF states
  /// Effective limits (dim n): URDF limits tightened by the margin, scale and overrides.
  const Eigen::VectorXd& lower() const { return lower_; }
  const Eigen::VectorXd& upper() const { return upper_; }
  const Eigen::VectorXd& max_velocity() const { return vmax_; }
  const Eigen::VectorXd& max_acceleration() const { return amax_; }
  const Eigen::VectorXd& rest() const { return rest_; }

  /// Index of a joint by URDF name, −1 if it is not in any chain.
  int joint_index(const std::string& name) const;
  /// Maps a model's degree-of-freedom names onto the validated joints (a model may drive a
  /// subset, in any order). Returns index[i] = joint_index(names[i]).
  /// @throws tandem::Error naming the offending DoF and listing the joints when a name is not
  ///         a joint of the chains, appears twice, or names is empty.
  std::vector<int> check_joint_names(const std::vector<std::string>& names) const;

 private:
  ValidatorConfig config_;
  std::vector<UrdfChain> chains_;
  std::vector<int> offsets_;
  std::vector<std::string> names_;
  std::vector<JointLimits> urdf_;
  Eigen::VectorXd lower_, upper_, vmax_, amax_, rest_;
};

/// Event counts since the workspace was built (or reset_counters()). Each counts targets
/// (calls), not joints: a target with three joints over their position limit adds 1 to
/// `position`.
struct ValidatorCounters {
  std::int64_t targets = 0;  ///< validate() calls
  std::int64_t passed = 0;   ///< published unchanged
  std::int64_t clamped = 0;  ///< published clamped
  std::int64_t held = 0;     ///< replaced by the hold target
  std::int64_t position = 0, velocity = 0, acceleration = 0, workspace = 0, nonfinite = 0;
  std::int64_t acceleration_unmet = 0;  ///< clamped outputs still over an acceleration limit

  /// Adds another workspace's counts (e.g. one per task of the task-switching loop).
  ValidatorCounters& operator+=(const ValidatorCounters& o) {
    targets += o.targets;
    passed += o.passed;
    clamped += o.clamped;
    held += o.held;
    position += o.position;
    velocity += o.velocity;
    acceleration += o.acceleration;
    workspace += o.workspace;
    nonfinite += o.nonfinite;
    acceleration_unmet += o.acceleration_unmet;
    return *this;
  }
};

/// The last two published targets, which the velocity and acceleration checks refer to.
/// The caller owns it and pushes each published output (ws.output) after validate().
class TargetHistory {
 public:
  explicit TargetHistory(int dof);
  int dof() const { return static_cast<int>(q1_.size()); }
  int size() const { return size_; }  ///< 0, 1 or 2 valid entries
  const Eigen::VectorXd& last() const { return q1_; }         ///< q₁ (valid if size ≥ 1)
  const Eigen::VectorXd& before_last() const { return q2_; }  ///< q₂ (valid if size = 2)
  /// Appends a published target (allocation-free). @throws tandem::Error on a wrong size.
  void push(const Eigen::Ref<const Eigen::VectorXd>& q);
  /// The robot at rest at q: q₁ = q₂ = q. @throws tandem::Error on a wrong size.
  void reset_at_rest(const Eigen::Ref<const Eigen::VectorXd>& q);
  void clear() { size_ = 0; }

 private:
  Eigen::VectorXd q1_, q2_;
  int size_ = 0;
};

/// Outcome of one validate() call. Joint counts refer to the raw target.
enum class Action { passed, clamped, held };
struct ValidationResult {
  Action action = Action::passed;
  int position = 0;      ///< joints outside [lower, upper]
  int velocity = 0;      ///< joints over v_max (needs history size ≥ 1)
  int acceleration = 0;  ///< joints over a_max (needs history size 2)
  int workspace = 0;     ///< arms whose TCP (of the raw or clamped target) left its box
  int nonfinite = 0;     ///< joints NaN or ±Inf
  int acceleration_unmet = 0;  ///< joints of a clamped output still over a_max (see file comment)
  bool ok() const { return action == Action::passed; }
};

/// Preallocated state for validate(), sized from one Validator. Holds its own copies of the
/// chains, so it does not refer to the Validator after construction.
class ValidatorWorkspace {
 public:
  explicit ValidatorWorkspace(const Validator& v);
  /// True when sized for a validator with the same joints and arms.
  bool fits(const Validator& v) const;
  void reset_counters() { counters = {}; }

  Eigen::VectorXd output;             ///< dim n: the target to publish (always valid)
  Eigen::VectorXd velocity;           ///< dim n: (output − q₁)/T, 0 without history [rad/s]
  std::vector<std::uint8_t> flags;    ///< dim n: LimitFlag bits of the last call
  std::vector<Eigen::Vector3d> tcp;   ///< per arm: TCP of the last FK-checked candidate [m]
  ValidatorCounters counters;

  /// KDL objects of one arm (internal; public for tests).
  struct ArmScratch {
    std::unique_ptr<KDL::Chain> chain;
    std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk;
    KDL::JntArray q;
    KDL::Frame tip;
  };
  std::vector<ArmScratch> arms;
  Eigen::VectorXd hold;  ///< scratch: the hold target of the call
};

/// Checks `target` (dim n) against the limits with `history` (of dim n) and writes the
/// target to publish into ws.output, its velocity into ws.velocity and the per-joint flags
/// into ws.flags; adds to ws.counters. Allocation-free. Does not push to the history.
/// Cost: one FK per arm plus O(n); about 1.1 µs for the two YuMi arms (tandem_bench_validate).
/// @throws tandem::Error if ws does not fit v or target/history have the wrong size.
ValidationResult validate(const Validator& v, ValidatorWorkspace& ws,
                          const Eigen::Ref<const Eigen::VectorXd>& target,
                          const TargetHistory& history, Policy policy);

}  // namespace tandem::validate

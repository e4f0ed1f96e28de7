#include "tandem/validate/validator.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "tandem/core/error.hpp"

namespace tandem::validate {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

std::string vec3(const Eigen::Vector3d& p) {
  std::ostringstream s;
  s << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return s.str();
}

bool inside(const Eigen::Vector3d& p, const ArmConfig& a) {
  return (p.array() >= a.box_lower.array()).all() && (p.array() <= a.box_upper.array()).all();
}

// TCP of arm `a` at the joint values q[off .. off + n_a) into ws.tcp[a]; false if KDL fails.
bool tcp_of(const Validator& v, ValidatorWorkspace& ws, int a, const Eigen::VectorXd& q) {
  auto& s = ws.arms[static_cast<std::size_t>(a)];
  const int off = v.arm_offset(a);
  for (unsigned j = 0; j < s.q.rows(); ++j) s.q(j) = q(off + static_cast<int>(j));
  if (s.fk->JntToCart(s.q, s.tip) < 0) return false;
  const Eigen::Vector3d& o = v.config().arms[static_cast<std::size_t>(a)].tcp_offset;
  const KDL::Vector p = s.tip * KDL::Vector(o.x(), o.y(), o.z());
  ws.tcp[static_cast<std::size_t>(a)] = Eigen::Vector3d(p.x(), p.y(), p.z());
  return true;
}

}  // namespace

// ---- ValidatorConfig ---------------------------------------------------------------------------

std::vector<ArmConfig> ValidatorConfig::yumi_arms() {
  // A generous bound of each flange's reach in yumi_body (docs/validation.md): it refuses
  // targets behind the body, far to the side, above the head and below the table plane.
  ArmConfig r;
  r.chain = {"yumi_body", "yumi_link_7_r"};
  r.box_lower = Eigen::Vector3d(-0.10, -0.80, -0.05);
  r.box_upper = Eigen::Vector3d(0.80, 0.80, 1.00);
  ArmConfig l = r;
  l.chain = {"yumi_body", "yumi_link_7_l"};
  return {r, l};
}

std::string ValidatorConfig::validate() const {
  if (arms.empty()) return "validator config: no arms";
  for (const ArmConfig& a : arms) {
    const std::string arm = "validator config, arm " + a.chain.base + " -> " + a.chain.tip + ": ";
    if (a.chain.base.empty() || a.chain.tip.empty()) return std::string(arm + "empty link name");
    if (!a.tcp_offset.allFinite()) return std::string(arm + "tcp_offset must be finite");
    if (a.box_lower.hasNaN() || a.box_upper.hasNaN() || !(a.box_lower.array() <= a.box_upper.array()).all())
      return std::string(arm + "workspace box needs lower <= upper on every axis (no NaN)");
  }
  if (!(std::isfinite(period) && period > 0)) return "validator config: period must be finite and > 0 s";
  if (!(std::isfinite(position_margin) && position_margin >= 0))
    return "validator config: position_margin must be finite and >= 0 rad";
  if (!(velocity_scale > 0 && velocity_scale <= 1)) return "validator config: velocity_scale must be in (0, 1]";
  if (!(acceleration_limit > 0)) return "validator config: acceleration_limit must be > 0 rad/s^2 (Inf disables)";
  for (const JointOverride& o : overrides) {
    const std::string j = "validator config, override of '" + o.joint + "': ";
    if (o.joint.empty()) return "validator config: override without a joint name";
    if (std::isinf(o.lower) || std::isinf(o.upper)) return std::string(j + "limits must be finite (NaN keeps)");
    if (!std::isnan(o.velocity) && !(std::isfinite(o.velocity) && o.velocity > 0))
      return std::string(j + "velocity must be finite and > 0 (NaN keeps)");
    if (!std::isnan(o.acceleration) && !(o.acceleration > 0)) return std::string(j + "acceleration must be > 0 (NaN keeps)");
  }
  for (double r : rest)
    if (!std::isfinite(r)) return "validator config: rest configuration must be finite";
  return "";
}

// ---- Validator ---------------------------------------------------------------------------------

Validator::Validator(std::vector<UrdfChain> chains, ValidatorConfig config)
    : config_(std::move(config)), chains_(std::move(chains)) {
  const std::string why = config_.validate();
  require(why.empty(), why);
  require(chains_.size() == config_.arms.size(), "validator: one chain per configured arm expected");
  for (std::size_t a = 0; a < chains_.size(); ++a) {
    const UrdfChain& c = chains_[a];
    require(c.spec.base == config_.arms[a].chain.base && c.spec.tip == config_.arms[a].chain.tip,
            "validator: chain " + std::to_string(a) + " is not " + config_.arms[a].chain.base + " -> " +
                config_.arms[a].chain.tip);
    require(!c.joints.empty() && c.chain.getNrOfJoints() == c.joints.size(),
            "validator: chain " + c.spec.base + " -> " + c.spec.tip + " has no movable joint");
    offsets_.push_back(static_cast<int>(names_.size()));
    for (const JointLimits& j : c.joints) {
      require(std::find(names_.begin(), names_.end(), j.name) == names_.end(),
              "validator: joint '" + j.name + "' is in two chains");
      names_.push_back(j.name);
      urdf_.push_back(j);
    }
  }
  const int n = dof();
  lower_.resize(n);
  upper_.resize(n);
  vmax_.resize(n);
  amax_.resize(n);
  for (int i = 0; i < n; ++i) {
    const JointLimits& u = urdf_[static_cast<std::size_t>(i)];
    lower_(i) = u.lower + config_.position_margin;
    upper_(i) = u.upper - config_.position_margin;
    vmax_(i) = config_.velocity_scale * u.velocity;
    amax_(i) = config_.acceleration_limit;
  }
  for (const JointOverride& o : config_.overrides) {
    const int i = joint_index(o.joint);
    require(i >= 0, "validator config: override names '" + o.joint + "', which is not a joint of the chains");
    const JointLimits& u = urdf_[static_cast<std::size_t>(i)];
    const std::string j = "validator config, override of '" + o.joint + "': ";
    if (!std::isnan(o.lower)) {
      require(o.lower >= u.lower, j + "lower " + std::to_string(o.lower) + " is below the URDF's " + std::to_string(u.lower));
      lower_(i) = o.lower;
    }
    if (!std::isnan(o.upper)) {
      require(o.upper <= u.upper, j + "upper " + std::to_string(o.upper) + " is above the URDF's " + std::to_string(u.upper));
      upper_(i) = o.upper;
    }
    if (!std::isnan(o.velocity)) {
      require(o.velocity <= u.velocity, j + "velocity " + std::to_string(o.velocity) + " is above the URDF's " +
                                            std::to_string(u.velocity));
      vmax_(i) = o.velocity;
    }
    if (!std::isnan(o.acceleration)) amax_(i) = o.acceleration;
  }
  for (int i = 0; i < n; ++i)
    require(lower_(i) < upper_(i), "validator: joint '" + names_[static_cast<std::size_t>(i)] +
                                       "' has no room left: effective lower " + std::to_string(lower_(i)) +
                                       " >= upper " + std::to_string(upper_(i)) + " (margin or overrides too large)");

  if (config_.rest.empty()) {
    rest_ = 0.5 * (lower_ + upper_);
  } else {
    require(static_cast<int>(config_.rest.size()) == n,
            "validator config: rest has " + std::to_string(config_.rest.size()) + " values, the chains " +
                std::to_string(n) + " joints");
    rest_ = Eigen::Map<const Eigen::VectorXd>(config_.rest.data(), n);
    for (int i = 0; i < n; ++i)
      require(rest_(i) >= lower_(i) && rest_(i) <= upper_(i),
              "validator config: rest value of '" + names_[static_cast<std::size_t>(i)] + "' is outside its limits");
  }
  ValidatorWorkspace ws(*this);
  for (int a = 0; a < num_arms(); ++a) {
    const ArmConfig& ac = config_.arms[static_cast<std::size_t>(a)];
    require(tcp_of(*this, ws, a, rest_), "validator: forward kinematics failed at the rest configuration");
    require(!ac.check_workspace || inside(ws.tcp[static_cast<std::size_t>(a)], ac),
            "validator config: at the rest configuration the TCP of arm " + ac.chain.tip + " is at " +
                vec3(ws.tcp[static_cast<std::size_t>(a)]) + " m, outside its workspace box " + vec3(ac.box_lower) +
                " .. " + vec3(ac.box_upper));
  }
}

Validator Validator::from_urdf_file(const std::string& path, ValidatorConfig config) {
  std::vector<ChainSpec> specs;
  for (const ArmConfig& a : config.arms) specs.push_back(a.chain);
  return Validator(chains_from_urdf_file(path, specs), std::move(config));
}

Validator Validator::from_urdf(const std::string& xml, ValidatorConfig config) {
  std::vector<ChainSpec> specs;
  for (const ArmConfig& a : config.arms) specs.push_back(a.chain);
  return Validator(chains_from_urdf(xml, specs), std::move(config));
}

int Validator::joint_index(const std::string& name) const {
  const auto it = std::find(names_.begin(), names_.end(), name);
  return it == names_.end() ? -1 : static_cast<int>(it - names_.begin());
}

std::vector<int> Validator::check_joint_names(const std::vector<std::string>& names) const {
  std::string joints;
  for (const std::string& j : names_) joints += (joints.empty() ? "" : ", ") + j;
  require(!names.empty(), "model has no degree-of-freedom names to match against the URDF joints (" + joints + ")");
  std::vector<int> idx;
  for (const std::string& nm : names) {
    const int i = joint_index(nm);
    require(i >= 0, "model DoF '" + nm + "' is not a joint of the validated URDF chains; the joints are: " + joints);
    require(std::find(idx.begin(), idx.end(), i) == idx.end(), "model DoF '" + nm + "' appears twice");
    idx.push_back(i);
  }
  return idx;
}

// ---- TargetHistory -----------------------------------------------------------------------------

TargetHistory::TargetHistory(int dof) : q1_(Eigen::VectorXd::Zero(std::max(dof, 0))), q2_(q1_) {
  require(dof > 0, "TargetHistory: dof must be > 0");
}

void TargetHistory::push(const Eigen::Ref<const Eigen::VectorXd>& q) {
  if (q.size() != q1_.size()) throw Error("TargetHistory::push: wrong size");  // no string unless thrown
  q2_.swap(q1_);
  q1_ = q;
  size_ = std::min(size_ + 1, 2);
}

void TargetHistory::reset_at_rest(const Eigen::Ref<const Eigen::VectorXd>& q) {
  if (q.size() != q1_.size()) throw Error("TargetHistory::reset_at_rest: wrong size");
  q1_ = q;
  q2_ = q;
  size_ = 2;
}

// ---- ValidatorWorkspace ------------------------------------------------------------------------

ValidatorWorkspace::ValidatorWorkspace(const Validator& v)
    : output(v.rest()),
      velocity(Eigen::VectorXd::Zero(v.dof())),
      flags(static_cast<std::size_t>(v.dof()), 0),
      tcp(static_cast<std::size_t>(v.num_arms()), Eigen::Vector3d::Zero()),
      hold(v.rest()) {
  for (int a = 0; a < v.num_arms(); ++a) {
    ArmScratch s;
    s.chain = std::make_unique<KDL::Chain>(v.arm(a).chain);
    s.fk = std::make_unique<KDL::ChainFkSolverPos_recursive>(*s.chain);
    s.q = KDL::JntArray(s.chain->getNrOfJoints());
    arms.push_back(std::move(s));
  }
}

bool ValidatorWorkspace::fits(const Validator& v) const {
  if (output.size() != v.dof() || velocity.size() != v.dof() || hold.size() != v.dof() ||
      flags.size() != static_cast<std::size_t>(v.dof()) || arms.size() != static_cast<std::size_t>(v.num_arms()) ||
      tcp.size() != arms.size())
    return false;
  for (int a = 0; a < v.num_arms(); ++a)
    if (arms[static_cast<std::size_t>(a)].q.rows() != v.arm(a).chain.getNrOfJoints()) return false;
  return true;
}

// ---- validate ----------------------------------------------------------------------------------

ValidationResult validate(const Validator& v, ValidatorWorkspace& ws, const Eigen::Ref<const Eigen::VectorXd>& target,
                          const TargetHistory& history, Policy policy) {
  // Not require(): its std::string argument would allocate on every call.
  if (!ws.fits(v)) throw Error("validate: workspace was built for another validator");
  if (target.size() != v.dof() || history.dof() != v.dof()) throw Error("validate: target or history has the wrong size");
  const int n = v.dof();
  const double T = v.period();
  const Eigen::VectorXd &lo = v.lower(), &hi = v.upper(), &vmax = v.max_velocity(), &amax = v.max_acceleration();
  const Eigen::VectorXd &q1 = history.last(), &q2 = history.before_last();

  // Usable history: finite entries only (the caller may have pushed anything); q₁ is clamped
  // into the position limits so that the velocity box always meets them.
  int hist = history.size();
  if (hist >= 1 && !q1.allFinite()) hist = 0;
  if (hist == 2 && !q2.allFinite()) hist = 1;
  if (hist >= 1)
    for (int i = 0; i < n; ++i) ws.hold(i) = clamp(q1(i), lo(i), hi(i));
  else
    ws.hold = v.rest();

  ValidationResult r;
  ++ws.counters.targets;
  // Per joint: the acceleration box around the extrapolation 2q₁ − q₂, the velocity box
  // around q₁ and the position box. The same bounds flag the raw target and clamp it, so a
  // target without flags passes bit for bit. Clamping in the order acceleration → velocity →
  // position: each interval contains the previous result's nearest feasible point when the
  // intervals intersect (1-D convexity), so the output meets all three whenever they are
  // compatible, and position + velocity always (q₁ lies in both boxes).
  bool any = false;
  for (int i = 0; i < n; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    const double x = target(i);
    if (!std::isfinite(x)) {
      ws.flags[k] = flag_nonfinite;
      ++r.nonfinite;
      any = true;
      ws.output(i) = ws.hold(i);
      continue;
    }
    double a_lo = -kInf, a_hi = kInf, v_lo = -kInf, v_hi = kInf;
    if (hist == 2 && std::isfinite(amax(i))) {
      const double c = 2.0 * ws.hold(i) - q2(i), d = amax(i) * T * T;
      a_lo = c - d;
      a_hi = c + d;
    }
    if (hist >= 1) {
      v_lo = ws.hold(i) - vmax(i) * T;
      v_hi = ws.hold(i) + vmax(i) * T;
      if (std::isfinite(amax(i))) {
        // Braking distance: after a step d towards a limit at distance D the joint must still
        // stop before it with a_max, i.e. d + S(d) ≤ D for the stopping distance S(d) ≤ d²/(2u),
        // u = a_max T² (the steps d − u, d − 2u, …): d ≤ u (√(1 + 2D/u) − 1). A step that keeps
        // it leaves the next step's acceleration box meeting this one (√(1 + x²) ≥ x), so a
        // joint that starts within it never needs more than a_max at a limit.
        const double u = amax(i) * T * T;
        v_hi = std::min(v_hi, ws.hold(i) + u * (std::sqrt(1.0 + 2.0 * (hi(i) - ws.hold(i)) / u) - 1.0));
        v_lo = std::max(v_lo, ws.hold(i) - u * (std::sqrt(1.0 + 2.0 * (ws.hold(i) - lo(i)) / u) - 1.0));
      }
    }
    std::uint8_t f = 0;
    if (x < lo(i) || x > hi(i)) f |= flag_position;
    if (x < v_lo || x > v_hi) f |= flag_velocity;
    if (x < a_lo || x > a_hi) f |= flag_acceleration;
    if (f & flag_position) ++r.position;
    if (f & flag_velocity) ++r.velocity;
    if (f & flag_acceleration) ++r.acceleration;
    ws.flags[k] = f;
    any = any || f != 0;
    const double y = clamp(clamp(clamp(x, a_lo, a_hi), v_lo, v_hi), lo(i), hi(i));
    if (y < a_lo || y > a_hi) ++r.acceleration_unmet;
    ws.output(i) = y;
  }

  bool hold = r.nonfinite > 0 || (any && policy == Policy::hold);
  if (hold) r.acceleration_unmet = 0;
  if (!hold) {
    // Workspace: FK of each arm's candidate; a violation cannot be clamped joint-wise → hold.
    for (int a = 0; a < v.num_arms(); ++a) {
      const ArmConfig& ac = v.config().arms[static_cast<std::size_t>(a)];
      if (!ac.check_workspace) continue;
      if (!tcp_of(v, ws, a, ws.output) || !inside(ws.tcp[static_cast<std::size_t>(a)], ac)) {
        ++r.workspace;
        const int off = v.arm_offset(a), na = static_cast<int>(v.arm(a).joints.size());
        for (int j = off; j < off + na; ++j) ws.flags[static_cast<std::size_t>(j)] |= flag_workspace;
      }
    }
    if (r.workspace > 0) {
      hold = true;
      r.acceleration_unmet = 0;
    }
  }

  if (hold) {
    ws.output = ws.hold;
    r.action = Action::held;
  } else {
    r.action = any ? Action::clamped : Action::passed;
  }
  if (hist >= 1)
    ws.velocity = (ws.output - ws.hold) / T;
  else
    ws.velocity.setZero();

  ValidatorCounters& c = ws.counters;
  c.passed += r.action == Action::passed;
  c.clamped += r.action == Action::clamped;
  c.held += r.action == Action::held;
  c.position += r.position > 0;
  c.velocity += r.velocity > 0;
  c.acceleration += r.acceleration > 0;
  c.workspace += r.workspace > 0;
  c.nonfinite += r.nonfinite > 0;
  c.acceleration_unmet += r.acceleration_unmet > 0;
  return r;
}

}  // namespace tandem::validate

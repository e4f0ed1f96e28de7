#include "tandem/validate/urdf_chain.hpp"

#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <fstream>
#include <kdl/frames.hpp>
#include <kdl/joint.hpp>
#include <kdl/segment.hpp>

#include "tandem/core/error.hpp"

namespace tandem::validate {
namespace {

KDL::Vector to_kdl(const urdf::Vector3& v) { return KDL::Vector(v.x, v.y, v.z); }

KDL::Frame to_kdl(const urdf::Pose& p) {
  double x = 0, y = 0, z = 0, w = 1;
  p.rotation.getQuaternion(x, y, z, w);
  return KDL::Frame(KDL::Rotation::Quaternion(x, y, z, w), to_kdl(p.position));
}

KDL::Joint to_kdl(const urdf::Joint& j) {
  const KDL::Frame f = to_kdl(j.parent_to_joint_origin_transform);
  switch (j.type) {
    case urdf::Joint::REVOLUTE:
    case urdf::Joint::CONTINUOUS:
      return KDL::Joint(j.name, f.p, f.M * to_kdl(j.axis), KDL::Joint::RotAxis);
    case urdf::Joint::PRISMATIC:
      return KDL::Joint(j.name, f.p, f.M * to_kdl(j.axis), KDL::Joint::TransAxis);
    default:
      return KDL::Joint(j.name, KDL::Joint::None);
  }
}

const char* kind(int type) {
  switch (type) {
    case urdf::Joint::CONTINUOUS: return "continuous";
    case urdf::Joint::FLOATING: return "floating";
    case urdf::Joint::PLANAR: return "planar";
    default: return "unknown";
  }
}

UrdfChain read_chain(const urdf::ModelInterface& model, const ChainSpec& spec, const std::string& what) {
  const std::string where = what + ", chain " + spec.base + " -> " + spec.tip + ": ";
  require(model.getLink(spec.base) != nullptr, where + "no link '" + spec.base + "'");
  urdf::LinkConstSharedPtr link = model.getLink(spec.tip);
  require(link != nullptr, where + "no link '" + spec.tip + "'");
  std::vector<urdf::LinkConstSharedPtr> path;  // tip → base (exclusive)
  while (link != nullptr && link->name != spec.base) {
    path.push_back(link);
    link = link->getParent();
  }
  require(link != nullptr, where + "'" + spec.base + "' is not an ancestor of '" + spec.tip + "'");
  require(!path.empty(), where + "base and tip are the same link");

  UrdfChain out;
  out.spec = spec;
  for (auto it = path.rbegin(); it != path.rend(); ++it) {
    const urdf::Link& l = **it;
    const urdf::Joint& j = *l.parent_joint;
    if (j.type == urdf::Joint::REVOLUTE || j.type == urdf::Joint::PRISMATIC) {
      require(j.limits != nullptr, where + "joint '" + j.name + "' has no <limit>");
      const urdf::JointLimits& lim = *j.limits;
      require(std::isfinite(lim.lower) && std::isfinite(lim.upper) && lim.lower < lim.upper,
              where + "joint '" + j.name + "' needs finite limits with lower < upper");
      require(std::isfinite(lim.velocity) && lim.velocity > 0,
              where + "joint '" + j.name + "' needs a finite velocity limit > 0");
      const double a = std::sqrt(j.axis.x * j.axis.x + j.axis.y * j.axis.y + j.axis.z * j.axis.z);
      require(std::fabs(a - 1.0) < 1e-9, where + "joint '" + j.name + "' axis is not a unit vector");
      out.joints.push_back({j.name, lim.lower, lim.upper, lim.velocity});
    } else {
      require(j.type == urdf::Joint::FIXED, where + "joint '" + j.name + "' is " + kind(j.type) +
                                                ": only revolute, prismatic and fixed joints are supported");
    }
    out.chain.addSegment(KDL::Segment(l.name, to_kdl(j), to_kdl(j.parent_to_joint_origin_transform)));
  }
  require(out.chain.getNrOfJoints() == out.joints.size(), where + "joint count mismatch");
  return out;
}

std::vector<UrdfChain> read_chains(const urdf::ModelInterfaceSharedPtr& model,
                                   const std::vector<ChainSpec>& specs, const std::string& what) {
  require(model != nullptr, what + ": not a valid URDF (urdfdom could not parse it)");
  std::vector<UrdfChain> out;
  for (const ChainSpec& s : specs) out.push_back(read_chain(*model, s, what));
  return out;
}

}  // namespace

std::vector<UrdfChain> chains_from_urdf(const std::string& xml, const std::vector<ChainSpec>& specs,
                                        const std::string& what) {
  return read_chains(urdf::parseURDF(xml), specs, what);
}

std::vector<UrdfChain> chains_from_urdf_file(const std::string& path, const std::vector<ChainSpec>& specs) {
  require(std::ifstream(path).good(), "URDF file '" + path + "' cannot be read");
  return read_chains(urdf::parseURDFFile(path), specs, "URDF file '" + path + "'");
}

}  // namespace tandem::validate

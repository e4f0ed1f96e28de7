#pragma once
/// @file
/// A KDL kinematic chain read from a URDF, with the joint limits the URDF declares.
///
/// The URDF is parsed with urdfdom (`urdf::parseURDFFile` / `urdf::parseURDF`) and converted to
/// KDL by tandem's own code, the same mapping the ROS kdl_parser uses:
///  - a link's parent-joint origin (xyz, rpy; urdfdom keeps the rotation as a unit quaternion)
///    becomes the KDL::Frame F = (R, p);
///  - a revolute joint with URDF axis a (in the joint frame) becomes
///    KDL::Joint(name, F.p, F.M·a, RotAxis), a prismatic one the same with TransAxis, a fixed
///    one KDL::Joint::None;
///  - each link from the base (exclusive) to the tip (inclusive) adds
///    KDL::Segment(link, joint, F), so that the segment's pose at q is Trans(p)·R·Rot(a, q),
///    the URDF child frame.
/// urdfdom stays an implementation detail: this header exposes only std and KDL types.

#include <kdl/chain.hpp>
#include <string>
#include <vector>

namespace tandem::validate {

/// The limits of one movable chain joint, as the URDF's <limit> element states them.
struct JointLimits {
  std::string name;   ///< URDF joint name
  double lower = 0;   ///< rad (revolute) or m (prismatic)
  double upper = 0;   ///< rad or m, > lower
  double velocity = 0;  ///< rad/s or m/s, > 0
};

/// Which chain to read: from link `base` to link `tip` (base must be an ancestor of tip).
struct ChainSpec {
  std::string base;
  std::string tip;
};

/// One chain of a URDF: the KDL chain and, per movable joint in chain order, its limits.
struct UrdfChain {
  ChainSpec spec;
  KDL::Chain chain;                 ///< segments base → tip; chain.getNrOfJoints() == joints.size()
  std::vector<JointLimits> joints;  ///< movable joints, base → tip
};

/// Reads the chains `specs` from the URDF document `xml`.
/// @throws tandem::Error (naming the URDF `what`, e.g. the file name) when the text is not a
///         valid URDF, a link is missing, base is not an ancestor of tip, a movable joint of a
///         chain is of a kind other than revolute or prismatic (continuous, planar, floating),
///         has no <limit>, or its limits are not finite with lower < upper and velocity > 0.
std::vector<UrdfChain> chains_from_urdf(const std::string& xml, const std::vector<ChainSpec>& specs,
                                        const std::string& what = "URDF");

/// Reads the file at `path` (urdf::parseURDFFile) and then as chains_from_urdf().
/// @throws tandem::Error if the file cannot be read or parsed, and as chains_from_urdf().
std::vector<UrdfChain> chains_from_urdf_file(const std::string& path,
                                             const std::vector<ChainSpec>& specs);

}  // namespace tandem::validate

// urdf/yumi.urdf read by urdfdom and converted to KDL by tandem: joint names, limits and
// forward kinematics against the YuMi fact table (yumi-kinematics.md §3) and against an
// independent product of homogeneous transforms written here from that table (no KDL).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <random>
#include <string>

#include "tandem/core/error.hpp"
#include "tandem/validate/urdf_chain.hpp"

namespace tv = tandem::validate;

namespace {

double deg(double d) { return d * M_PI / 180.0; }

// One row of the joint table: origin xyz, rpy, limits in degrees, velocity in deg/s.
struct Row {
  std::string name;
  double x, y, z, roll, pitch, yaw, lower_deg, upper_deg, vel_deg;
};

std::vector<Row> table(char s) {
  const double h = M_PI / 2;
  std::vector<Row> rows;
  if (s == 'r')
    rows.push_back({"yumi_joint_1_r", 0.05355, -0.0725, 0.41492, -0.9795, -0.5682, -2.3155, -168.5, 168.5, 180});
  else
    rows.push_back({"yumi_joint_1_l", 0.05355, 0.07250, 0.41492, 0.9781, -0.5716, 2.3180, -168.5, 168.5, 180});
  const std::string sfx = s == 'r' ? "_r" : "_l";
  const Row common[] = {
      {"yumi_joint_2", 0.03, 0.0, 0.1, h, 0, 0, -143.5, 43.5, 180},
      {"yumi_joint_7", -0.03, 0.17283, 0.0, -h, 0, 0, -168.5, 168.5, 180},
      {"yumi_joint_3", -0.04188, 0.0, 0.07873, h, -h, 0, -123.5, 80, 180},
      {"yumi_joint_4", 0.0405, 0.16461, 0.0, -h, 0, 0, -290, 290, 400},
      {"yumi_joint_5", -0.027, 0, 0.10039, h, 0, 0, -88, 138, 400},
      {"yumi_joint_6", 0.027, 0.029, 0.0, -h, 0, 0, -229, 229, 400},
  };
  for (Row r : common) {
    r.name += sfx;
    rows.push_back(r);
  }
  return rows;
}

// Independent FK: T = Π_i Trans(xyz_i) · Rz(yaw) Ry(pitch) Rx(roll) · Rz(q_i) (URDF convention).
Eigen::Vector3d fk_by_hand(char s, const Eigen::Matrix<double, 7, 1>& q) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  const auto rows = table(s);
  for (int i = 0; i < 7; ++i) {
    const Row& r = rows[static_cast<std::size_t>(i)];
    const auto rz = [](double a) {
      Eigen::Matrix3d m;
      m << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
      return m;
    };
    Eigen::Matrix3d ry, rx;
    ry << std::cos(r.pitch), 0, std::sin(r.pitch), 0, 1, 0, -std::sin(r.pitch), 0, std::cos(r.pitch);
    rx << 1, 0, 0, 0, std::cos(r.roll), -std::sin(r.roll), 0, std::sin(r.roll), std::cos(r.roll);
    Eigen::Matrix4d origin = Eigen::Matrix4d::Identity(), joint = Eigen::Matrix4d::Identity();
    origin.topLeftCorner<3, 3>() = rz(r.yaw) * ry * rx;
    origin.topRightCorner<3, 1>() << r.x, r.y, r.z;
    joint.topLeftCorner<3, 3>() = rz(q(i));
    T = T * origin * joint;
  }
  return T.topRightCorner<3, 1>();
}

std::vector<tv::UrdfChain> yumi_chains() {
  return tv::chains_from_urdf_file(TANDEM_URDF, {{"yumi_body", "yumi_link_7_r"}, {"yumi_body", "yumi_link_7_l"}});
}

Eigen::Vector3d fk_kdl(const tv::UrdfChain& c, const Eigen::Matrix<double, 7, 1>& q) {
  KDL::ChainFkSolverPos_recursive fk(c.chain);
  KDL::JntArray jq(7);
  for (int i = 0; i < 7; ++i) jq(static_cast<unsigned>(i)) = q(i);
  KDL::Frame f;
  EXPECT_GE(fk.JntToCart(jq, f), 0);
  return Eigen::Vector3d(f.p.x(), f.p.y(), f.p.z());
}

}  // namespace

TEST(UrdfChain, YumiChainsHaveTheTableJointsInChainOrder) {
  const auto chains = yumi_chains();
  ASSERT_EQ(chains.size(), 2u);
  for (int a = 0; a < 2; ++a) {
    const auto rows = table(a == 0 ? 'r' : 'l');
    const tv::UrdfChain& c = chains[static_cast<std::size_t>(a)];
    EXPECT_EQ(c.chain.getNrOfJoints(), 7u);
    EXPECT_EQ(c.chain.getNrOfSegments(), 7u);
    ASSERT_EQ(c.joints.size(), 7u);
    for (int i = 0; i < 7; ++i) {
      const Row& r = rows[static_cast<std::size_t>(i)];
      const tv::JointLimits& j = c.joints[static_cast<std::size_t>(i)];
      EXPECT_EQ(j.name, r.name);
      // Full double precision: the URDF's deg·π/180 must equal the table's exactly.
      EXPECT_DOUBLE_EQ(j.lower, deg(r.lower_deg)) << j.name;
      EXPECT_DOUBLE_EQ(j.upper, deg(r.upper_deg)) << j.name;
      EXPECT_DOUBLE_EQ(j.velocity, deg(r.vel_deg)) << j.name;
    }
  }
}

TEST(UrdfChain, ForwardKinematicsMatchesTheRegressionValues) {
  const auto chains = yumi_chains();
  const Eigen::Matrix<double, 7, 1> zero = Eigen::Matrix<double, 7, 1>::Zero();
  const Eigen::Matrix<double, 7, 1> q3 = Eigen::Matrix<double, 7, 1>::Constant(0.3);
  // yumi-kinematics.md §3.4 (6 significant digits there, hence 1e-5).
  const Eigen::Vector3d r0(0.564465, 0.00153031, 0.418386), r3(0.35884, 0.207623, 0.472693);
  const Eigen::Vector3d l0(0.564597, -0.000648654, 0.417407), l3(0.402521, 0.0841543, 0.184503);
  EXPECT_LT((fk_kdl(chains[0], zero) - r0).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT((fk_kdl(chains[0], q3) - r3).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT((fk_kdl(chains[1], zero) - l0).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT((fk_kdl(chains[1], q3) - l3).cwiseAbs().maxCoeff(), 1e-5);
  // The independent transform product reproduces the same four values.
  EXPECT_LT((fk_by_hand('r', zero) - r0).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT((fk_by_hand('r', q3) - r3).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT((fk_by_hand('l', zero) - l0).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT((fk_by_hand('l', q3) - l3).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(UrdfChain, ForwardKinematicsEqualsIndependentTransformsEverywhere) {
  const auto chains = yumi_chains();
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  double worst = 0;
  for (int k = 0; k < 200; ++k)
    for (int a = 0; a < 2; ++a) {
      Eigen::Matrix<double, 7, 1> q;
      for (int i = 0; i < 7; ++i) q(i) = u(rng);
      worst = std::max(worst, (fk_kdl(chains[static_cast<std::size_t>(a)], q) - fk_by_hand(a == 0 ? 'r' : 'l', q))
                                  .cwiseAbs()
                                  .maxCoeff());
    }
  std::printf("max |FK_kdl - FK_by_hand| over 400 random configurations: %.3g m\n", worst);
  EXPECT_LT(worst, 1e-12);
}

TEST(UrdfChain, RefusesBadDocumentsAndChainsWithClearMessages) {
  const auto msg = [](const std::string& xml, const std::vector<tv::ChainSpec>& specs) {
    try {
      tv::chains_from_urdf(xml, specs, "test URDF");
    } catch (const tandem::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string head = R"(<robot name="t"><link name="a"/><link name="b"/>)";
  const auto joint = [](const std::string& type, const std::string& limit) {
    return R"(<joint name="j" type=")" + type + R"("><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>)" + limit +
           "</joint></robot>";
  };
  const std::string ok_limit = R"(<limit lower="-1" upper="1" velocity="2" effort="1"/>)";
  EXPECT_EQ(tv::chains_from_urdf(head + joint("revolute", ok_limit), {{"a", "b"}}).at(0).joints.size(), 1u);
  EXPECT_NE(msg("<robot", {{"a", "b"}}).find("not a valid URDF"), std::string::npos);
  EXPECT_NE(msg(head + joint("revolute", ok_limit), {{"a", "x"}}).find("no link 'x'"), std::string::npos);
  EXPECT_NE(msg(head + joint("revolute", ok_limit), {{"b", "a"}}).find("not an ancestor"), std::string::npos);
  EXPECT_NE(msg(head + joint("continuous", ""), {{"a", "b"}}).find("continuous"), std::string::npos);
  EXPECT_NE(msg(head + joint("revolute", R"(<limit lower="1" upper="-1" velocity="2" effort="1"/>)"), {{"a", "b"}})
                .find("lower < upper"),
            std::string::npos);
  EXPECT_NE(msg(head + joint("revolute", R"(<limit lower="-1" upper="1" velocity="0" effort="1"/>)"), {{"a", "b"}})
                .find("velocity"),
            std::string::npos);
  try {
    tv::chains_from_urdf_file("/nonexistent/yumi.urdf", {{"a", "b"}});
    ADD_FAILURE() << "no error";
  } catch (const tandem::Error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot be read"), std::string::npos);
  }
}

// validate() and decoding + checking a pose allocate nothing (STYLE.md practice 2).
// Separate executable: alloc_counter.hpp replaces the process's allocation functions.
#include "alloc_counter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <kdl/jntarray.hpp>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "tandem/io/message_decode.hpp"
#include "tandem/io/pose_check.hpp"
#include "tandem/validate/validator.hpp"

namespace tv = tandem::validate;
namespace tt = tandem::io;
using tandem::test::alloc_sink;
using tandem::test::CountScope;

TEST(ValidateAllocationCounter, SeesKdlAndStringAllocations) {
  std::size_t n_kdl = 0, n_string = 0;
  {
    CountScope c;
    KDL::JntArray q(7);
    alloc_sink = q.data.data();
    n_kdl = c.count();
  }
  {
    CountScope c;
    std::string s(100, 'x');
    alloc_sink = s.data();
    n_string = c.count();
  }
  EXPECT_GE(n_kdl, 1u);
  EXPECT_GE(n_string, 1u);
}

// 10⁴ validate() calls that go through every branch: pass, clamp (position, velocity,
// acceleration), hold, workspace (tight box on the left arm), non-finite.
TEST(NoAllocation, ValidateEveryBranch) {
  tv::ValidatorConfig cfg;
  const tv::Validator probe = tv::Validator::from_urdf_file(TANDEM_URDF);
  {
    tv::ValidatorWorkspace w(probe);
    tv::TargetHistory none(14);
    tv::validate(probe, w, probe.rest(), none, tv::Policy::clamp);
    cfg.arms[1].box_lower = w.tcp[1] - Eigen::Vector3d::Constant(0.02);
    cfg.arms[1].box_upper = w.tcp[1] + Eigen::Vector3d::Constant(0.02);
  }
  const tv::Validator v = tv::Validator::from_urdf_file(TANDEM_URDF, cfg);
  tv::ValidatorWorkspace ws(v);
  tv::TargetHistory h(14), none(14);
  h.reset_at_rest(v.rest());
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0, 1);
  std::vector<Eigen::VectorXd> targets;
  for (int k = 0; k < 64; ++k) {
    Eigen::VectorXd t = v.rest();
    for (int i = 0; i < 14; ++i) t(i) += (k % 4 == 0 ? 1e-4 : 0.05) * g(rng);
    if (k % 8 == 3) t(2) = 10.0;
    if (k % 8 == 5) t(9) = std::numeric_limits<double>::quiet_NaN();
    if (k % 8 == 6) t(7) += 0.3;  // left TCP out of its 4 cm box (validated without history)
    targets.push_back(t);
  }
  EXPECT_NO_THROW(tv::validate(v, ws, targets[0], h, tv::Policy::clamp));  // warm-up
  std::size_t n = 0;
  {
    CountScope c;
    for (int k = 0; k < 10000; ++k) {
      if (k % 50 == 0) h.reset_at_rest(v.rest());
      tv::validate(v, ws, targets[static_cast<std::size_t>(k % 64)], k % 8 == 6 ? none : h,
                   k % 3 == 0 ? tv::Policy::hold : tv::Policy::clamp);
      h.push(ws.output);
    }
    n = c.count();
  }
  EXPECT_EQ(n, 0u);
  EXPECT_GT(ws.counters.passed, 0);
  EXPECT_GT(ws.counters.clamped, 0);
  EXPECT_GT(ws.counters.held, 0);
  EXPECT_GT(ws.counters.position, 0);
  EXPECT_GT(ws.counters.velocity, 0);
  EXPECT_GT(ws.counters.acceleration, 0);
  EXPECT_GT(ws.counters.workspace, 0);
  EXPECT_GT(ws.counters.nonfinite, 0);
}

// 10⁴ pose payloads (good ones and each kind of bad one) decoded into one preallocated message
// and checked: no allocation.
TEST(NoAllocation, DecodeAndCheckPose) {
  constexpr std::int64_t now = 1700000000000000;
  tandem::human_pose_t m{};
  m.utime = now;
  m.orientation[0] = 1;
  for (int i = 0; i < 3; ++i) m.position_cov[i][i] = 1e-4;
  std::vector<std::vector<std::uint8_t>> payloads;
  for (int k = 0; k < 8; ++k) {
    tandem::human_pose_t p = m;
    p.seq = k;
    p.utime = now + k;
    if (k == 1) p.position[1] = std::numeric_limits<double>::quiet_NaN();
    if (k == 2) p.position_cov[0][1] = 1e-3;
    if (k == 3) p.position_cov[2][2] = -1;
    if (k == 4) p.orientation[0] = 2;
    if (k == 5) p.utime = now - 10000000;
    std::vector<std::uint8_t> b(static_cast<std::size_t>(p.getEncodedSize()));
    p.encode(b.data(), 0, static_cast<int>(b.size()));
    if (k == 6) b[0] ^= 1;       // wrong fingerprint
    if (k == 7) b.resize(b.size() - 3);  // truncated
    payloads.push_back(b);
  }
  const tt::PoseCheckConfig cfg;
  tt::SourceTable sources;
  tandem::human_pose_t in{};
  int counts[8] = {};
  int decode_fail = 0;
  // warm-up (getHash()'s static initialisation)
  (void)tt::decode_into(payloads[0].data(), payloads[0].size(), in);
  std::size_t n = 0;
  {
    CountScope c;
    for (int k = 0; k < 10000; ++k) {
      const auto& b = payloads[static_cast<std::size_t>(k % 8)];
      if (tt::decode_into(b.data(), b.size(), in) != tt::DecodeStatus::ok) {
        ++decode_fail;
        continue;
      }
      in.seq = k;  // keep the order test passing for the good ones
      tt::SourceOrder* last = sources.find(in.source_id);
      const tt::PoseCheck r = tt::validate_pose(in, cfg, now, last);
      ++counts[static_cast<int>(r)];
      if (r == tt::PoseCheck::ok && last != nullptr) tt::accept(in, *last);
    }
    n = c.count();
  }
  EXPECT_EQ(n, 0u);
  EXPECT_EQ(decode_fail, 2500);
  EXPECT_EQ(counts[static_cast<int>(tt::PoseCheck::ok)], 1250);
  EXPECT_EQ(counts[static_cast<int>(tt::PoseCheck::non_finite)], 1250);
  EXPECT_EQ(counts[static_cast<int>(tt::PoseCheck::not_symmetric)], 1250);
  EXPECT_EQ(counts[static_cast<int>(tt::PoseCheck::not_psd)], 1250);
  EXPECT_EQ(counts[static_cast<int>(tt::PoseCheck::bad_quaternion)], 1250);
  EXPECT_EQ(counts[static_cast<int>(tt::PoseCheck::stale)], 1250);
}

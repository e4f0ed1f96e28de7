#include "tandem/transport/pose_replay.hpp"

#include <chrono>
#include <cstdint>
#include <cmath>
#include <lcm/lcm-cpp.hpp>
#include <tandem/human_pose_t.hpp>
#include <thread>
#include <vector>

#include "tandem/core/error.hpp"
#include "wall_clock.hpp"

namespace tandem::transport {

ReplayReport replay_poses(const Eigen::MatrixXd& positions, const ReplayOptions& o,
                          const std::atomic<bool>* stop) {
  if (positions.cols() != 3 || positions.rows() < 1)
    throw Error("replay: positions must be T×3 with T ≥ 1 (got " + std::to_string(positions.rows()) + "×" +
                std::to_string(positions.cols()) + ")");
  if (!positions.allFinite()) throw Error("replay: positions contain NaN or Inf");
  if (!(std::isfinite(o.period) && o.period > 0)) throw Error("replay: period must be > 0");
  if (!(std::isfinite(o.speed) && o.speed > 0)) throw Error("replay: speed must be > 0");
  if (!(std::isfinite(o.sigma) && o.sigma >= 0)) throw Error("replay: sigma must be >= 0");
  if (!(std::isfinite(o.lead_in_s) && o.lead_in_s >= 0)) throw Error("replay: lead-in must be >= 0");
  if (o.channel.empty()) throw Error("replay: empty channel name");
  lcm::LCM lcm(o.lcm_url);
  if (!lcm.good()) throw Error("replay: cannot open LCM at '" + o.lcm_url + "' (no multicast route?)");

  tandem::human_pose_t m;
  m.source_id = o.source_id;
  m.orientation[0] = 1.0;
  m.orientation[1] = m.orientation[2] = m.orientation[3] = 0.0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m.position_cov[r][c] = r == c ? o.sigma * o.sigma : 0.0;
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(m.getEncodedSize()));

  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now() + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(o.lead_in_s));
  // Each pose is stamped with its sample's time (the first one's wall-clock time + k · dt), as a
  // tracker stamps its measurements, not with when the sleep let it go.
  const std::int64_t wall0_us = detail::wall_us() + std::llround(1e6 * o.lead_in_s);
  const double dt = o.period / o.speed;
  ReplayReport rep;
  for (Eigen::Index k = 0; k < positions.rows(); ++k) {
    if (stop != nullptr && stop->load()) break;
    const auto due = t0 + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(dt * static_cast<double>(k)));
    std::this_thread::sleep_until(due);
    const double late = std::chrono::duration<double, std::micro>(clock::now() - due).count();
    rep.max_lateness_us = std::max(rep.max_lateness_us, late);
    m.utime = wall0_us + std::llround(1e6 * dt * static_cast<double>(k));
    m.seq = o.first_seq + k;
    for (int i = 0; i < 3; ++i) m.position[i] = positions(k, i);
    const int n = m.encode(buf.data(), 0, static_cast<int>(buf.size()));
    if (n < 0 || lcm.publish(o.channel, buf.data(), static_cast<unsigned>(n)) != 0)
      throw Error("replay: publishing on '" + o.channel + "' failed");
    ++rep.sent;
  }
  rep.duration_s = std::chrono::duration<double>(clock::now() - t0).count();
  return rep;
}

}  // namespace tandem::transport

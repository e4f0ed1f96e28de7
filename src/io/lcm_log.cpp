#include "tandem/io/lcm_log.hpp"

#include <lcm/eventlog.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <memory>
#include <set>
#include <tandem/human_pose_t.hpp>
#include <tandem/robot_joint_state_t.hpp>

#include "tandem/core/error.hpp"
#include "tandem/io/message_decode.hpp"

namespace tandem::io {

bool is_lcm_log(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  unsigned char b[4] = {0, 0, 0, 0};
  if (!f.read(reinterpret_cast<char*>(b), 4)) return false;
  return b[0] == 0xED && b[1] == 0xA1 && b[2] == 0xDA && b[3] == 0x01;
}

namespace {

struct LogCloser {
  void operator()(lcm_eventlog_t* l) const { lcm_eventlog_destroy(l); }
};
struct EventFree {
  void operator()(lcm_eventlog_event_t* e) const { lcm_eventlog_free_event(e); }
};

// Calls fn(event) for every event of the log; throws if the file cannot be opened.
template <class Fn>
void for_each_event(const std::string& path, Fn&& fn) {
  require(is_lcm_log(path), path + ": not an LCM log file (no event magic at its start)");
  std::unique_ptr<lcm_eventlog_t, LogCloser> log(lcm_eventlog_create(path.c_str(), "r"));
  require(log != nullptr, path + ": cannot open the LCM log");
  for (;;) {
    std::unique_ptr<lcm_eventlog_event_t, EventFree> e(lcm_eventlog_read_next_event(log.get()));
    if (!e) break;
    fn(*e);
  }
}

std::string channel_of(const lcm_eventlog_event_t& e) {
  return std::string(e.channel, static_cast<size_t>(std::max(0, e.channellen)));
}

template <class Msg>
void decode_or_throw(const lcm_eventlog_event_t& e, Msg& m, const std::string& path) {
  const io::DecodeStatus s = io::decode_into(e.data, static_cast<size_t>(std::max(0, e.datalen)), m);
  require(s == io::DecodeStatus::ok, path + ": event " + std::to_string(e.eventnum) + " on '" +
                                                channel_of(e) + "' does not decode (" + to_string(s) + ")");
}

// One pass over the log: the human poses on `channel` into a HumanLog, every other event to
// `other` (read_paired_log collects the robot's states there).
template <class Other>
HumanLog scan_log(const std::string& path, const std::string& channel, int source_id, int min_samples,
                  Other&& other) {
  HumanLog h;
  h.source = path;
  std::vector<std::int64_t> t;  // utime [µs]
  std::vector<Eigen::Vector3d> p;
  tandem::human_pose_t m;
  for_each_event(path, [&](const lcm_eventlog_event_t& e) {
    if (channel_of(e) != channel) {
      other(e);
      return;
    }
    decode_or_throw(e, m, path);
    if (source_id >= 0 && m.source_id != source_id) return;
    const Eigen::Vector3d x(m.position[0], m.position[1], m.position[2]);
    Eigen::Matrix3d c;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) c(i, j) = m.position_cov[i][j];
    if (!x.allFinite() || !c.allFinite()) {
      ++h.skipped_nonfinite;
      return;
    }
    const double asym = (c - c.transpose()).cwiseAbs().maxCoeff();
    if (asym > 1e-12 * std::max(1.0, c.cwiseAbs().maxCoeff()) ||
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(c).eigenvalues().minCoeff() < -1e-12 * std::max(1.0, c.norm())) {
      ++h.skipped_not_psd;
      return;
    }
    if (!t.empty() && m.utime <= t.back()) {
      ++h.skipped_not_after;
      return;
    }
    t.push_back(m.utime);
    p.push_back(x);
    h.cov.push_back(c);
  });
  require(static_cast<int>(t.size()) >= min_samples,
          path + ": " + std::to_string(t.size()) + " usable human poses on '" + channel + "' (need " +
              std::to_string(min_samples) + ")");
  const auto T = static_cast<Eigen::Index>(t.size());
  h.t0_us = t.front();
  h.t0_s = 1e-6 * static_cast<double>(t.front());
  h.time.resize(T);
  h.position.resize(T, 3);
  for (Eigen::Index k = 0; k < T; ++k) {
    // Integer difference, then one division: the correctly rounded seconds (the value a CSV
    // with the same times in decimal would give), on the same grid for robot and human.
    h.time(k) = static_cast<double>(t[static_cast<size_t>(k)] - t.front()) / 1e6;
    h.position.row(k) = p[static_cast<size_t>(k)].transpose();
  }
  return h;
}

}  // namespace

HumanLog read_human_log(const std::string& path, const std::string& channel, int source_id, int min_samples) {
  return scan_log(path, channel, source_id, min_samples, [](const lcm_eventlog_event_t&) {});
}

std::string LcmLogSchema::validate() const {
  if (human_channel.empty() || robot_channel.empty()) return "LCM log: channel names must not be empty";
  if (robot_indices.empty()) return "LCM log: no robot joint indices";
  if (robot_names.size() != robot_indices.size()) return "LCM log: one robot name per robot index";
  if (human_names.size() != 3) return "LCM log: the human has 3 position DoFs";
  std::set<int> seen;
  for (const int i : robot_indices)
    if (i < 0 || i >= 14 || !seen.insert(i).second)
      return "LCM log: robot indices must be distinct and in [0, 14) (robot_joint_state_t.position)";
  if (min_samples < 2) return "LCM log: min_samples must be >= 2";
  return {};
}

PairedLog read_paired_log(const std::string& path, const LcmLogSchema& s) {
  const std::string bad = s.validate();
  require(bad.empty(), bad);
  // The robot's states, collected in the same pass, then put on the human's clock (seconds
  // from the first kept pose, the same integer-µs rule as the poses).
  std::vector<std::int64_t> rut;
  std::vector<Eigen::VectorXd> rq;
  tandem::robot_joint_state_t m;
  const HumanLog h = scan_log(path, s.human_channel, s.source_id, 1, [&](const lcm_eventlog_event_t& e) {
    if (channel_of(e) != s.robot_channel) return;
    decode_or_throw(e, m, path);
    Eigen::VectorXd q(static_cast<Eigen::Index>(s.robot_indices.size()));
    for (size_t j = 0; j < s.robot_indices.size(); ++j) q(static_cast<Eigen::Index>(j)) = m.position[s.robot_indices[j]];
    require(q.allFinite(), path + ": event " + std::to_string(e.eventnum) + ": non-finite robot joint position");
    require(rut.empty() || m.utime > rut.back(),
            path + ": event " + std::to_string(e.eventnum) + ": robot states are not strictly increasing in time");
    rut.push_back(m.utime);
    rq.push_back(q);
  });
  std::vector<double> rt;
  for (const std::int64_t u : rut) rt.push_back(static_cast<double>(u - h.t0_us) / 1e6);
  require(rt.size() >= 2, path + ": fewer than 2 robot states on '" + s.robot_channel + "'");
  PairedLog out;
  std::vector<Eigen::Index> keep;
  for (Eigen::Index k = 0; k < h.time.size(); ++k) {
    // 1 ns of slack: the same utime may map to times a rounding apart (FMA contraction).
    if (h.time(k) < rt.front() - 1e-9 || h.time(k) > rt.back() + 1e-9) ++out.dropped_outside_robot_span;
    else keep.push_back(k);
  }
  require(static_cast<int>(keep.size()) >= s.min_samples,
          path + ": " + std::to_string(keep.size()) + " human poses inside the robot's time span (need " +
              std::to_string(s.min_samples) + ")");
  const auto T = static_cast<Eigen::Index>(keep.size());
  const auto J = static_cast<Eigen::Index>(s.robot_indices.size());
  Demonstration& hd = out.human;
  Demonstration& rd = out.robot;
  hd.source = rd.source = path;
  hd.dofs = s.human_names;
  rd.dofs = s.robot_names;
  hd.time.resize(T);
  hd.position.resize(T, 3);
  rd.position.resize(T, J);
  size_t seg = 0;
  const double start = h.time(keep.front());
  for (Eigen::Index i = 0; i < T; ++i) {
    const double t = h.time(keep[static_cast<size_t>(i)]);
    hd.time(i) = t - start;
    hd.position.row(i) = h.position.row(keep[static_cast<size_t>(i)]);
    while (seg + 2 < rt.size() && rt[seg + 1] < t) ++seg;
    const double w = std::clamp((t - rt[seg]) / (rt[seg + 1] - rt[seg]), 0.0, 1.0);
    rd.position.row(i) = ((1.0 - w) * rq[seg] + w * rq[seg + 1]).transpose();
  }
  rd.time = hd.time;
  hd.velocity = estimate_velocity(hd.time, hd.position);
  rd.velocity = estimate_velocity(rd.time, rd.position);
  return out;
}

}  // namespace tandem::io

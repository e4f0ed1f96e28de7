// The daemon's I/O thread: poses from LCM decoded, checked and handed to the loop thread;
// the loop's targets, the status and the task belief published.
#include <poll.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>
#include <tandem/daemon_status_t.hpp>
#include <tandem/joint_target_t.hpp>
#include <tandem/task_belief_t.hpp>

#include "daemon_impl.hpp"

namespace tandem::transport {

void Daemon::Impl::on_pose_c(const lcm_recv_buf_t* rb, const char*, void* self) {
  static_cast<Impl*>(self)->on_pose(rb->data, rb->data_size, rb->recv_utime);
}

void Daemon::Impl::on_pose(const void* data, std::size_t size, std::int64_t kernel_utime) {
  ++received;
  const DecodeStatus d = decode_into(data, size, pose_msg);
  if (d == DecodeStatus::wrong_fingerprint) {
    ++fingerprint;
    last_event = "rejected a message with another type's fingerprint";
    return;
  }
  if (d != DecodeStatus::ok) {
    ++undecodable;
    last_event = "rejected an undecodable pose message";
    return;
  }
  SourceOrder* order = sources.find(pose_msg.source_id);
  const PoseCheck pc = validate_pose(pose_msg, pose_cfg, wall_us(), order);
  switch (pc) {
    case PoseCheck::ok: break;
    case PoseCheck::non_finite: ++nonfinite; break;
    case PoseCheck::not_symmetric:
    case PoseCheck::not_psd: ++covariance; break;
    case PoseCheck::bad_quaternion: ++quaternion; break;
    case PoseCheck::future: ++future; break;
    case PoseCheck::stale: ++stale; break;
    case PoseCheck::out_of_order: ++out_of_order; break;
  }
  if (pc != PoseCheck::ok) {
    last_event = std::string("rejected a pose: ") + to_string(pc);
    return;
  }
  if (order == nullptr) {
    ++out_of_order;
    last_event = "rejected a pose: too many sources";
    return;
  }
  accept(pose_msg, *order);
  PoseSample s;
  s.utime = pose_msg.utime;
  s.seq = pose_msg.seq;
  s.recv_utime = wall_us();
  s.kernel_utime = kernel_utime;
  s.recv_s = mono_now();
  s.source_id = pose_msg.source_id;
  for (int i = 0; i < 3; ++i) s.position[i] = pose_msg.position[i];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) s.cov[3 * r + c] = pose_msg.position_cov[r][c];
  if (poses.push(s)) {
    ++accepted;
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t w = ::write(pose_fd, &one, sizeof one);
  } else {
    ++ring_full;
  }
}

void Daemon::Impl::on_target_c(const lcm_recv_buf_t* rb, const char*, void* self) {
  static_cast<Impl*>(self)->on_target(rb->data, rb->data_size);
}

// A joint target on our own channel: ours (looped back), or another commander's. Another one
// seen while we listen at start-up, or one older than us (smaller id; 0: not a tandemd), makes us
// yield for good; a newer one is counted (it yields to us as soon as it sees our targets).
void Daemon::Impl::on_target(const void* data, std::size_t size) {
  if (decode_into(data, size, target_msg) != DecodeStatus::ok || target_msg.commander_id == commander_id) return;
  ++foreign_targets;
  if (yielded) return;
  const bool listening = wall_us() < listen_until_us;
  if (listening || target_msg.commander_id < commander_id) {
    yielded = true;
    last_event = "yielded: another commander (id " + std::to_string(target_msg.commander_id) + ") publishes on " +
                 cfg.channel_target + "; no targets from this daemon until it is restarted";
    std::fprintf(stderr, "tandemd: %s\n", last_event.c_str());
  } else if (foreign_targets == 1) {
    last_event = "a newer commander (id " + std::to_string(target_msg.commander_id) + ") appeared on " +
                 cfg.channel_target + "; it must yield to this one";
    std::fprintf(stderr, "tandemd: %s\n", last_event.c_str());
  }
}

void Daemon::Impl::publish_target(const TargetSample& t) {
  if (yielded || wall_us() < listen_until_us) {  // another commander, or still listening
    ++targets_withheld;
    return;
  }
  tandem::joint_target_t m;
  m.utime = t.utime;
  m.seq = t.seq;
  m.pose_seq = t.pose_seq;
  m.pose_utime = t.pose_utime;
  m.task_id = t.task_id;
  m.mode = t.mode;
  for (int i = 0; i < kYumiJoints; ++i) {
    m.position[i] = t.position[i];
    m.velocity[i] = t.velocity[i];
    m.sigma[i] = t.sigma[i];
    m.limit_flags[i] = t.limit_flags[i];
  }
  m.valid = 1;
  m.commander_id = commander_id;
  const int n = m.encode(tx.data(), 0, static_cast<int>(tx.size()));
  if (n > 0 && lcm.publish(cfg.channel_target, tx.data(), static_cast<unsigned>(n)) == 0) ++published;
  const std::int64_t sent = wall_us();
  h_publish.add(static_cast<double>(sent - t.utime));
  if (t.answers_kernel_utime > 0) h_total.add(static_cast<double>(sent - t.answers_kernel_utime));
}

void Daemon::Impl::publish_status(const LoopReport& r) {
  const std::int64_t now = wall_us();
  tandem::daemon_status_t s;
  s.utime = now;
  s.seq = status_seq;
  s.state = static_cast<std::int8_t>(1 + r.mode);  // 1 waiting, 2 tracking, 3 predict-only, 4 lost
  s.state_name = to_string(static_cast<Mode>(r.mode));
  if (task == kAutoTask && r.belief.decision < 0 && r.belief.progress > 0.0)
    s.state_name = "recognising the task (the robot waits or holds)";
  if (yielded) {
    s.state = 6;
    s.state_name = "yielded (another commander on " + cfg.channel_target + ")";
  }
  s.message = last_event;
  s.realtime_scheduling = rt_ok;
  s.memory_locked = lock_ok;
  s.cycles = r.loop.cycles;
  s.overruns = r.overruns;
  s.targets_published = published;
  s.targets_held = r.loop.targets_held;
  s.poses_received = received;
  s.poses_accepted = accepted;
  s.rejected_undecodable = undecodable;
  s.rejected_fingerprint = fingerprint;
  s.rejected_nonfinite = nonfinite;
  s.rejected_covariance = covariance;
  s.rejected_quaternion = quaternion;
  s.rejected_stale = stale;
  s.rejected_future = future;
  s.rejected_out_of_order = out_of_order;
  s.poses_dropped = ring_full;
  s.poses_superseded = r.loop.superseded_poses + r.flooded;
  s.limit_position = r.limit_position;
  s.limit_velocity = r.limit_velocity;
  s.limit_acceleration = r.limit_acceleration;
  s.limit_workspace = r.limit_workspace;
  s.limit_nonfinite = r.limit_nonfinite;
  s.filter_failures = r.loop.filter_failures;
  s.poses_gated = r.loop.gated_poses;
  s.reacquisitions = r.loop.reacquisitions;
  s.poses_slipped = r.loop.phase_slips;
  s.commander_id = commander_id;
  s.foreign_targets = foreign_targets;
  s.targets_withheld = targets_withheld;
  s.step_us_p50 = r.step.p50;
  s.step_us_p99 = r.step.p99;
  s.step_us_max = r.step.max;
  s.period_us_p50 = r.period.p50;
  s.period_us_p99 = r.period.p99;
  s.period_us_max = r.period.max;
  lcm.publish(cfg.channel_status, &s);

  if (task == kAutoTask) {
    publish_belief(r.belief, now);
    return;
  }
  tandem::task_belief_t b;
  b.utime = now;
  b.seq = status_seq++;
  b.num_tasks = static_cast<std::int32_t>(bundle.tasks.size());
  for (std::size_t i = 0; i < bundle.tasks.size(); ++i) {
    b.task_names.push_back(bundle.tasks[i].label);
    const double p = static_cast<int>(i) == task ? 1.0 : 0.0;  // fixed by configuration
    b.probability.push_back(p);
    b.normalised.push_back(p);
  }
  b.decision = task;
  b.decision_name = bundle.tasks[static_cast<std::size_t>(task)].label;
  b.observed_fraction = 1.0;
  lcm.publish(cfg.channel_belief, &b);
}

// task_belief_t from the recogniser's state (--task auto).
void Daemon::Impl::publish_belief(const TaskBelief& t, std::int64_t now) {
  tandem::task_belief_t b;
  b.utime = now;
  b.seq = status_seq++;
  b.num_tasks = t.tasks;
  for (int i = 0; i < t.tasks; ++i) {
    b.task_names.push_back(bundle.tasks[static_cast<std::size_t>(i)].label);
    b.probability.push_back(t.probability[i]);
    b.normalised.push_back(t.normalised[i]);
  }
  b.decision = t.decision;
  b.decision_name = t.decision >= 0 ? bundle.tasks[static_cast<std::size_t>(t.decision)].label : "unknown";
  b.observed_fraction = t.progress;
  if (t.changes != belief_changes) {
    belief_changes = t.changes;
    last_event = "task decision: " + b.decision_name;
  }
  lcm.publish(cfg.channel_belief, &b);
}

void Daemon::Impl::drain_targets() {
  TargetSample t;
  while (targets.pop(t)) publish_target(t);
  // A preview after the targets it continues (the loop puts it after pushing its target).
  if (previews.take(preview_out)) publish_preview(preview_out);
}

// joint_preview_t from the loop's PreviewSample; not while this daemon withholds its targets.
void Daemon::Impl::publish_preview(const runtime::PreviewSample& p) {
  if (yielded || wall_us() < listen_until_us || p.points != preview_msg.points) return;
  preview_msg.utime = wall_us();
  preview_msg.seq = previews_published;
  preview_msg.target_seq = p.target_seq;
  preview_msg.task_id = p.task_id;
  preview_msg.mode = p.mode;
  preview_msg.period_s = p.period_s;
  for (int j = 0; j < p.points; ++j)
    for (int i = 0; i < kYumiJoints; ++i) {
      const auto js = static_cast<std::size_t>(j), is = static_cast<std::size_t>(i);
      preview_msg.position[js][is] = p.position[j][i];
      preview_msg.sigma[js][is] = p.sigma[j][i];
      preview_msg.limit_flags[js][is] = p.limit_flags[j][i];
    }
  preview_msg.commander_id = commander_id;
  const int n = preview_msg.encode(preview_tx.data(), 0, static_cast<int>(preview_tx.size()));
  if (n > 0 && lcm.publish(cfg.channel_preview, preview_tx.data(), static_cast<unsigned>(n)) == 0) ++previews_published;
}

void Daemon::Impl::io_thread() {
  listen_until_us = wall_us() + static_cast<std::int64_t>(cfg.commander_listen_s * 1e6);
  pollfd fds[2];
  fds[0].fd = lcm.getFileno();
  fds[0].events = POLLIN;
  fds[1].fd = wake_fd;
  fds[1].events = POLLIN;
  LoopReport r;
  while (!loop_done.load(std::memory_order_acquire)) {
    fds[0].revents = fds[1].revents = 0;
    const int k = ::poll(fds, 2, 10);
    if (k > 0 && (fds[0].revents & POLLIN)) lcm.handle();
    if (k > 0 && (fds[1].revents & POLLIN)) {
      std::uint64_t v;
      [[maybe_unused]] const ssize_t got = ::read(wake_fd, &v, sizeof v);
    }
    drain_targets();
    if (reports.take(r)) publish_status(r);
  }
  drain_targets();
  if (reports.take(r)) publish_status(r);
}

}  // namespace tandem::transport

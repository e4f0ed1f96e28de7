#pragma once
// Private to libtandem: the two-thread pair scheduler of moments() (pair_scheduler.cpp). The
// general covariance pairs are posted to the workspace's worker thread before the mean part;
// afterwards the caller claims pairs from the same counter, and completes any pair the worker
// holds but has not finished, so that it never waits for a descheduled worker.
#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <memory>

#include "tandem/filter/moment_matching.hpp"
#include "tandem/filter/worker_thread.hpp"
#include "tandem/gp/gp_model.hpp"

namespace tandem::filter::detail {

// The two-thread state of a workspace. A call with a worker copies Σ and ν into one of two
// input buffers and posts that buffer to the worker; the worker writes its results into
// val/tr/ok and marks pair k done with the call's generation. A worker descheduled inside a
// pair may finish it after the call returned (the caller completed that pair itself), so the
// buffer it reads must not be rewritten: the next call takes the other buffer while the last
// job this workspace saw started has not finished (the worker runs one job at a time, so at
// most one buffer is ever in use by it).
struct PairHandover {
  struct Inputs {
    Eigen::MatrixXd Sig;
    Eigen::MatrixXd nu;
    std::atomic<int> next{0};  // the pair counter both threads claim from
    const gp::GpModel* model = nullptr;
    std::uint64_t gen = 0;
    PairHandover* h = nullptr;
    void (*hook)(void*) = nullptr;  // MomentProbe::worker_hook
    void* hook_ctx = nullptr;
  };
  PairHandover(int n, int d, int units, PairScratch* worker_scratch)
      : val(units), tr(units), ok(units), done(new std::atomic<std::uint64_t>[static_cast<std::size_t>(units)]),
        taken(new std::atomic<std::uint64_t>[static_cast<std::size_t>(units)]), sc(worker_scratch) {
    for (Inputs& b : in) {
      b.Sig.resize(d, d);
      b.nu.resize(n, d);
      b.h = this;
    }
    for (int k = 0; k < units; ++k) {
      done[static_cast<std::size_t>(k)].store(0, std::memory_order_relaxed);
      taken[static_cast<std::size_t>(k)].store(0, std::memory_order_relaxed);
    }
  }
  Inputs in[2];
  Eigen::VectorXd val, tr;                         // the worker's result per pair index
  Eigen::Matrix<signed char, Eigen::Dynamic, 1> ok;
  std::unique_ptr<std::atomic<std::uint64_t>[]> done;  // generation whose pair k the worker finished
  std::unique_ptr<std::atomic<std::uint64_t>[]> taken;  // generation whose pair k the caller completed
  PairScratch* sc;                                 // the worker's scratch (ws.pair1)
  std::uint64_t gen = 0;                           // calls with a worker so far
  WorkerThread* started_worker = nullptr;          // the last job the worker started: ticket, buffer
  std::uint64_t started_ticket = 0;
  int started_buf = 0;
};

// One call's job on the worker: its input buffer (null when the call has no worker), the
// worker's ticket and the buffer's index.
struct PairJob {
  PairHandover::Inputs* in = nullptr;
  std::uint64_t ticket = 0;
  int buf = 0;
};

// Copies ws.Sig and ws.nu into an input buffer the worker is not using and posts the general
// covariance pairs to ws.worker (a worker, E > 1, no shared geometry).
PairJob start_pairs(const gp::GpModel& model, MomentWorkspace& ws);

// Every pair's result into ws.pair_ok, ws.pair_val and ws.pair_tr: all computed by the caller
// when !threaded, else claimed alongside the worker of `job` (start_pairs); fills ws.probe.
void complete_pairs(const gp::GpModel& model, MomentWorkspace& ws, bool threaded, const PairJob& job);

}  // namespace tandem::filter::detail

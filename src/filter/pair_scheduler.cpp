// The two-thread pair scheduler of moments() (pair_scheduler.hpp): the general covariance
// pairs split between the calling thread and the workspace's worker thread. Each pair is
// computed by the same code (moment_pairs.hpp) from the same inputs whichever thread takes it.
#include "pair_scheduler.hpp"

#include <atomic>
#include <chrono>
#include <cstdint>

#include "moment_pairs.hpp"
#include "tandem/filter/moment_matching.hpp"
#include "tandem/filter/worker_thread.hpp"

namespace tandem::filter {

void MomentWorkspace::settle() {
  auto& h = *handover;
  if (h.started_worker != nullptr) h.started_worker->wait_finished(h.started_ticket);
}

namespace detail {

namespace {

// The worker's part: claim pairs from the buffer's counter until none is left, each into the
// worker's own slot, marked done with the call's generation; a pair the caller has meanwhile
// completed itself is dropped. It reads only the buffer, the model and its scratch (see
// PairHandover).
void worker_pairs(void* p) {
  auto& in = *static_cast<detail::PairHandover::Inputs*>(p);
  auto& h = *in.h;
  const gp::GpModel& model = *in.model;
  const int E = model.e(), npairs = E * (E + 1) / 2;
  for (int k = in.next.fetch_add(1, std::memory_order_relaxed); k < npairs;
       k = in.next.fetch_add(1, std::memory_order_relaxed)) {
    if (in.hook != nullptr) in.hook(in.hook_ctx);
    int a = 0, b = 0;
    pair_of_index(k, E, &a, &b);
    // Dropped as soon as the caller has completed this pair itself (it no longer needs it).
    const std::atomic<std::uint64_t>& tk = h.taken[static_cast<std::size_t>(k)];
    if (compute_pair(model, in.Sig, in.nu, *h.sc, a, b, &h.val(k), &h.tr(k), &h.ok(k),
                         [&] { return tk.load(std::memory_order_relaxed) == in.gen; }))
      h.done[static_cast<std::size_t>(k)].store(in.gen, std::memory_order_release);
  }
}

// Pair (a, b)'s result into the workspace's result slots (pair_ok; pair_val and, for a = b,
// pair_tr when B_ab was PD), whichever thread computed it.
void store_pair(MomentWorkspace& ws, int a, int b, double val, double tr, signed char ok) {
  ws.pair_ok(a, b) = ok;
  if (ok) {
    ws.pair_val(a, b) = val;
    if (a == b) ws.pair_tr(a) = tr;
  }
}

// The caller's pair k into the workspace's result slots.
template <class Stop = kernels::NoStop>
bool caller_pair(const gp::GpModel& model, MomentWorkspace& ws, int k, Stop stop = {}) {
  int a = 0, b = 0;
  pair_of_index(k, model.e(), &a, &b);
  double val = 0.0, tr = 0.0;
  signed char ok = 0;
  if (!compute_pair(model, ws.Sig, ws.nu, ws.pair0, a, b, &val, &tr, &ok, stop)) return false;
  store_pair(ws, a, b, val, tr, ok);
  return true;
}

}  // namespace

PairJob start_pairs(const gp::GpModel& model, MomentWorkspace& ws) {
  auto& H = *ws.handover;
  int buf = 0;
  if (H.started_worker != nullptr && !H.started_worker->finished(H.started_ticket)) buf = 1 - H.started_buf;
  PairHandover::Inputs* const in = &H.in[buf];
  in->Sig = ws.Sig;
  in->nu = ws.nu;
  in->model = &model;
  in->gen = ++H.gen;
  in->hook = ws.probe != nullptr ? ws.probe->worker_hook : nullptr;
  in->hook_ctx = ws.probe != nullptr ? ws.probe->worker_hook_ctx : nullptr;
  in->next.store(0, std::memory_order_relaxed);  // published by post()
  ws.mine.setZero();
  const std::uint64_t ticket = ws.worker->post(&worker_pairs, in);
  return {in, ticket, buf};
}

void complete_pairs(const gp::GpModel& model, MomentWorkspace& ws, bool threaded, const PairJob& job) {
  const int E = model.e(), npairs = E * (E + 1) / 2;
  auto& H = *ws.handover;
  PairHandover::Inputs* const in = job.in;
  const std::uint64_t ticket = job.ticket;
  const int buf = job.buf;
  int own = 0, from_worker = 0, redundant = 0;
  bool revoked = false;
  if (!threaded) {
    for (int k = 0; k < npairs; ++k) caller_pair(model, ws, k);
    own = npairs;
  } else {
    for (int k = in->next.fetch_add(1, std::memory_order_relaxed); k < npairs;
         k = in->next.fetch_add(1, std::memory_order_relaxed)) {
      caller_pair(model, ws, k);
      ws.mine(k) = 1;
      ++own;
    }
    const auto t0 = ws.probe != nullptr ? std::chrono::steady_clock::now() : std::chrono::steady_clock::time_point{};
    if (ws.worker->revoke(ticket)) {
      revoked = true;  // the worker never started: every pair was claimed by the caller
    } else {
      H.started_worker = ws.worker;
      H.started_ticket = ticket;
      H.started_buf = buf;
      // Pairs the worker claimed: its result if it is in, else the caller's own, computed
      // until the worker's result arrives (never waiting for a descheduled worker).
      const std::uint64_t gen = in->gen;
      for (int k = 0; k < npairs; ++k) {
        if (ws.mine(k)) continue;
        const std::atomic<std::uint64_t>& dk = H.done[static_cast<std::size_t>(k)];
        if (dk.load(std::memory_order_acquire) != gen &&
            caller_pair(model, ws, k, [&] { return dk.load(std::memory_order_acquire) == gen; })) {
          H.taken[static_cast<std::size_t>(k)].store(gen, std::memory_order_relaxed);  // the worker may drop it
          ++own;
          ++redundant;
          continue;
        }
        int a = 0, b = 0;
        pair_of_index(k, E, &a, &b);
        store_pair(ws, a, b, H.val(k), H.tr(k), H.ok(k));
        ++from_worker;
      }
    }
    if (ws.probe != nullptr)
      ws.probe->finish_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  }
  if (ws.probe != nullptr) {
    ws.probe->caller_units = own;
    ws.probe->worker_units = from_worker;
    ws.probe->redundant_units = redundant;
    ws.probe->revoked = revoked;
    if (!threaded) ws.probe->finish_us = 0.0;
  }
}

}  // namespace detail

}  // namespace tandem::filter

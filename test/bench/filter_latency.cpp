// Per-call latency of the GP-ADF step (p50 / p99 / max over many calls) and its floor on this
// machine, measured in the same run (docs/filter-performance.md):
//   floor = (number of Q entries the step needs) × (cost of one vectorised exp)
//         + (the rank-D exponent products at the measured GEMM rate),
// with E(E+1)/2 output pairs per GP and the E diagonal pairs counted as N(N+1)/2 entries
// (symmetric). Optionally writes the model, the inputs and tandem's outputs of one step as JSON
// for the NumPy comparison (test/bench/numpy_step.py), and the results as JSON.
//
// Usage: tandem_filter_latency [--calls 100000] [--D 7 --F 3 --N 100] [--json results.json]
//                              [--dump case.json] [--variants all|thr1|thr2] [--probe] [--beliefs]
// --probe: the two-thread variants also record, per step, how the caller and the worker split
// the output pairs and how long the caller waited for the worker (filter::MomentProbe), and
// print that for all steps and for the slowest 1 % (measuring adds a few clock reads per step).
// --variants thr1 / thr2: only the one-thread / the two-thread run (any value but all and thr2
// means thr1, as the former name dyn1 does).
// --beliefs: the one-thread step also from hostile beliefs (far from the data, tiny and huge
// covariances) beside the normal one, with their p50 and p99 as ratios to it.
#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "bench_models.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/vexp.hpp"

using namespace tandem;
using clk = std::chrono::steady_clock;

namespace {

struct Stats {
  std::string name;
  double p50 = 0, p99 = 0, max = 0, mean = 0;  // µs
};

// Per-step record of the two-thread split (--probe): MomentProbe of the f and the h call.
struct StepProbe {
  double us;
  long k;  // call index (k % 100 == 0: the first timed step after the harness's idle pause)
  filter::MomentProbe f, h;
};

// What the slowest 1 % of steps have in common (--probe): the caller's waits for the worker,
// which thread did the output pairs, in bins of step time.
void print_probe(const char* name, std::vector<StepProbe> r) {
  std::sort(r.begin(), r.end(), [](const StepProbe& a, const StepProbe& b) { return a.us < b.us; });
  const size_t n = r.size(), tail = n / 100;
  auto summary = [&](const char* label, size_t lo, size_t hi) {
    if (hi <= lo) return;
    double wait = 0, wmax = 0, wu = 0, cu = 0, us = 0;
    long none = 0, waited = 0, after_idle = 0, revoked = 0, redundant = 0;
    for (size_t k = lo; k < hi; ++k) {
      const auto& p = r[k];
      const double w = p.f.finish_us + p.h.finish_us;
      wait += w, wmax = std::max(wmax, w), us += p.us;
      wu += p.f.worker_units + p.h.worker_units, cu += p.f.caller_units + p.h.caller_units;
      none += p.f.worker_units + p.h.worker_units == 0;
      waited += w > 5.0;
      after_idle += p.k % 100 < 2;
      revoked += p.f.revoked + p.h.revoked;
      redundant += p.f.redundant_units + p.h.redundant_units;
    }
    const double m = double(hi - lo);
    std::printf("  %-26s %7zu steps  step %7.1f µs  wait mean %6.1f max %8.1f µs  wait>5µs %5.1f %%  "
                "pairs caller/worker %5.1f/%5.1f  worker none %5.1f %%  after idle %5.1f %%  revoked %.2f  redundant %.2f\n",
                label, hi - lo, us / m, wait / m, wmax, 100.0 * waited / m, cu / m, wu / m, 100.0 * none / m,
                100.0 * after_idle / m, revoked / m, redundant / m);
  };
  std::printf("probe, %s (per step, f + h: 'wait' = time from the caller's last claimed pair to all pairs in,\n"
              "  'revoked' = jobs the worker never started, 'redundant' = pairs the worker held that the caller completed):\n",
              name);
  summary("all steps", 0, n);
  summary("fastest 99 %", 0, n - tail);
  summary("slowest 1 %", n - tail, n);
  // the slowest 1 % in bins of step time
  if (tail == 0) return;
  const double lo = r[n - tail].us;
  const double edges[] = {0, 10, 20, 40, 80, 160, 320, 1e300};
  for (int b = 0; b + 1 < int(sizeof edges / sizeof *edges); ++b) {
    size_t i0 = n - tail, i1 = n - tail;
    while (i0 < n && r[i0].us < lo + edges[b]) ++i0;
    i1 = i0;
    while (i1 < n && r[i1].us < lo + edges[b + 1]) ++i1;
    char label[64];
    std::snprintf(label, sizeof label, "  p99 + [%g, %g) µs", edges[b], edges[b + 1] > 1e299 ? 1e9 : edges[b + 1]);
    summary(label, i0, i1);
  }
}

// The belief m0 + t·1 whose nearest training input of f sits at the kernel exponent `e` (with a
// vanishing covariance): −½ min_i Σ_d (m_d − x_id)² / ℓ_0d² = e. At e ≈ −720 the kernel values
// are subnormal (below 2.2e-308), as for a person far from every demonstration.
Eigen::VectorXd far_mean(const bench::FilterCase& c, double e) {
  const gp::GpModel& g = *c.f;
  const Eigen::ArrayXd inv_l2 = (-2.0 * g.hyper().log_ell.row(0).transpose().array()).exp();
  auto exponent = [&](double t) {
    double best = -1e300;
    for (Eigen::Index i = 0; i < g.n(); ++i) {
      const Eigen::ArrayXd d = (c.m0.array() + t) - g.inputs().row(i).transpose().array();
      best = std::max(best, -0.5 * (d.square() * inv_l2).sum());
    }
    return best;
  };
  double lo = 0.0, hi = 1.0;
  while (exponent(hi) > e) hi *= 2.0;
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    (exponent(mid) > e ? lo : hi) = mid;
  }
  return (c.m0.array() + hi).matrix();
}

Stats run_variant(const bench::FilterCase& c, int threads, long calls, const char* name, bool probe = false) {
  filter::GpAdfWorkspace ws(*c.model, threads);
  std::vector<StepProbe> pr(probe ? static_cast<size_t>(calls) : 0);
  filter::MomentProbe pf, ph;
  Eigen::VectorXd m = c.m0;
  Eigen::MatrixXd P = c.P0;
  std::vector<double> t(static_cast<size_t>(calls));
  long bad = 0;
  for (int k = 0; k < 2000; ++k) {  // warm-up
    if (k % 100 == 0) m = c.m0, P = c.P0;
    filter::step(*c.model, ws, m, P, c.pis.col(k % 16), c.Spi);
  }
  for (long k = 0; k < calls; ++k) {
    if (k % 100 == 0) m = c.m0, P = c.P0;  // keep the belief varied but bounded
    if (k % 100 == 0 && k > 0) {
      // Idle 5 ms every 100 calls (untimed), then two untimed steps to re-warm: under SCHED_FIFO
      // this keeps the busy share below the kernel's real-time limit (95 %), which would
      // otherwise stall the process for ~50 ms once a second and show up as the maximum.
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      for (int w = 0; w < 2; ++w) filter::step(*c.model, ws, m, P, c.pis.col(w), c.Spi);
      m = c.m0, P = c.P0;
    }
    if (probe) ws.wf.probe = &pf, ws.wh.probe = &ph;
    const auto t0 = clk::now();
    const auto r = filter::step(*c.model, ws, m, P, c.pis.col(k % 16), c.Spi);
    const auto t1 = clk::now();
    t[static_cast<size_t>(k)] = std::chrono::duration<double, std::micro>(t1 - t0).count();
    if (probe) {
      pr[static_cast<size_t>(k)] = {t[static_cast<size_t>(k)], k, pf, ph};
      ws.wf.probe = ws.wh.probe = nullptr;
    }
    if (!r.ok()) ++bad;
  }
  if (bad) std::fprintf(stderr, "warning: %ld of %ld steps did not return ok\n", bad, calls);
  if (probe) print_probe(name, pr);
  Stats s;
  s.name = name;
  double sum = 0;
  for (double x : t) sum += x;
  s.mean = sum / calls;
  std::sort(t.begin(), t.end());
  s.p50 = t[static_cast<size_t>(calls / 2)];
  s.p99 = t[static_cast<size_t>(calls * 99 / 100)];
  s.max = t.back();
  return s;
}

// ns per double of tandem::filter::vexp on an L1-resident array of exponents in [−30, 0].
double measure_exp_ns() {
  std::vector<double> x(1024), y(1024);  // 16 KB: L1-resident
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-30.0, 0.0);
  for (double& v : x) v = u(rng);
  double best = 1e9;
  for (int rep = 0; rep < 7; ++rep) {
    const int iters = 8000;
    const auto t0 = clk::now();
    for (int k = 0; k < iters; ++k) {
      filter::vexp(x.data(), y.data(), static_cast<long>(x.size()));
      x[k % 1024] = y[(k * 7) % 1024] - 30.0;  // a dependency so nothing is hoisted
    }
    const auto t1 = clk::now();
    best = std::min(best, std::chrono::duration<double, std::nano>(t1 - t0).count() / (double(iters) * 1024));
  }
  return best;
}

// ns per output entry of the N×D · D×N product (Eigen GEMM), best of several runs.
double measure_gemm_ns_per_entry(int N, int D) {
  std::mt19937_64 rng(4);
  const Eigen::MatrixXd A = bench::randn(N, D, rng), B = bench::randn(D, N, rng);
  Eigen::MatrixXd C(N, N);
  double best = 1e9;
  for (int rep = 0; rep < 7; ++rep) {
    const int iters = 2000;
    const auto t0 = clk::now();
    for (int k = 0; k < iters; ++k) {
      C.noalias() = A * B;
      const_cast<double&>(A(k % N, 0)) += 1e-300 * C(0, 0);
    }
    const auto t1 = clk::now();
    best = std::min(best, std::chrono::duration<double, std::nano>(t1 - t0).count() / (double(iters) * N * N));
  }
  return best;
}

double pair_entries(int E, int N) {
  return 0.5 * E * (E - 1) * double(N) * N + E * 0.5 * double(N) * (N + 1);
}

nlohmann::json mat(const Eigen::MatrixXd& A) {  // row-major nested arrays
  nlohmann::json j = nlohmann::json::array();
  for (Eigen::Index r = 0; r < A.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < A.cols(); ++c) row.push_back(A(r, c));
    j.push_back(row);
  }
  return j;
}

nlohmann::json gp_json(const gp::GpModel& g) {
  nlohmann::json j;
  j["X"] = mat(g.inputs());
  j["beta"] = mat(g.beta());
  j["iK"] = nlohmann::json::array();
  for (int a = 0; a < g.e(); ++a) j["iK"].push_back(mat(g.inv_gram(a)));
  j["log_ell"] = mat(g.hyper().log_ell);
  j["log_sf"] = mat(g.hyper().log_sf);
  j["log_sn"] = mat(g.hyper().log_sn);
  j["mean"] = mat(g.mean());
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  long calls = 100000;
  int D = 7, F = 3, N = 100;
  std::string json_out, dump_out, variants = "all";
  bool probe = false, beliefs = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "missing value after %s\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--calls") calls = std::stol(next());
    else if (a == "--D") D = std::stoi(next());
    else if (a == "--F") F = std::stoi(next());
    else if (a == "--N") N = std::stoi(next());
    else if (a == "--json") json_out = next();
    else if (a == "--dump") dump_out = next();
    else if (a == "--variants") variants = next();
    else if (a == "--probe") probe = true;
    else if (a == "--beliefs") beliefs = true;
    else {
      std::fprintf(stderr, "usage: %s [--calls n] [--D d --F f --N n] [--json file] [--dump file] [--variants all|thr1|thr2] [--probe] [--beliefs]\n", argv[0]);
      return 2;
    }
  }
  if (calls < 100) calls = 100;
  const bench::FilterCase c = bench::make_case(D, F, N);

  // ---- floor ----
  const double exp_ns = measure_exp_ns();
  const double gemm_ns = measure_gemm_ns_per_entry(N, D);
  const double entries = pair_entries(D, N) + pair_entries(F, N);
  const double floor_us = entries * (exp_ns + gemm_ns) * 1e-3;

  // ---- latency ----
  std::vector<Stats> res;
  if (variants != "thr2") res.push_back(run_variant(c, 1, calls, "1 thread"));
  if (variants == "all" || variants == "thr2") res.push_back(run_variant(c, 2, calls, "2 threads", probe));
  // ---- the same step from hostile beliefs (issue 17: the cost must not depend on the data) ----
  std::vector<Stats> hostile;
  if (beliefs) {
    const int Dm = static_cast<int>(c.m0.size());
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(Dm, Dm);
    struct Belief {
      const char* name;
      Eigen::VectorXd m;
      Eigen::MatrixXd P;
    };
    const Belief cases[] = {
        {"normal", c.m0, c.P0},
        {"far from the data", far_mean(c, -720.0), c.P0},
        {"far, tiny covariance", far_mean(c, -720.0), 1e-10 * I},
        {"huge covariance", c.m0, 1e4 * I},
        {"tiny covariance", c.m0, 1e-12 * I},
    };
    for (const Belief& b : cases) {
      bench::FilterCase bc = c;
      bc.m0 = b.m;
      bc.P0 = b.P;
      hostile.push_back(run_variant(bc, 1, calls, b.name));
    }
  }

  std::printf("GP-ADF step latency, (D, F, N) = (%d, %d, %d), %ld calls each, SIMD %s\n", D, F, N, calls,
              filter::simd_isa());
  std::printf("%-24s %9s %9s %9s %9s %12s\n", "variant", "p50 µs", "p99 µs", "max µs", "mean µs", "p50 / floor");
  for (const auto& s : res)
    std::printf("%-24s %9.1f %9.1f %9.1f %9.1f %12.2f\n", s.name.c_str(), s.p50, s.p99, s.max, s.mean,
                s.p50 / floor_us);
  std::printf("floor: %.0f Q entries (f: %.0f, h: %.0f) x (exp %.3f ns + rank-%d exponent %.3f ns) = %.1f µs\n",
              entries, pair_entries(D, N), pair_entries(F, N), exp_ns, D, gemm_ns, floor_us);
  std::printf("       (exp: tandem::filter::vexp per double; exponent: Eigen %dx%d*%dx%d GEMM per output entry)\n",
              N, D, D, N);
  if (!hostile.empty()) {
    std::printf("\nstep from hostile beliefs, 1 thread (far: the nearest training input at kernel exponent -720):\n");
    std::printf("%-24s %9s %9s %9s %12s %12s\n", "belief", "p50 µs", "p99 µs", "max µs", "p50 / normal",
                "p99 / normal");
    for (const auto& s : hostile)
      std::printf("%-24s %9.1f %9.1f %9.1f %12.2f %12.2f\n", s.name.c_str(), s.p50, s.p99, s.max,
                  s.p50 / hostile[0].p50, s.p99 / hostile[0].p99);
  }

  if (!json_out.empty()) {
    nlohmann::json j;
    j["D"] = D, j["F"] = F, j["N"] = N, j["calls"] = calls, j["simd"] = filter::simd_isa();
    j["floor_us"] = floor_us, j["exp_ns"] = exp_ns, j["gemm_ns_per_entry"] = gemm_ns, j["entries"] = entries;
    for (const auto& s : res)
      j["variants"].push_back({{"name", s.name}, {"p50_us", s.p50}, {"p99_us", s.p99}, {"max_us", s.max},
                               {"mean_us", s.mean}, {"p50_over_floor", s.p50 / floor_us}});
    for (const auto& s : hostile)
      j["beliefs"].push_back({{"name", s.name}, {"p50_us", s.p50}, {"p99_us", s.p99}, {"max_us", s.max},
                              {"p50_over_normal", s.p50 / hostile[0].p50}, {"p99_over_normal", s.p99 / hostile[0].p99}});
    std::ofstream(json_out) << j.dump(1) << "\n";
  }
  if (!dump_out.empty()) {
    filter::GpAdfWorkspace ws(*c.model);
    Eigen::VectorXd m = c.m0;
    Eigen::MatrixXd P = c.P0;
    const auto r = filter::step(*c.model, ws, m, P, c.pis.col(0), c.Spi);
    nlohmann::json j;
    j["D"] = D, j["F"] = F, j["N"] = N, j["delta_targets"] = true;
    j["f"] = gp_json(*c.f);
    j["h"] = gp_json(*c.h);
    j["m"] = mat(c.m0), j["P"] = mat(c.P0), j["pi"] = mat(c.pis.col(0)), j["Sigma_pi"] = mat(c.Spi);
    j["out"] = {{"ok", r.ok()},       {"m", mat(m)},         {"P", mat(P)},         {"log_likelihood", r.log_likelihood},
                {"Mf", mat(ws.Mf)},   {"Vf", mat(ws.Vf)},    {"Cf", mat(ws.Cf)},    {"mh", mat(ws.mh)},
                {"Sh", mat(ws.Sh)},   {"Cxh", mat(ws.Cxh)}};
    j["tandem_p50_us"] = res[0].p50;
    for (const auto& s : res) j["tandem"][s.name] = {{"p50_us", s.p50}, {"p99_us", s.p99}};
    std::ofstream(dump_out) << j.dump() << "\n";
  }
  return 0;
}

#!/usr/bin/env python3
"""Benchmark-only NumPy implementation of tandem's GP-ADF step (math-spec §5, §6), vectorised.

Reads the case written by `tandem_filter_latency --dump case.json` (the GP models with their
β and K̃⁻¹, the belief and the observation, and tandem's outputs of that step), recomputes the
step with NumPy, checks that it agrees with tandem (relative to each quantity's scale), times
it on the same inputs and prints the ratio to tandem's p50. NumPy is a benchmark-only
dependency: tandem itself never imports it.

Vectorisation: per GP, the means of all E outputs at once (batched solves), and the E(E+1)/2
output pairs a ≤ b of (MM4') stacked into one (pairs, N, N) exponent tensor (one batched
matmul, one exp, einsum reductions), the form PILCO-style NumPy code uses, restricted to a ≤ b.

Usage: numpy_step.py case.json [--repeats 2000] [--json out.json]
"""
import argparse
import json
import sys
import time

import numpy as np


def load_gp(j):
    g = {k: np.asarray(v, dtype=float) for k, v in j.items()}
    g["log_sf"] = g["log_sf"].ravel()
    g["log_sn"] = g["log_sn"].ravel()
    g["mean"] = g["mean"].ravel()
    E = g["beta"].shape[1]
    a, b = np.triu_indices(E)
    g["pa"], g["pb"] = a, b
    return g


def moments(g, mu, S):
    """M (E), V (E×E, with noise) and C = Cov[x, g(x)] (D×E) at x ~ N(mu, S)."""
    X, beta, iK = g["X"], g["beta"], g["iK"]
    N, D = X.shape
    E = beta.shape[1]
    S = 0.5 * (S + S.T)
    nu = X - mu  # N×D
    sf2 = np.exp(2.0 * g["log_sf"])
    il = np.exp(-g["log_ell"])  # E×D, Λ^{-1/2}
    eye = np.eye(D)
    # (MM1)–(MM3), all outputs at once
    A = eye + il[:, :, None] * S[None] * il[:, None, :]  # E×D×D
    L = np.linalg.cholesky(A)
    half_ld = np.log(np.diagonal(L, axis1=1, axis2=2)).sum(axis=1)
    Hm = il[:, :, None] * np.linalg.inv(A) * il[:, None, :]  # (Σ+Λ_a)^{-1}
    quad = np.einsum("nd,ade,ne->an", nu, Hm, nu)
    q = sf2[:, None] * np.exp(-half_ld[:, None] - 0.5 * quad)  # E×N
    bq = beta.T * q  # E×N
    Mc = bq.sum(axis=1)
    C = S @ np.einsum("ade,ne,an->da", Hm, nu, bq)  # D×E
    # (MM4')–(MM6), pairs a ≤ b stacked
    pa, pb = g["pa"], g["pb"]
    la, lb = il[pa] ** 2, il[pb] ** 2  # Λ^{-1}, P×D
    T = la + lb
    t = np.sqrt(T)
    h = la * lb / T
    wa, wb = la / t, lb / t
    B = eye + t[:, :, None] * S[None] * t[:, None, :]
    LB = np.linalg.cholesky(B)
    lp = 2.0 * (g["log_sf"][pa] + g["log_sf"][pb]) - np.log(np.diagonal(LB, axis1=1, axis2=2)).sum(axis=1)
    Bi = np.linalg.inv(B)
    H = h[:, :, None] * eye[None]
    G = H - wa[:, :, None] * Bi * wb[:, None, :]
    Ha = H + wa[:, :, None] * Bi * wa[:, None, :]
    Hb = H + wb[:, :, None] * Bi * wb[:, None, :]
    f = -0.5 * np.einsum("nd,pde,ne->pn", nu, Ha, nu)
    gg = -0.5 * np.einsum("nd,pde,ne->pn", nu, Hb, nu)
    Z = (nu @ G) @ nu.T  # P×N×N
    Z += f[:, :, None]
    Z += gg[:, None, :]
    np.minimum(Z, 0.0, out=Z)
    Z += lp[:, None, None]
    np.exp(Z, out=Z)  # Q^{ab}
    bqb = np.einsum("pi,pij,pj->p", beta.T[pa], Z, beta.T[pb])
    V = np.empty((E, E))
    V[pa, pb] = bqb
    V[pb, pa] = bqb
    V -= np.outer(Mc, Mc)
    diag = np.nonzero(pa == pb)[0]
    tr = np.einsum("aij,aji->a", iK, Z[diag])
    ev = np.maximum(sf2 - tr, 0.0)
    V[np.arange(E), np.arange(E)] += ev + np.exp(2.0 * g["log_sn"])
    return g["mean"] + Mc, V, C


def step(fg, hg, m, P, pi, Spi, delta=True):
    Mf, Vf, Cf = moments(fg, m, P)
    if delta:
        mp = m + Mf
        Pp = P + Vf + Cf + Cf.T
    else:
        mp, Pp = Mf, Vf
    Pp = 0.5 * (Pp + Pp.T)
    mh, Sh, Cxh = moments(hg, mp, Pp)
    S = Sh + Spi
    S = 0.5 * (S + S.T)
    L = np.linalg.cholesky(S)
    wr = np.linalg.solve(L, pi - mh)
    Bm = np.linalg.solve(L, Cxh.T)
    mk = mp + Bm.T @ wr
    Pk = Pp - Bm.T @ Bm
    Pk = 0.5 * (Pk + Pk.T)
    ll = -0.5 * wr @ wr - np.log(np.diag(L)).sum() - 0.5 * len(pi) * np.log(2.0 * np.pi)
    return mk, Pk, ll, (Mf, Vf, Cf, mh, Sh, Cxh)


def blas_info():
    try:
        from threadpoolctl import threadpool_info

        return "; ".join(f"{i.get('internal_api')} {i.get('version')} {i.get('architecture')} threads={i.get('num_threads')}"
                         for i in threadpool_info())
    except Exception:  # threadpoolctl is optional
        try:
            cfg = np.show_config(mode="dicts")
            b = cfg.get("Build Dependencies", {}).get("blas", {})
            return f"{b.get('name')} {b.get('version')} (threadpoolctl not installed)"
        except Exception:
            return "unknown"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("--repeats", type=int, default=2000)
    ap.add_argument("--json")
    args = ap.parse_args()
    with open(args.case) as fh:
        c = json.load(fh)
    fg, hg = load_gp(c["f"]), load_gp(c["h"])
    m = np.asarray(c["m"], float).ravel()
    P = np.asarray(c["P"], float)
    pi = np.asarray(c["pi"], float).ravel()
    Spi = np.asarray(c["Sigma_pi"], float)
    out = c["out"]

    mk, Pk, ll, inter = step(fg, hg, m, P, pi, Spi, c.get("delta_targets", True))
    ref = {"m": mk, "P": Pk, "Mf": inter[0], "Vf": inter[1], "Cf": inter[2], "mh": inter[3], "Sh": inter[4],
           "Cxh": inter[5]}
    worst = 0.0
    lines = []
    for k, v in ref.items():
        t = np.asarray(out[k], float).reshape(v.shape)
        err = np.max(np.abs(v - t)) / max(np.max(np.abs(t)), 1e-300)
        worst = max(worst, err)
        lines.append(f"{k} {err:.1e}")
    ll_err = abs(ll - out["log_likelihood"]) / max(abs(out["log_likelihood"]), 1.0)
    worst = max(worst, ll_err)
    print("NumPy vs tandem, max |diff| / max |tandem| per quantity: " + ", ".join(lines) + f", loglik {ll_err:.1e}")

    times = []
    for _ in range(min(50, args.repeats)):  # warm-up
        step(fg, hg, m, P, pi, Spi)
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        step(fg, hg, m, P, pi, Spi)
        times.append((time.perf_counter() - t0) * 1e6)
    times.sort()
    p50 = times[len(times) // 2]
    p99 = times[len(times) * 99 // 100]
    print(f"NumPy {np.__version__} ({blas_info()}): step p50 {p50:.0f} µs, p99 {p99:.0f} µs over {args.repeats} calls")
    # Issue 19's yardstick: NumPy's bare vectorised exp of as many doubles as the step has
    # exponent entries (pairs a <= b of (MM4'): N^2 per a < b, N(N+1)/2 per a = b, f's and h's),
    # on values in the range the step's exponents take, timed in the same run.
    entries = 0
    for g in (fg, hg):
        N, E = np.asarray(g["X"]).shape[0], np.asarray(g["log_sf"]).size
        entries += E * (E - 1) // 2 * N * N + E * N * (N + 1) // 2
    x = -30.0 * np.random.default_rng(1).random(entries)
    o = np.empty_like(x)
    for _ in range(50):
        np.exp(x, out=o)
    et = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        np.exp(x, out=o)
        et.append((time.perf_counter() - t0) * 1e6)
    et.sort()
    exp_p50 = et[len(et) // 2]
    print(f"NumPy bare exp of {entries} doubles: p50 {exp_p50:.0f} µs ({1e3 * exp_p50 / entries:.2f} ns per double)")
    res = {"numpy_version": np.__version__, "blas": blas_info(), "numpy_p50_us": p50, "numpy_p99_us": p99,
           "agreement_worst_rel": worst, "ratios": {}, "exp_entries": entries, "numpy_exp_p50_us": exp_p50,
           "step_over_numpy_exp": {}}
    for name, t in c.get("tandem", {}).items():
        r = p50 / t["p50_us"]
        res["ratios"][name] = r
        res["step_over_numpy_exp"][name] = t["p50_us"] / exp_p50
        print(f"  NumPy p50 / tandem p50 ({name}): {r:.1f}x; tandem p50 / NumPy's bare exp: {t['p50_us'] / exp_p50:.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1)
    if worst > 1e-9:
        print(f"DISAGREEMENT: worst relative difference {worst:.2e} > 1e-9", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""How noisy the novelty monitor's averages are on the training streams (docs/recognition.md
"Novelty", "The margin's independence assumption"), through the binaries as a user runs them.

`tandem recognize` of each stream with a model file writes, per sample, the moving average a_c of
r = NIS / nis_scale for every task c. Each sample's r is recovered from the average's recursion,
a_k = (1 − w) a_{k−1} + w r_k with w = 1 − exp(−Δt / τ) (τ = 0.5 s). For the stream's own task
and for the other tasks: r's mean and variance (χ²_F: F and 2F), its autocorrelation ρ_ℓ within
a stream (each stream demeaned), and the standard deviation of the average
√(var r · w / (2 − w) · (1 + 2 Σ_ℓ ρ_ℓ (1 − w)^ℓ)) beside the χ² formula's √(2F · w / (2 − w)),
the margin NoveltyMonitor uses. A stream's task is the part of its file name before the last
"_NN" (handover_mid_03 → handover_mid).

Usage: novelty-margin-check.py --model MODEL.json [--bin DIR] [--columns hand_x,hand_y,hand_z]
                               [--time-column t_s] [--lags 30] CSV...
"""
import argparse
import csv
import math
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TAU = 0.5  # NoveltyOptions::time_constant_s


def recovered_r(rows, task):
    """r_k of one task from the averages (k ≥ 2: the first update sets the average)."""
    t = [float(r["time_s"]) for r in rows]
    a = [float(r["novelty_" + task]) for r in rows]
    out = []
    for k in range(2, len(a)):
        w = 1.0 - math.exp(-(t[k] - t[k - 1]) / TAU)
        out.append((a[k] - (1.0 - w) * a[k - 1]) / w)
    return out, 1.0 - math.exp(-(t[-1] - t[0]) / (len(t) - 1) / TAU)


def summary(series, w, lags):
    values = [x for s in series for x in s]
    mean = sum(values) / len(values)
    var = sum((x - mean) ** 2 for x in values) / len(values)
    rho = []
    for lag in range(1, lags + 1):
        num = den = 0.0
        for s in series:
            m = sum(s) / len(s)
            num += sum((s[k] - m) * (s[k - lag] - m) for k in range(lag, len(s)))
            den += sum((x - m) ** 2 for x in s)
        rho.append(num / den if den > 0 else 0.0)
    factor = 1.0 + 2.0 * sum(rho[l - 1] * (1.0 - w) ** l for l in range(1, lags + 1))
    return mean, var, rho, factor, math.sqrt(var * w / (2.0 - w) * factor)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True)
    ap.add_argument("--bin", default=os.environ.get("TANDEM_BIN", os.path.join(ROOT, "install", "tandem", "bin")))
    ap.add_argument("--columns", default="hand_x,hand_y,hand_z")
    ap.add_argument("--time-column", default="t_s")
    ap.add_argument("--lags", type=int, default=30)
    ap.add_argument("csv", nargs="+")
    a = ap.parse_args()
    tandem = os.path.join(a.bin, "tandem")
    F = len(a.columns.split(","))
    own, other, tasks = [], [], None
    w = None
    with tempfile.TemporaryDirectory() as work:
        for path in a.csv:
            name = os.path.splitext(os.path.basename(path))[0]
            truth = re.sub(r"_\d+$", "", name)
            out = os.path.join(work, name + ".steps.csv")
            subprocess.run([tandem, "recognize", path, "--recognizer", a.model, "--columns", a.columns,
                            "--time-column", a.time_column, "-o", out], check=True, capture_output=True)
            rows = list(csv.DictReader(open(out)))
            tasks = [k[len("novelty_"):] for k in rows[0] if k.startswith("novelty_")]
            if not tasks:
                sys.exit("novelty-margin-check: %s has no novelty columns (a model file with a recognizer?)" % out)
            if truth not in tasks:
                sys.exit("novelty-margin-check: %s: task %s is not one of %s" % (path, truth, ", ".join(tasks)))
            for c in tasks:
                r, w = recovered_r(rows, c)
                (own if c == truth else other).append(r)
    chi2 = math.sqrt(2.0 * F * w / (2.0 - w))
    print("%d streams, F = %d, last-sample weight w = %.4f; the chi^2 formula's margin %.3f" % (len(a.csv), F, w, chi2))
    for label, series in (("own task", own), ("other tasks", other)):
        if not series:
            continue
        mean, var, rho, factor, sd = summary(series, w, a.lags)
        print("%-11s r mean %.2f, variance %.2f (chi^2_%d: %d, %d); autocorrelation at lags 1-3 %s; "
              "variance factor %.2f; sd of the average %.3f (%.2f x the formula)"
              % (label, mean, var, F, F, 2 * F, ", ".join("%.2f" % x for x in rho[:3]), factor, sd, sd / chi2))


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Tracker glitches through `tandem predict` (issue 17, docs/reliability.md "Glitches"): for each
held-out human CSV, the filtered joints of the clean run against runs with

  - a glitch of +A added to the first human coordinate once a second (one sample), and in
    bursts of 0.2 s once every 2 s (a marker swap), for A in 0.3, 1, 10, 1000 (the human's unit:
    metres for the hand-overs, tablet units for the letters);
  - a person who really moves: +0.5 on the first coordinate for good from 40 % of the motion
    (the re-acquisition time is from the jump to the first observation taken again);

and the share of clean samples gated. The human is written on the model's step grid (linear
interpolation of the CSV), so each glitch is exactly the samples named. Prints a Markdown table
(and --json FILE writes the numbers).

Usage: glitch-checks.py --tandem BIN --model M --columns H1,H2[,H3] --joints J1,J2,...
                        [--time-column t_s | --period S] [--task LABEL] [--label NAME] CSV...
"""
import argparse
import json
import math
import os
import shlex
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python_client"))
from tandem_client.analysis import interpolate  # noqa: E402
from tandem_client.plots import read_csv_columns  # noqa: E402

AMPLITUDES = (0.3, 1.0, 10.0, 1000.0)
GATED = 7  # filter::StepCode::gated in tandem predict's status column


def predict(a, human_csv, out_csv):
    cmd = [a.tandem, "predict", a.model, human_csv, "-o", out_csv, "--columns", a.columns, "--time-column", "t"]
    if a.task:
        cmd += ["--task", a.task]
    subprocess.run(cmd + shlex.split(a.predict_args), check=True, stdout=subprocess.DEVNULL)
    return read_csv_columns(out_csv)


def write_human(path, t, rows, cols):
    with open(path, "w") as f:
        f.write("t," + ",".join(cols) + "\n")
        for tk, r in zip(t, rows):
            f.write("%.9g," % tk + ",".join("%.12g" % v for v in r) + "\n")


def run_csv(a, path, d):
    cols = a.columns.split(",")
    src = read_csv_columns(path)
    n = len(src[cols[0]])
    ts = src[a.time_column] if a.time_column else None
    # The model's step grid: a first clean run on the CSV itself gives its times.
    first = os.path.join(d, "first.csv")
    cmd = [a.tandem, "predict", a.model, path, "-o", first, "--columns", a.columns]
    if a.time_column:
        cmd += ["--time-column", a.time_column]
    elif a.period:
        cmd += ["--period", str(a.period)]
    if a.task:
        cmd += ["--task", a.task]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    t = read_csv_columns(first)["time_s"]
    period = t[1] - t[0]
    if ts is None:
        ts = [k * (a.period or period) for k in range(n)]
    clean_rows = [[interpolate(ts, src[c], tk) for c in cols] for tk in t]
    clean_rows = [[v if v is not None else src[c][-1] for v, c in zip(r, cols)] for r in clean_rows]
    human = os.path.join(d, "human.csv")
    out = os.path.join(d, "out.csv")
    write_human(human, t, clean_rows, cols)
    clean = predict(a, human, out)
    joints = a.joints.split(",")
    res = {"steps": len(t), "period_s": period,
           "clean_gated": sum(1 for s in clean["status"] if s == GATED)}

    def deviation(rows):
        write_human(human, t, rows, cols)
        p = predict(a, human, out)
        dev = max(abs(p[j + "_mean"][k] - clean[j + "_mean"][k]) for j in joints for k in range(len(t)))
        return dev, sum(1 for s in p["status"] if s == GATED), p

    per_s = max(1, int(round(1.0 / period)))
    burst = max(1, int(round(0.2 / period)))
    for amp in AMPLITUDES:
        for pattern in ("once a second", "bursts of 0.2 s"):
            rows = [list(r) for r in clean_rows]
            hit = 0
            for k in range(len(t)):
                if pattern == "once a second":
                    on = k > 0 and k % per_s == per_s // 2
                else:
                    on = k > 0 and (k % (2 * per_s)) in range(per_s, per_s + burst)
                if on:
                    rows[k][0] += amp
                    hit += 1
            dev, gated, _ = deviation(rows)
            res["%g %s" % (amp, pattern)] = {"max_dev_rad": dev, "glitched": hit, "gated": gated}
    # A person who really moves 0.5 for good at 40 % of the motion.
    k0 = int(0.4 * len(t))
    rows = [list(r) for r in clean_rows]
    for k in range(k0, len(t)):
        rows[k][0] += 0.5
    _, gated, p = deviation(rows)
    taken = [k for k in range(k0, len(t)) if p["status"][k] == 0]
    res["jump 0.5"] = {"gated": gated, "reacquired_after_s": (taken[0] - k0) * period if taken else None}
    return res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tandem", required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--columns", required=True)
    ap.add_argument("--joints", required=True, help="the model's robot DoFs to compare, comma-separated")
    ap.add_argument("--time-column")
    ap.add_argument("--period", type=float, help="row period of CSVs without a time column [s] (default: the model's step)")
    ap.add_argument("--task")
    ap.add_argument("--predict-args", default="",
                    help="extra `tandem predict` flags of every run, clean and glitched, e.g. --gate-jump-factor 0")
    ap.add_argument("--label", default="")
    ap.add_argument("--json")
    ap.add_argument("csv", nargs="+")
    a = ap.parse_args()
    runs = []
    with tempfile.TemporaryDirectory() as d:
        for path in a.csv:
            runs.append(run_csv(a, path, d))
    steps = sum(r["steps"] for r in runs)
    clean_gated = sum(r["clean_gated"] for r in runs)
    print("%s: %d held-out motions, %d steps; clean data gated %d (%.2f %%)"
          % (a.label, len(runs), steps, clean_gated, 100.0 * clean_gated / steps))
    print("| glitch | pattern | largest joint deviation from the clean run [rad] | glitched samples | gated |")
    print("|---|---|---|---|---|")
    for amp in AMPLITUDES:
        for pattern in ("once a second", "bursts of 0.2 s"):
            key = "%g %s" % (amp, pattern)
            print("| +%g | %s | %.4f | %d | %d |" % (amp, pattern, max(r[key]["max_dev_rad"] for r in runs),
                                                     sum(r[key]["glitched"] for r in runs),
                                                     sum(r[key]["gated"] for r in runs)))
    re = [r["jump 0.5"]["reacquired_after_s"] for r in runs]
    print("person moves +0.5 for good: re-acquired after %s s (worst %s)" % (
        ", ".join("-" if x is None else "%.2f" % x for x in re),
        "never" if any(x is None for x in re) else "%.2f" % max(re)))
    if a.json:
        json.dump({"label": a.label, "runs": runs}, open(a.json, "w"), indent=1)


if __name__ == "__main__":
    main()

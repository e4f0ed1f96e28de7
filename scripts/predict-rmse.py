#!/usr/bin/env python3
"""RMSE and 95 % band coverage of `tandem predict` against the robot columns of recorded CSVs:
runs `tandem predict MODEL CSV` on each CSV and compares its `<joint>_mean`/`_sd` columns with
the CSV's own robot columns, at the prediction's times (linear interpolation over the CSV's
time column when given, else row by row). Pooled over every CSV, step and joint.

Usage: predict-rmse.py --tandem BIN --model M --columns H1,H2 --truth R1,R2 [--time-column t_s]
                       [--task LABEL] CSV...
Prints one line: "RMSE r coverage c over n cells".
"""
import argparse
import math
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python_client"))
from tandem_client.analysis import interpolate  # noqa: E402
from tandem_client.plots import read_csv_columns  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tandem", required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--columns", required=True, help="human columns, comma-separated")
    ap.add_argument("--truth", required=True, help="robot (truth) columns, comma-separated")
    ap.add_argument("--time-column")
    ap.add_argument("--task")
    ap.add_argument("csv", nargs="+")
    a = ap.parse_args()
    truth_cols = a.truth.split(",")
    se = inside = n = 0
    with tempfile.TemporaryDirectory() as d:
        for path in a.csv:
            out = os.path.join(d, "p.csv")
            cmd = [a.tandem, "predict", a.model, path, "-o", out, "--columns", a.columns]
            if a.time_column:
                cmd += ["--time-column", a.time_column]
            if a.task:
                cmd += ["--task", a.task]
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            truth, pred = read_csv_columns(path), read_csv_columns(out)
            for k, t in enumerate(pred["time_s"]):
                for c in truth_cols:
                    if a.time_column:
                        v = interpolate(truth[a.time_column], truth[c], t)
                        if v is None:
                            continue
                    else:
                        v = truth[c][k]
                    e = pred[c + "_mean"][k] - v
                    se += e * e
                    inside += abs(e) <= 1.96 * pred[c + "_sd"][k]
                    n += 1
    print("RMSE %.4f coverage %.3f over %d cells" % (math.sqrt(se / n), inside / n, n))


if __name__ == "__main__":
    main()

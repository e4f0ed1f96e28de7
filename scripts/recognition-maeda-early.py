#!/usr/bin/env python3
"""Early task recognition on Maeda's 3-task hand-overs (issue 18; docs/recognition.md "Early
windows"), through the binaries as a user runs them.

Leave-one-out over the 45 demonstrations (../shared/data/maeda_handover_3task, index.csv): for
each one, `tandem recognizer-train` on the other 44 (wrist xyz, 0.01 s rows) with the given
flags (default `--window 0.3`: the library's window, as the Maeda tests and `tandem evaluate`
use; e.g. `-- --window 0.3 --prefix-fills 0.25,0.5,0.75` to train on partly filled windows too),
then `tandem recognize` on the first 10 / 20 / 30 % of its rows. Prints, per fraction, the argmax
of the one-vs-rest probabilities right, and the decision (right / unknown / wrong).

Usage: recognition-maeda-early.py [--bin DIR] [--data DIR] [--every K] [-- recognizer-train flags]
"""
import argparse
import csv
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COLUMNS = ["--columns", "human_x,human_y,human_z", "--period", "0.01"]
FRACTIONS = (0.1, 0.2, 0.3)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default=os.environ.get("TANDEM_BIN", os.path.join(ROOT, "install/tandem/bin")))
    ap.add_argument("--data", default=os.path.join(ROOT, "..", "shared", "data", "maeda_handover_3task"))
    ap.add_argument("--every", type=int, default=1, help="hold out only every K-th demonstration")
    ap.add_argument("flags", nargs="*", default=["--window", "0.3"])
    a = ap.parse_args()
    tandem = os.path.join(a.bin, "tandem")
    if not os.path.isfile(os.path.join(a.data, "index.csv")):
        sys.exit("recognition-maeda-early: no Maeda data in %s" % a.data)
    demos = [(os.path.join(a.data, r["file"]), "task" + r["task"]) for r in csv.DictReader(open(os.path.join(a.data, "index.csv")))]
    argmax = {f: 0 for f in FRACTIONS}
    decided = {f: {"right": 0, "unknown": 0, "wrong": 0} for f in FRACTIONS}
    n = 0
    with tempfile.TemporaryDirectory() as work:
        rec, cut = os.path.join(work, "rec.json"), os.path.join(work, "cut.csv")
        for i, (path, truth) in enumerate(demos):
            if i % a.every:
                continue
            n += 1
            tasks = {}
            for j, (other, task) in enumerate(demos):
                if j != i:
                    tasks.setdefault(task, []).append(other)
            spec = ["%s=%s" % (t, ",".join(f)) for t, f in sorted(tasks.items())]
            subprocess.run([tandem, "recognizer-train", "--task"] + spec + COLUMNS + a.flags + ["-o", rec],
                           check=True, capture_output=True)
            rows = list(csv.reader(open(path)))
            for f in FRACTIONS:
                k = max(3, round(f * (len(rows) - 1)))
                with open(cut, "w", newline="") as out:
                    csv.writer(out).writerows(rows[:k + 1])
                lines = subprocess.run([tandem, "recognize", cut, "--recognizer", rec] + COLUMNS, check=True,
                                       capture_output=True, text=True).stdout.splitlines()
                decision = lines[0].split()[1]
                eta = {l.split(":")[0].strip(): float(l.split("eta")[1].split()[0]) for l in lines[1:] if " eta " in l}
                argmax[f] += max(eta, key=eta.get) == truth
                decided[f]["right" if decision == truth else "unknown" if decision == "unknown" else "wrong"] += 1
            print("recognition-maeda-early: %s done" % os.path.basename(path), file=sys.stderr)
    print("| fraction observed | argmax right | decision right / unknown / wrong |")
    print("|---|---|---|")
    for f in FRACTIONS:
        d = decided[f]
        print("| %d %% | %d / %d | %d / %d / %d |" % (100 * f, argmax[f], n, d["right"], d["unknown"], d["wrong"]))
    print("(recognizer-train %s)" % " ".join(a.flags))


if __name__ == "__main__":
    main()

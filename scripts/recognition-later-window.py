#!/usr/bin/env python3
"""Would a window placed later in the motion recognise other hand-overs? (docs/recognition.md
"A later window"), through the binaries as a user runs them.

Leave-one-out over the shipped hand-overs (data/synthetic_handover): every stream, training and
held out, loses its first DROP samples (so the recognizer's window starts DROP samples into the
motion), `tandem recognizer-train` on the other streams with the given flags, then `tandem
recognize` of the held-out one. Prints per stream: right at the end, a wrong task ever, the first
decision as a share of the whole (uncut) stream, η of the true task at the end; then the totals.
The recognizer alone, one window (--later-window 0 before the given flags): no novelty test (a
recognizer file, not a model file).

Usage: recognition-later-window.py [--bin DIR] [--drop 30] [-- recognizer-train flags]
       e.g. -- --window 0.6 --relative --min-progress 0.5
"""
import argparse
import csv
import glob
import os
import subprocess
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HUMAN = ["--columns", "hand_x,hand_y,hand_z", "--time-column", "t_s"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default=os.environ.get("TANDEM_BIN", os.path.join(ROOT, "install", "tandem", "bin")))
    ap.add_argument("--drop", type=int, default=30, help="samples removed from the start of every stream")
    ap.add_argument("flags", nargs="*", help="recognizer-train flags (after --)")
    a = ap.parse_args()
    tandem = os.path.join(a.bin, "tandem")
    files = sorted(glob.glob(os.path.join(ROOT, "data", "synthetic_handover", "handover_*.csv")))
    if not files:
        raise SystemExit("recognition-later-window: no data/synthetic_handover/handover_*.csv")
    right = wrong = 0
    with tempfile.TemporaryDirectory() as work:
        cut = {}
        for f in files:
            rows = list(csv.reader(open(f)))
            cut[f] = os.path.join(work, os.path.basename(f))
            with open(cut[f], "w", newline="") as out:
                csv.writer(out).writerows([rows[0]] + rows[1 + a.drop:])
        rec, steps = os.path.join(work, "rec.json"), os.path.join(work, "steps.csv")
        print("| held out | right at the end | wrong ever | first decision (share of the whole stream) | eta of the true task |")
        print("|---|---|---|---|---|")
        for f in files:
            name = os.path.basename(f)[:-4]
            truth = name.rsplit("_", 1)[0]
            tasks = {}
            for g in files:
                if g != f:
                    tasks.setdefault(os.path.basename(g).rsplit("_", 1)[0], []).append(cut[g])
            spec = []
            for t, v in sorted(tasks.items()):
                spec += ["--task", "%s=%s" % (t, ",".join(v))]
            subprocess.run([tandem, "recognizer-train"] + spec + HUMAN + ["--later-window", "0"] + a.flags + ["-o", rec], check=True,
                           capture_output=True)
            subprocess.run([tandem, "recognize", cut[f], "--recognizer", rec] + HUMAN + ["-o", steps], check=True,
                           capture_output=True)
            rows = list(csv.DictReader(open(steps)))
            dec = [r["decision"] for r in rows]
            first = next((i for i, d in enumerate(dec) if d != "unknown"), None)
            is_wrong = any(d not in ("unknown", truth) for d in dec)
            ok = dec[-1] == truth and not is_wrong
            right += ok
            wrong += is_wrong
            share = "-" if first is None else "%d %%" % round(100.0 * (first + a.drop + 1) / (len(dec) + a.drop))
            print("| %s | %s | %s | %s | %.2f |" % (name, "yes" if dec[-1] == truth else "no", "yes" if is_wrong else "no",
                                                  share, float(rows[-1]["eta_" + truth])))
    print("\nright (and never wrong) %d / %d, wrong ever %d (drop %d samples, flags: %s)"
          % (right, len(files), wrong, a.drop, " ".join(a.flags) or "defaults"))


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""The C example (docs/examples/follow_human.c) against `tandem predict`, bit for bit.

    compare_follow.py TANDEM_CLI FOLLOW_HUMAN MODEL.json HUMAN.csv TASK OBS_SD

Runs `tandem predict --digits 17` and the C program on the same human CSV and task, and checks
that every driven joint's mean and sd agree exactly at every row: the C API's tracker is the
daemon's (whose targets equal `tandem predict`'s, test/transport/test_daemon_e2e.cpp). Both
print 17 significant digits, so equal text means equal doubles. Exit 0 = pass.
"""
import csv
import subprocess
import sys
import tempfile
import os


def main(argv):
    cli, example, model, human, task, obs_sd = argv[1:7]
    with tempfile.TemporaryDirectory() as tmp:
        ref_path = os.path.join(tmp, "predict.csv")
        subprocess.run([cli, "predict", model, human, "-o", ref_path, "--digits", "17", "--obs-sd", obs_sd]
                       + (["--task", task] if task != "-" else []), check=True, stdout=subprocess.DEVNULL)
        with open(ref_path, newline="") as f:
            ref = list(csv.DictReader(f))
    run = subprocess.run([example, model, human, task, obs_sd], check=True, capture_output=True, text=True)
    sys.stderr.write(run.stderr)
    got = list(csv.DictReader(run.stdout.splitlines()))
    columns = [c for c in (got[0].keys() if got else []) if c != "time_s"]
    if not got or len(got) != len(ref) or not columns:
        print("compare_follow: %d rows from the C example, %d from tandem predict" % (len(got), len(ref)))
        return 1
    bad = 0
    for k, (g, r) in enumerate(zip(got, ref)):
        for c in columns:
            if float(g[c]) != float(r[c]):
                bad += 1
                if bad <= 5:
                    print("compare_follow: row %d %s: C API %s, tandem predict %s" % (k, c, g[c], r[c]))
    print("compare_follow: %d rows x %d columns, %d differ" % (len(got), len(columns), bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

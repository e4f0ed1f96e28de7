#!/usr/bin/env python3
"""The training manifests the scripts share (scripts/run.sh's layout, docs/model.md "Manifest"):

  write-manifest.py held-out DATA_DIR HELD_OUT OUT.json
      DATA_DIR's manifest.json with the file HELD_OUT left out of every task (absolute paths);
  write-manifest.py letters PAIRS_DIR FIRST LAST OUT.json
      the paired letters (../shared/data/thejose5_letters/a_b_pairs), pairs FIRST..LAST, human b,
      robot a, 0.01 s;
  write-manifest.py maeda MAEDA_DIR OUT.json TEST.txt
      Maeda's 3-task hand-overs, every third demonstration (in index.csv order) held out: the
      others in OUT.json (0.01 s), the held-out ones as "task<k> <path>" lines in TEST.txt.
"""
import csv
import json
import os
import sys


def held_out(data, held, out):
    m = json.load(open(os.path.join(data, "manifest.json")))
    for t in m["tasks"]:
        t["files"] = [os.path.abspath(os.path.join(data, f)) for f in t["files"] if f != held]
    json.dump(m, open(out, "w"), indent=1)


def letters(pairs, first, last, out):
    json.dump({"tandem_manifest": 1, "sampling_period": 0.01,
               "human": {"columns": ["b_x", "b_y"], "unit": "1"}, "robot": {"columns": ["a_x", "a_y"], "unit": "1"},
               "tasks": [{"label": "ab", "files": ["%s/pair_%02d.csv" % (pairs, i)
                                                   for i in range(int(first), int(last) + 1)]}]},
              open(out, "w"), indent=1)


def maeda(d, out, test_out):
    tasks, test = {}, []
    for i, r in enumerate(csv.DictReader(open(os.path.join(d, "index.csv")))):
        path = os.path.join(d, r["file"])
        if i % 3 == 2:
            test.append(("task" + r["task"], path))
        else:
            tasks.setdefault(r["task"], []).append(path)
    json.dump({"tandem_manifest": 1, "sampling_period": 0.01,
               "human": {"columns": ["human_x", "human_y", "human_z"], "unit": "m"},
               "robot": {"columns": ["q1", "q2", "q3", "q4", "q5", "q6", "q7"], "unit": "rad"},
               "tasks": [{"label": "task" + t, "files": f} for t, f in sorted(tasks.items())]},
              open(out, "w"), indent=1)
    with open(test_out, "w") as f:
        for t, p in test:
            f.write("%s %s\n" % (t, p))


if __name__ == "__main__":
    kinds = {"held-out": (held_out, 3), "letters": (letters, 4), "maeda": (maeda, 3)}
    if len(sys.argv) < 2 or sys.argv[1] not in kinds or len(sys.argv) != 2 + kinds[sys.argv[1]][1]:
        sys.exit(__doc__)
    fn, _ = kinds[sys.argv[1]]
    fn(*sys.argv[2:])

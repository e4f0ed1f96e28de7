#!/usr/bin/env python3
"""Task recognition on the synthetic hand-over (issue 18), through the binaries as a user runs them.

1. Leave-one-out over the 16 shipped hand-overs (data/synthetic_handover): for each held-out
   file H, `tandem train` on the other 15 (write-manifest.py held-out; --budget-us 1000,
   otherwise defaults, plus --train-args), then
   - `tandem recognize H`: the final decision, the decision changes (rows whose decision differs
     from the previous row's: unknown -> task, task -> other, task -> unknown), whether any row
     named the wrong task, the first decided row (poses seen, as a share of the stream's rows,
     and its time);
   - `tandem predict --task auto H`: the task it ran, or "unknown" when it refused;
   - with --daemon: tandemd --task auto on a private LCM URL while `tandem replay` sends H and
     lcm-logger records; from the log's task_belief_t: decision changes, the first decision's
     time after the first pose, the final decision; from joint_target_t: the tasks whose
     filter drove the targets (task_id >= 0) and when the first such target came.
2. Twelve undemonstrated motions (scripts/recognition-sweep.sh's ten: stepping back, sideways and
   the hand going down from handover_mid_08, low_08, mid_03, standing still with 2 mm noise; plus
   a 20 cm "S" in the y-z plane and a 20 cm circle in the x-y plane, from the start of
   handover_mid_03 at the demonstrations' mean speed) through one model trained on all 16:
   the final decision, the time decided for any task (rows not "unknown", each holding until
   the next row) and whether it counts as unknown (decided for at most 0.2 s); --daemon also
   runs them through tandemd.
3. With --unseen-seed N (N > 0): hand-overs of another seed, `tandem synth-handover -o WORK/seedN
   --demos 30 --seed N` (handover_mid_01..30, handover_low_01..30; the name gives the true task),
   each through `tandem recognize` with the model of all 16 of part 2, measured as the
   leave-one-out's recognize rows: clean (exactly one decision and it the true task), wrong (any
   row names the other task), unknown (never decided), else other (e.g. decided, then released),
   and the first decision's share of the stream.

--skip-loo leaves out part 1 (with --unseen-seed: parts 2 and 3 only, about 20 s).

Prints Markdown tables with totals (leave-one-out: right at the end, exactly one decision and it
right, first decision within 60 % of the rows, a wrong task ever; undemonstrated: unknown of 12;
unseen seed: clean / wrong / unknown of 60, the first decision's share over the clean ones, the
non-clean files) and writes everything to WORK/recognition-checks.json; says so when the
binaries were replaced during the run (another build), as the numbers may then mix builds.

Usage: recognition-checks.py [--bin DIR] [--folds handover_mid_08,... | --skip-loo] [--daemon]
                             [--port 7700] [--train-args="--recognizer-window 0.6 ..."]
                             [--unseen-seed N] [WORK]
       recognition-checks.py --write-motions DIR   (the undemonstrated motions only)
"""
import argparse
import csv
import glob
import json
import math
import os
import random
import re
import shlex
import signal
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "python_client"))
from tandem_client import msgs  # noqa: E402
from tandem_client.analysis import interpolate, load_log  # noqa: E402

DATA = os.path.join(ROOT, "data", "synthetic_handover")
SHIPPED = ["handover_%s_%02d" % (t, i) for t in ("mid", "low") for i in range(1, 9)]
HUMAN = ["--columns", "hand_x,hand_y,hand_z", "--time-column", "t_s"]
UNKNOWN_S = 0.2  # a motion decided for at most this long counts as "unknown"
EARLY = 0.6      # "decided early": the first decision within this share of the stream's rows
DT = 0.05        # the shipped hand-overs' period [s]
UNSEEN_DEMOS = 30  # --unseen-seed: hand-overs per task


# --- the undemonstrated motions ------------------------------------------------------------

def write_csv(path, rows):
    with open(path, "w") as f:
        f.write("t_s,hand_x,hand_y,hand_z\n")
        for r in rows:
            f.write("%s,%.6f,%.6f,%.6f\n" % r)


def along(start, offsets, speed):
    """Rows (t, x, y, z) moving from start along the fine polyline start + offsets at `speed`."""
    s = [0.0]
    for a, b in zip(offsets, offsets[1:]):
        s.append(s[-1] + math.dist(a, b))
    n = int(s[-1] / (speed * DT)) + 1
    return [("%.3f" % (k * DT),) + tuple(start[i] + interpolate(s, [o[i] for o in offsets], min(k * speed * DT, s[-1]))
                                         for i in range(3)) for k in range(n + 1)]


def write_motions(out):
    """Writes the 12 undemonstrated motions into `out` and returns their names in report order.
    The first ten are the files scripts/recognition-sweep.sh used to make inline (same bytes)."""
    os.makedirs(out, exist_ok=True)
    kinds = {"back": [], "side": [], "down": []}
    for src in ("handover_mid_08", "handover_low_08", "handover_mid_03"):
        rows = list(csv.DictReader(open(os.path.join(DATA, src + ".csv"))))
        x0, y0 = float(rows[0]["hand_x"]), float(rows[0]["hand_y"])
        P = [(r["t_s"], float(r["hand_x"]), float(r["hand_y"]), float(r["hand_z"])) for r in rows]
        made = {"back": [(t, 2 * x0 - x, y, z) for t, x, y, z in P],       # x mirrored: away from the robot
                "side": [(t, x0, y0 + (x0 - x), z) for t, x, y, z in P],  # the reach turned sideways
                "down": [(t, x0, y, z - (x0 - x)) for t, x, y, z in P]}   # the reach turned downwards
        for kind, m in made.items():
            write_csv(os.path.join(out, "%s_%s.csv" % (kind, src)), m)
            kinds[kind].append("%s_%s" % (kind, src))
    start = P[0][1:]  # handover_mid_03's first sample
    rnd = random.Random(3)
    write_csv(os.path.join(out, "still_noise.csv"),
              [("%.3f" % (DT * k),) + tuple(c + rnd.gauss(0, .002) for c in start) for k in range(100)])
    # The demonstrations' mean speed: path length over duration.
    speeds = []
    for name in SHIPPED:
        rows = list(csv.DictReader(open(os.path.join(DATA, name + ".csv"))))
        p = [tuple(float(r[c]) for c in ("hand_x", "hand_y", "hand_z")) for r in rows]
        speeds.append(sum(math.dist(a, b) for a, b in zip(p, p[1:])) / (float(rows[-1]["t_s"]) - float(rows[0]["t_s"])))
    v = sum(speeds) / len(speeds)
    r, n = 0.05, 200
    # "S", 4r = 20 cm high: up and over to the left round the upper centre, then round the lower one.
    upper = [(r * math.cos(a), r + r * math.sin(a)) for a in (1.5 * math.pi * k / n for k in range(n + 1))]
    lower = [(r * math.cos(a), -r + r * math.sin(a)) for a in (math.pi * (0.5 - 1.5 * k / n) for k in range(1, n + 1))]
    letter = [(0.0, y - r, z - r) for y, z in upper + lower]
    write_csv(os.path.join(out, "letter_s.csv"), along(start, letter, v))
    circle = [(2 * r * (math.cos(a) - 1), 2 * r * math.sin(a), 0.0) for a in (2 * math.pi * k / n for k in range(n + 1))]
    write_csv(os.path.join(out, "circle.csv"), along(start, circle, v))
    return kinds["back"] + kinds["side"] + kinds["down"] + ["still_noise", "letter_s", "circle"]


# --- running the binaries ------------------------------------------------------------------

def count(rows, part, key):
    """How many of `rows` have a true r[part][key]."""
    return sum(1 for r in rows if r.get(part, {}).get(key))


def run(cmd, log=None):
    """Runs cmd; its stdout goes to `log` (a path) or is returned. Exits with its stderr on failure."""
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if log:
        open(log, "w").write(p.stdout + p.stderr)
    if p.returncode != 0:
        sys.exit("recognition-checks: %s failed (exit %d):\n%s" % (shlex.join(cmd), p.returncode, p.stderr))
    return p.stdout


def decisions(d, t, t_end, truth=None):
    """Measures of a decision sequence: d[k] holds from t[k] (s after the first pose) to t[k+1], the
    last one to t_end; only [0, t_end] counts as decided time."""
    ends = t[1:] + [t_end]
    first = next((k for k, x in enumerate(d) if x != "unknown"), None)
    decided = sum(max(0.0, min(e, t_end) - max(s, 0.0)) for s, e, x in zip(t, ends, d) if x != "unknown")
    res = {"final": d[-1], "changes": sum(1 for p, q in zip(d, d[1:]) if p != q),
           "decisions": sum(1 for k, x in enumerate(d) if x != "unknown" and (k == 0 or d[k - 1] != x)),
           "first_decision_s": None if first is None else max(0.0, t[first]),
           "decided_s": decided, "unknown": decided <= UNKNOWN_S}
    if truth:
        res["wrong_ever"] = any(x not in ("unknown", truth) for x in d)
        res["right"] = d[-1] == truth
        res["one_decision_right"] = res["right"] and res["decisions"] == 1
    return res


def recognize(a, model, human, out_csv, truth=None):
    run([a.tandem, "recognize", human, "--recognizer", model] + HUMAN + ["-o", out_csv])
    rows = list(csv.DictReader(open(out_csv)))
    t = [float(r["time_s"]) - float(rows[0]["time_s"]) for r in rows]
    d = [r["decision"] for r in rows]
    res = decisions(d, t, t[-1] + (t[-1] - t[0]) / max(1, len(t) - 1), truth)
    first = next((k for k, x in enumerate(d) if x != "unknown"), None)
    res["rows"] = len(rows)
    res["first_decision_share"] = None if first is None else (first + 1) / len(rows)
    if truth:
        res["early"] = first is not None and res["first_decision_share"] <= EARLY
    return res


def predict_auto(a, model, human, out_csv):
    p = subprocess.run([a.tandem, "predict", model, human, "--task", "auto", "--time-column", "t_s", "-o", out_csv],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    m = re.search(r"task auto -> '([^']*)'", p.stdout)
    if p.returncode == 0 and m:
        return {"task": m.group(1), "exit": 0}
    err = p.stderr.strip().splitlines()[-1] if p.stderr.strip() else ""
    return {"task": "unknown" if "task is unknown" in err else None, "exit": p.returncode, "error": err}


def daemon(a, model, human, name, truth=None):
    """tandemd --task auto on a fresh port while `tandem replay` sends `human`; measures its log."""
    url = "udpm://239.255.76.67:%d?ttl=0" % a.port
    a.port += 1
    log = os.path.join(a.work, name + ".lcmlog")
    logger = subprocess.Popen(["lcm-logger", "--lcm-url=" + url, "--force", "--quiet", log],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(log + ".tandemd.txt", "w") as err:
        d = subprocess.Popen([a.tandemd, "--model", model, "--task", "auto", "--lcm-url", url, "--run-for-s", "30"],
                             stdout=err, stderr=err)
        try:
            time.sleep(1)
            run([a.tandem, "replay", human] + HUMAN + ["--lcm-url", url])
            time.sleep(1)
        finally:
            for p in (d, logger):
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
                time.sleep(0.3)
    decoded = load_log(log)[0]
    poses = [ts for ts, _, m in decoded if isinstance(m, msgs.human_pose_t)]
    beliefs = [(ts, m) for ts, _, m in decoded if isinstance(m, msgs.task_belief_t)]
    targets = [(ts, m) for ts, _, m in decoded if isinstance(m, msgs.joint_target_t)]
    if not poses or not beliefs:
        return {"error": "%s: %d poses, %d beliefs in the log" % (log, len(poses), len(beliefs))}
    t0, names = poses[0], list(beliefs[-1][1].task_names)
    t_end = (poses[-1] - t0 + (poses[-1] - t0) / max(1, len(poses) - 1)) / 1e6
    res = decisions([m.task_names[m.decision] if m.decision >= 0 else "unknown" for _, m in beliefs],
                    [(ts - t0) / 1e6 for ts, _ in beliefs], t_end, truth)
    driven = [(ts, m.task_id) for ts, m in targets if 0 <= m.task_id < len(names)]
    res["target_tasks"] = list(dict.fromkeys(names[i] for _, i in driven))
    res["first_task_target_s"] = (driven[0][0] - t0) / 1e6 if driven else None
    res.update(poses=len(poses), beliefs=len(beliefs), targets=len(targets))
    return res


def build_stamp(bin_dir):
    """Modification times of tandem, tandemd and libtandem (beside them or in ../lib), to tell
    when a rebuild replaced them during the run."""
    paths = [os.path.join(bin_dir, n) for n in ("tandem", "tandemd")]
    for lib in (bin_dir, os.path.join(bin_dir, "..", "lib")):
        paths += glob.glob(os.path.join(lib, "libtandem.so*"))
    return {p: os.path.getmtime(p) for p in paths if os.path.exists(p)}


def train(a, manifest, model):
    t = time.monotonic()
    run([a.tandem, "train", manifest, "-o", model, "--budget-us", "1000", "--no-progress"] + shlex.split(a.train_args),
        log=model + ".train.txt")
    return time.monotonic() - t


def all16_model(a, res):
    """The model trained on all 16 shipped hand-overs (WORK/all16.model.json), trained on the first
    call only (its time in res["all16_train_s"])."""
    model = os.path.join(a.work, "all16.model.json")
    if "all16_train_s" not in res:
        res["all16_train_s"] = train(a, os.path.join(DATA, "manifest.json"), model)
    return model


def unseen(a, model):
    """--unseen-seed: `tandem synth-handover --seed N` hand-overs through `tandem recognize` with
    `model`, each measured as a leave-one-out row (recognize() with the true task) and classed."""
    t = time.monotonic()
    out = os.path.join(a.work, "seed%d" % a.unseen_seed)
    run([a.tandem, "synth-handover", "-o", out, "--demos", str(UNSEEN_DEMOS), "--seed", str(a.unseen_seed)])
    files = []
    for name in ["handover_%s_%02d" % (k, i) for k in ("mid", "low") for i in range(1, UNSEEN_DEMOS + 1)]:
        human = os.path.join(out, name + ".csv")
        if not os.path.exists(human):
            sys.exit("recognition-checks: synth-handover wrote no %s" % human)
        truth = name[:-3]
        c = recognize(a, model, human, os.path.join(out, name + ".steps.csv"), truth)
        cls = ("clean" if c["one_decision_right"] else "wrong" if c["wrong_ever"] else
               "unknown" if c["first_decision_share"] is None else "other")
        files.append({"file": name, "truth": truth, "class": cls, "recognize": c})
    shares = [r["recognize"]["first_decision_share"] for r in files if r["class"] == "clean"]
    tot = {"files": len(files), "clean": count(files, "recognize", "one_decision_right"),
           "wrong": count(files, "recognize", "wrong_ever"),
           "unknown": sum(1 for r in files if r["class"] == "unknown"),
           "other": sum(1 for r in files if r["class"] == "other"),
           "clean_share_mean": sum(shares) / len(shares) if shares else None,
           "clean_share_min": min(shares, default=None), "clean_share_max": max(shares, default=None)}
    return {"seed": a.unseen_seed, "demos_per_task": UNSEEN_DEMOS, "dir": out, "files": files, "totals": tot,
            "run_s": time.monotonic() - t}


# --- the report ------------------------------------------------------------------------------

def f(v, fmt="%.2f"):
    return "-" if v is None else fmt % v


def short(task):
    return task.replace("handover_", "") if task else "-"  # handover_mid -> mid


def yes(b):
    return "yes" if b else "no"


def report(res, daemon_run):
    out = loo_report(res, daemon_run) if "loo_totals" in res else []
    out += undemonstrated_report(res, daemon_run)
    if "unseen" in res:
        out += [""] + unseen_report(res["unseen"])
    return "\n".join(out)


def loo_report(res, daemon_run):
    out = ["## Leave-one-out: %d of the 16 shipped hand-overs held out in turn" % len(res["loo"]), ""]
    head = "| held out | final | changes | first decision (share, s) | wrong ever | predict --task auto |"
    line = "|---|---|---|---|---|---|"
    if daemon_run:
        head += " daemon final | daemon changes | daemon first decision [s] | daemon wrong ever | targets driven by |"
        line += "---|---|---|---|---|"
    out += [head, line]
    loo = res["loo"]
    for r in loo:
        c = r["recognize"]
        p = r["predict"]
        first = "-" if c["first_decision_s"] is None else "%.0f %%, %.2f s" % (100 * c["first_decision_share"],
                                                                               c["first_decision_s"])
        ran = short(p["task"]) if p["exit"] == 0 else "%s (exit %d)" % (short(p["task"] or "error"), p["exit"])
        row = "| %s | %s | %d | %s | %s | %s |" % (r["held_out"], short(c["final"]), c["changes"], first,
                                                  yes(c["wrong_ever"]), ran)
        if daemon_run:
            d = r["daemon"]
            row += (" %s |" % d["error"] + " - |" * 4 if "error" in d else " %s | %d | %s | %s | %s |" % (
                short(d["final"]), d["changes"], f(d["first_decision_s"]), yes(d["wrong_ever"]),
                ", ".join(short(x) for x in d["target_tasks"]) or "none"))
        out.append(row)
    tot = res["loo_totals"]
    n = len(loo)
    out += ["", "Totals (`tandem recognize`): right at the end %d / %d, exactly one decision and right %d / %d, "
            "first decision within %d %% of the stream %d / %d, a wrong task ever %d / %d; `predict --task auto` ran "
            "the right task %d / %d." % (tot["right"], n, tot["one_decision_right"], n, 100 * EARLY, tot["early"], n,
                                         tot["wrong_ever"], n, tot["predict_right"], n)]
    if daemon_run:
        out.append("Daemon: right at the end %d / %d, exactly one decision and right %d / %d, a wrong task ever "
                   "%d / %d." % (tot["daemon_right"], n, tot["daemon_one_decision_right"], n, tot["daemon_wrong_ever"], n))
    return out + [""]


def undemonstrated_report(res, daemon_run):
    out = ["## Undemonstrated motions (one model trained on all 16)", ""]
    head, line = "| motion | final | decided for a task [s] | unknown |", "|---|---|---|---|"
    if daemon_run:
        head += " daemon final | daemon decided [s] | daemon unknown |"
        line += "---|---|---|"
    out += [head, line]
    for r in res["undemonstrated"]:
        c = r["recognize"]
        row = "| %s | %s | %.2f | %s |" % (r["motion"], short(c["final"]), c["decided_s"], yes(c["unknown"]))
        if daemon_run:
            d = r["daemon"]
            row += (" %s | - | - |" % d["error"] if "error" in d else
                    " %s | %.2f | %s |" % (short(d["final"]), d["decided_s"], yes(d["unknown"])))
        out.append(row)
    u, m = res["undemonstrated_totals"], len(res["undemonstrated"])
    out += ["", "Totals: unknown %d / %d, decided for more than %g s %d / %d%s." % (
        u["unknown"], m, UNKNOWN_S, m - u["unknown"], m,
        "; daemon: unknown %d / %d, decided for more than %g s %d / %d" % (
            u["daemon_unknown"], m, UNKNOWN_S, m - u["daemon_unknown"], m) if daemon_run else "")]
    return out


def unseen_report(u):
    t, n = u["totals"], u["totals"]["files"]
    out = ["## Hand-overs of an unseen seed (%d, %d per task), model of all 16" % (u["seed"], u["demos_per_task"]), "",
           "`tandem synth-handover --demos %d --seed %d` through `tandem recognize`: clean (exactly one decision "
           "and it the true task) %d / %d, wrong (a row names the other task) %d / %d, unknown (never decided) "
           "%d / %d%s; first decision over the clean ones at %s %% of the stream on average (%s–%s %%)." % (
               u["demos_per_task"], u["seed"], t["clean"], n, t["wrong"], n, t["unknown"], n,
               ", other (decided, not once and right, never wrong) %d / %d" % (t["other"], n) if t["other"] else "",
               f(None if t["clean_share_mean"] is None else 100 * t["clean_share_mean"], "%.0f"),
               f(None if t["clean_share_min"] is None else 100 * t["clean_share_min"], "%.0f"),
               f(None if t["clean_share_max"] is None else 100 * t["clean_share_max"], "%.0f"))]
    bad = [r for r in u["files"] if r["class"] != "clean"]
    if not bad:
        return out + ["", "Every file clean."]
    out += ["", "| not clean | class | final | decisions | first decision (share, s) |", "|---|---|---|---|---|"]
    for r in bad:
        c = r["recognize"]
        first = "-" if c["first_decision_s"] is None else "%.0f %%, %.2f s" % (100 * c["first_decision_share"],
                                                                               c["first_decision_s"])
        out.append("| %s | %s | %s | %d | %s |" % (r["file"], r["class"], short(c["final"]), c["decisions"], first))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.environ.get("TANDEM_BIN", os.path.join(ROOT, "install", "tandem", "bin")),
                    help="directory of tandem and tandemd (default: $TANDEM_BIN, else the colcon install's bin)")
    ap.add_argument("--folds", help="held-out files, comma-separated (default: all 16)")
    ap.add_argument("--skip-loo", action="store_true", help="leave out the leave-one-out part")
    ap.add_argument("--daemon", action="store_true", help="also run tandemd --task auto over LCM")
    ap.add_argument("--port", type=int, default=7700, help="first LCM port of the daemon runs (one per run)")
    ap.add_argument("--train-args", default="", help="extra `tandem train` flags, e.g. the --recognizer-* ones")
    ap.add_argument("--unseen-seed", type=int, default=0, metavar="N",
                    help="also run the %d + %d hand-overs of `tandem synth-handover --seed N` through the "
                    "model of all 16 (default 0: off)" % (UNSEEN_DEMOS, UNSEEN_DEMOS))
    ap.add_argument("--write-motions", metavar="DIR", help="only write the undemonstrated motions into DIR")
    ap.add_argument("work", nargs="?", help="work directory (default: a new temporary one)")
    a = ap.parse_args()
    if a.write_motions:
        write_motions(a.write_motions)
        return
    a.tandem, a.tandemd = os.path.join(a.bin, "tandem"), os.path.join(a.bin, "tandemd")
    for b in (a.tandem, a.tandemd):
        if not os.access(b, os.X_OK):
            sys.exit("recognition-checks: %s is missing (set TANDEM_BIN or --bin)" % b)
    if a.unseen_seed < 0:
        sys.exit("recognition-checks: --unseen-seed: N must be >= 0 (0: off)")
    if a.skip_loo and a.folds:
        sys.exit("recognition-checks: --folds and --skip-loo exclude each other")
    folds = [] if a.skip_loo else [x.strip().removesuffix(".csv") for x in a.folds.split(",")] if a.folds else SHIPPED
    unknown = [x for x in folds if x not in SHIPPED]
    if unknown:
        sys.exit("recognition-checks: --folds: not a shipped hand-over: %s" % ", ".join(unknown))
    a.work = os.path.abspath(a.work or tempfile.mkdtemp(prefix="recognition-checks."))
    os.makedirs(a.work, exist_ok=True)
    if a.daemon and subprocess.run(["bash", os.path.join(ROOT, "scripts", "loopback-multicast.sh")]).returncode:
        sys.exit("recognition-checks: --daemon needs multicast on loopback")
    print("recognition-checks: binaries %s, work %s" % (a.bin, a.work), file=sys.stderr)
    res = {"bin": a.bin, "train_args": a.train_args, "skip_loo": a.skip_loo, "loo": [], "undemonstrated": []}
    stamp = build_stamp(a.bin)
    for name in folds:
        t = time.monotonic()
        w = os.path.join(a.work, name)
        human = os.path.join(DATA, name + ".csv")
        truth = name[:-3]
        run([sys.executable, os.path.join(ROOT, "scripts", "write-manifest.py"), "held-out", DATA, name + ".csv",
             w + ".manifest.json"])
        r = {"held_out": name, "truth": truth, "train_s": train(a, w + ".manifest.json", w + ".model.json")}
        r["recognize"] = recognize(a, w + ".model.json", human, w + ".steps.csv", truth)
        r["predict"] = predict_auto(a, w + ".model.json", human, w + ".pred.csv")
        if a.daemon:
            r["daemon"] = daemon(a, w + ".model.json", human, name, truth)
        r["fold_s"] = time.monotonic() - t
        print("recognition-checks: %s: %s (train %.1f s, fold %.1f s)"
              % (name, r["recognize"]["final"], r["train_s"], r["fold_s"]), file=sys.stderr)
        res["loo"].append(r)
    loo = res["loo"]
    if not a.skip_loo:
        res["loo_totals"] = {k: count(loo, "recognize", k) for k in ("right", "one_decision_right", "early", "wrong_ever")}
        res["loo_totals"]["predict_right"] = sum(1 for r in loo if r["predict"]["task"] == r["truth"])
        if a.daemon:
            res["loo_totals"].update({"daemon_" + k: count(loo, "daemon", k)
                                      for k in ("right", "one_decision_right", "wrong_ever")})

    model = all16_model(a, res)
    motions = os.path.join(a.work, "undemonstrated")
    for name in write_motions(motions):
        human = os.path.join(motions, name + ".csv")
        r = {"motion": name, "recognize": recognize(a, model, human, os.path.join(motions, name + ".steps.csv"))}
        if a.daemon:
            r["daemon"] = daemon(a, model, human, "undemonstrated_" + name)
        res["undemonstrated"].append(r)
    und = res["undemonstrated"]
    res["undemonstrated_totals"] = {"unknown": count(und, "recognize", "unknown")}
    if a.daemon:
        res["undemonstrated_totals"]["daemon_unknown"] = count(und, "daemon", "unknown")
    if a.unseen_seed > 0:
        res["unseen"] = unseen(a, all16_model(a, res))
        print("recognition-checks: unseen seed %d: %d clean, %d wrong, %d unknown of %d (%.1f s)"
              % (a.unseen_seed, res["unseen"]["totals"]["clean"], res["unseen"]["totals"]["wrong"],
                 res["unseen"]["totals"]["unknown"], res["unseen"]["totals"]["files"], res["unseen"]["run_s"]),
              file=sys.stderr)
    res["binaries_changed"] = build_stamp(a.bin) != stamp
    text = report(res, a.daemon)
    if res["binaries_changed"]:
        text += "\n\n**The binaries in %s were replaced during the run: these numbers may mix builds.**" % a.bin
    res["markdown"] = text
    json.dump(res, open(os.path.join(a.work, "recognition-checks.json"), "w"), indent=1)
    print(text)
    print("\nrecognition-checks: wrote %s" % os.path.join(a.work, "recognition-checks.json"), file=sys.stderr)


if __name__ == "__main__":
    main()

"""analyze and plot on a synthetic run whose every number is known by construction: rates,
gaps, pose -> target latency, rejected-input counters, task decisions and limit events; each
SVG parses as XML with the expected number of series and points; empty and corrupt logs."""

import json
import os
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET

import math

from tandem_client import analyze_log, format_report, msgs, plot_log, read_truth
from tandem_client.eventlog import EventLogWriter

NS = "{http://www.w3.org/2000/svg}"
T0 = 1_700_000_000_000_000
N_POSES = 60                   # 100 Hz, with one 100 ms gap before pose 40
LATENCY_US = [1500 + 10 * (k % 7) for k in range(N_POSES)]   # target k answers pose k


def pose_time(k):
    return T0 + 10_000 * k + (90_000 if k >= 40 else 0)


def write_run(path, corrupt_tail=False):
    with EventLogWriter(path) as w:
        st = msgs.daemon_status_t()
        st.state, st.state_name, st.message = 1, "waiting for human", "started"
        w.write("TANDEM_STATUS", st, T0 - 5000)
        for k in range(N_POSES):
            p = msgs.human_pose_t()
            p.utime, p.seq = pose_time(k), k
            p.position = [0.4 + 0.001 * k, -0.1 + 0.002 * k, 0.3]
            p.orientation = [1.0, 0.0, 0.0, 0.0]
            p.position_cov = [[1e-4, 0, 0], [0, 4e-4, 0], [0, 0, 9e-4]]
            w.write("TANDEM_HUMAN_POSE", p, p.utime + 100)          # logged 0.1 ms after measurement
            j = msgs.joint_target_t()
            j.utime = p.utime + LATENCY_US[k]
            j.seq, j.pose_seq, j.pose_utime, j.task_id, j.mode = k, k, p.utime, 1, 1
            j.position = [0.1 * a + 0.01 * k for a in range(14)]
            j.sigma = [0.001 * (a + 1) for a in range(14)]
            if k in (10, 11):
                j.limit_flags[3] = 1 | 2                               # joint 3: position + velocity
            if k == 50:
                j.limit_flags[9] = 8                                   # joint 9: workspace
            j.valid = True
            j.commander_id = 7 if k < 50 else 9                        # a second commander from k = 50
            w.write("TANDEM_JOINT_TARGET", j, j.utime + 100)
            if k % 10 == 0:
                b = msgs.task_belief_t()
                b.utime, b.seq, b.num_tasks = p.utime, k // 10, 3
                b.task_names = ["handover", "rivet", "sealing"]
                b.probability = [0.2 + 0.01 * k, 0.3, 0.1]
                s = sum(b.probability)
                b.normalised = [v / s for v in b.probability]
                b.decision = -1 if k < 30 else 0
                b.decision_name = "unknown" if k < 30 else "handover"
                b.observed_fraction = k / N_POSES
                w.write("TANDEM_TASK_BELIEF", b, p.utime + 200)
        st = msgs.daemon_status_t()
        st.state, st.state_name, st.message = 2, "tracking", "ok"
        st.poses_received, st.poses_accepted = N_POSES + 5, N_POSES
        st.rejected_nonfinite, st.rejected_stale, st.rejected_out_of_order = 2, 2, 1
        st.limit_position, st.limit_velocity, st.limit_workspace = 2, 2, 1
        st.cycles, st.overruns = 1000, 3
        st.poses_gated, st.reacquisitions, st.poses_slipped = 4, 1, 3
        st.commander_id, st.foreign_targets, st.targets_withheld = 7, 10, 0
        w.write("TANDEM_STATUS", st, pose_time(N_POSES - 1) + 5000)
        w.write("TANDEM_STATUS", b"\x00" * 12, pose_time(N_POSES - 1) + 6000)     # wrong fingerprint
    if corrupt_tail:
        with open(path, "ab") as f:
            f.write(b"\xed\xa1\xda\x01" + b"\x00" * 10)                # a cut-off event


class Analyze(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.log = os.path.join(self.dir.name, "run.lcmlog")
        write_run(self.log)

    def tearDown(self):
        self.dir.cleanup()

    def test_numbers_of_the_synthetic_run(self):
        rep = analyze_log(self.log)
        self.assertFalse(rep["empty"])
        ch = rep["channels"]
        self.assertEqual({c: s["events"] for c, s in ch.items()},
                         {"TANDEM_HUMAN_POSE": 60, "TANDEM_JOINT_TARGET": 60, "TANDEM_TASK_BELIEF": 6,
                          "TANDEM_STATUS": 3})
        pose = ch["TANDEM_HUMAN_POSE"]
        self.assertEqual(pose["type"], "human_pose_t")
        span = (pose_time(59) - pose_time(0)) / 1e6
        self.assertAlmostEqual(pose["span_s"], span, places=12)
        self.assertAlmostEqual(pose["rate_hz"], 59 / span, places=9)
        self.assertAlmostEqual(pose["gap_ms"]["p50"], 10.0, places=9)
        self.assertAlmostEqual(pose["gap_ms"]["max"], 100.0, places=9)
        self.assertEqual(pose["long_gaps"]["count"], 1)
        self.assertAlmostEqual(pose["long_gaps"]["largest"][0]["at_s"], (pose_time(39) - pose_time(0)) / 1e6)
        lat = rep["latency_ms"]["message_utimes"]
        self.assertEqual(lat["n"], 60)
        self.assertAlmostEqual(lat["mean"], sum(LATENCY_US) / 60 / 1e3, places=12)
        self.assertAlmostEqual(lat["max"], 1.56, places=12)
        self.assertAlmostEqual(lat["min"], 1.5, places=12)
        log_lat = rep["latency_ms"]["log_times"]          # both logged 0.1 ms after their utime
        self.assertAlmostEqual(log_lat["mean"], lat["mean"], places=9)
        t = rep["targets"]
        self.assertEqual(t["modes"], {"tracking": 60})
        self.assertEqual(t["with_limit_flags"], 3)
        self.assertEqual(t["limit_flags"], {"yumi_joint_3_r:position": 2, "yumi_joint_3_r:velocity": 2,
                                            "yumi_joint_7_l:workspace": 1})
        d = rep["daemon"]
        self.assertEqual(d["rejected_total"], 5)
        self.assertEqual(d["rejected"]["stale"], 2)
        self.assertEqual(d["rejected_in_log"], 5)
        self.assertEqual([s["state"] for s in d["states"]], ["waiting for human", "tracking"])
        self.assertEqual(d["limits"]["limit_workspace"], 1)
        self.assertEqual((d["poses_gated"], d["reacquisitions"], d["foreign_targets"]), (4, 1, 10))
        self.assertEqual(d["poses_slipped"], 3)
        cmd = rep["commanders"]["TANDEM_JOINT_TARGET"]
        self.assertEqual([(c["commander_id"], c["targets"]) for c in cmd], [(7, 50), (9, 10)])
        self.assertAlmostEqual(cmd[1]["first_s"], (pose_time(50) + LATENCY_US[50] + 100 - T0 + 5000) / 1e6, places=9)
        k = rep["tasks"]
        self.assertEqual(k["final_decision"], "handover")
        self.assertEqual([(c["decision"], c["name"]) for c in k["decision_changes"]], [(-1, "unknown"), (0, "handover")])
        self.assertAlmostEqual(k["decision_changes"][1]["probability"], 0.5, places=12)
        self.assertEqual(rep["undecodable"], {"TANDEM_STATUS": {"fingerprint": 1, "undecodable": 0}})
        text = format_report(rep)
        for s in ("TANDEM_JOINT_TARGET", "human_pose_t", "rejected 5", "handover", "yumi_joint_7_l:workspace 1",
                  "wrong fingerprint", "WARNING: 2 commanders", "4 poses gated", "saw 10 joint targets"):
            self.assertIn(s, text)
        print(text)

    def test_cli_text_json_empty_and_corrupt(self):
        def run(*args):
            return subprocess.run([sys.executable, "-m", "tandem_client"] + list(args), capture_output=True,
                                  text=True, cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        r = run("analyze", self.log, "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        rep = json.loads(r.stdout)
        self.assertEqual(rep["channels"]["TANDEM_JOINT_TARGET"]["events"], 60)
        empty = os.path.join(self.dir.name, "empty.lcmlog")
        open(empty, "wb").close()
        r = run("analyze", empty)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("empty log", r.stdout)
        self.assertTrue(json.loads(run("analyze", empty, "--json").stdout)["empty"])
        junk = os.path.join(self.dir.name, "junk.lcmlog")
        with open(junk, "wb") as f:
            f.write(os.urandom(5000).replace(b"\xed\xa1\xda\x01", b"xxxx"))
        r = run("analyze", junk)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("empty log", r.stdout)
        self.assertIn("skipped_bytes 5000", r.stdout)
        self.assertNotIn("Traceback", r.stderr)
        cut = os.path.join(self.dir.name, "cut.lcmlog")
        write_run(cut, corrupt_tail=True)
        r = run("analyze", cut)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("log problems (skipped): truncated 1", r.stdout)
        self.assertIn("warning", r.stderr)
        self.assertNotIn("Traceback", r.stderr)
        r = run("analyze", os.path.join(self.dir.name, "missing.lcmlog"))
        self.assertEqual(r.returncode, 1)
        self.assertIn("cannot read", r.stderr)


def _points(d):
    return d.count("L") + 1


class Plots(unittest.TestCase):
    def test_each_svg_parses_with_the_expected_series(self):
        with tempfile.TemporaryDirectory() as d:
            log = os.path.join(d, "run.lcmlog")
            write_run(log)
            out = plot_log(log, os.path.join(d, "plots"))
            self.assertEqual(sorted(out), ["human_trajectory.svg", "joint_targets.svg", "latency.svg", "skipped",
                                           "task_probabilities.svg"])
            self.assertEqual(list(out["skipped"]), ["joint_preview.svg"])       # no previews in this run

            def parse(name):
                root = ET.parse(os.path.join(d, "plots", name)).getroot()
                series = [p for p in root.iter(NS + "path") if p.get("class") == "series"]
                bands = [p for p in root.iter(NS + "path") if p.get("class") == "band"]
                bars = [r for r in root.iter(NS + "rect") if r.get("class") == "bar"]
                return series, bands, bars

            s, b, _ = parse("joint_targets.svg")
            self.assertEqual((len(s), len(b)), (14, 14))
            self.assertEqual({_points(p.get("d")) for p in s}, {60})
            self.assertEqual({_points(p.get("d")) for p in b}, {120})     # upper and lower edge
            s, b, _ = parse("human_trajectory.svg")
            self.assertEqual((len(s), len(b)), (4, 3))
            self.assertEqual({_points(p.get("d")) for p in s}, {60})
            s, _, bars = parse("task_probabilities.svg")
            self.assertEqual(len(s), 3)
            self.assertEqual({_points(p.get("d")) for p in s}, {6})
            self.assertEqual(len(bars), 3)
            _, _, bars = parse("latency.svg")
            self.assertEqual(len(bars), out["latency.svg"]["bars"])
            heights = [float(r.get("height")) for r in bars]
            self.assertEqual(sum(1 for h in heights if h > 0) >= 2, True)

    def test_log_without_targets_skips_those_plots(self):
        with tempfile.TemporaryDirectory() as d:
            log = os.path.join(d, "poses.lcmlog")
            with EventLogWriter(log) as w:
                for k in range(5):
                    p = msgs.human_pose_t()
                    p.seq = k
                    w.write("TANDEM_HUMAN_POSE", p, T0 + k)
            out = plot_log(log, d)
            self.assertEqual(list(k for k in out if k != "skipped"), ["human_trajectory.svg"])
            self.assertEqual(sorted(out["skipped"]), ["joint_preview.svg", "joint_targets.svg", "latency.svg",
                                                   "task_probabilities.svg"])
            empty = os.path.join(d, "empty.lcmlog")
            open(empty, "wb").close()
            self.assertEqual(plot_log(empty, d), {"skipped": {"*": "empty log"}})


class Truth(unittest.TestCase):
    """analyze/plot --truth: the targets against a ground-truth CSV aligned at the first pose."""

    def test_rmse_against_a_linear_truth_and_the_dashed_overlay(self):
        with tempfile.TemporaryDirectory() as d:
            log, truth = os.path.join(d, "run.lcmlog"), os.path.join(d, "truth.csv")
            write_run(log)
            # truth of yumi_joint_1_r = τ [rad] at τ s after the first pose; yumi_joint_2_r = 0.1
            with open(truth, "w") as f:
                f.write("t_s,yumi_joint_1_r,yumi_joint_2_r,hand_x\n")
                for k in range(101):
                    f.write("%.2f,%.2f,0.1,0\n" % (0.01 * k, 0.01 * k))
            rep = analyze_log(log, truth=read_truth(truth))
            # target k at τ_k = (pose_time(k) + latency_k − T0) / 1e6 commands 0.01 k on joint 0
            # and 0.1 + 0.01 k on joint 1 (JOINTS order: 1_r, 2_r, ...)
            e0, e1 = [], []
            for k in range(N_POSES):
                tau = (pose_time(k) + LATENCY_US[k] - T0) / 1e6
                e0.append(0.01 * k - tau)
                e1.append(0.1 + 0.01 * k - 0.1)
            r0 = math.sqrt(sum(x * x for x in e0) / N_POSES)
            r1 = math.sqrt(sum(x * x for x in e1) / N_POSES)
            tr = rep["truth"]
            self.assertEqual(tr["joints"], 2)
            self.assertEqual(tr["targets_compared"], N_POSES)
            self.assertAlmostEqual(tr["rmse_per_joint_rad"]["yumi_joint_1_r"], r0, places=9)
            self.assertAlmostEqual(tr["rmse_per_joint_rad"]["yumi_joint_2_r"], r1, places=9)
            self.assertAlmostEqual(tr["rmse_rad"], math.sqrt((r0 ** 2 + r1 ** 2) / 2), places=9)
            self.assertIn("targets against the truth: RMSE", format_report(rep))
            out = plot_log(log, os.path.join(d, "plots"), truth=read_truth(truth))
            self.assertEqual(out["joint_targets.svg"]["series"], 16)
            root = ET.parse(os.path.join(d, "plots", "joint_targets.svg")).getroot()
            dashed = [q for q in root.iter(NS + "path") if q.get("class") == "series" and q.get("stroke-dasharray")]
            self.assertEqual(len(dashed), 2)
            self.assertEqual({_points(q.get("d")) for q in dashed}, {N_POSES})
            with open(truth, "w") as f:
                f.write("t_s,hand_x\n0,0\n1,1\n")
            with self.assertRaises(Exception) as cm:
                read_truth(truth)
            self.assertIn("no YuMi joint columns", str(cm.exception))



if __name__ == "__main__":
    unittest.main()

"""analyze and plot of joint_preview_t (tandemd --preview-points K) on synthetic logs written with
the client's own EventLogWriter and lcm-gen encoders: targets every 4 ms with seq, a preview
every 100 ms continuing one of them with K = 250 points. Every expected number is computed here
from the log's construction (not by the analysis' functions): exact continuations (RMSE 0,
±2σ coverage 1), a constant 0.01 rad offset (RMSE 0.01, coverage 1 with σ = 6 mm), an error
that varies with preview, joint and horizon (RMSE and coverage from their definitions), the
previews near the end of the log whose targets are not in it (missing), a slot without a target
(off slot), two commanders with the same seqs, limit flags per kind, non-finite and negative
values; the SVG with its panels, lines, bands and points; the CLI and the listen line."""

import json
import math
import os
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET

from tandem_client import analyze_log, cli, format_report, msgs, plot_log
from tandem_client.analysis import JOINTS
from tandem_client.eventlog import EventLogWriter

NS = "{http://www.w3.org/2000/svg}"
T0 = 1_700_000_000_000_000
PERIOD_US = 4000
N_TARGETS = 1000               # 4 s of targets at 250 Hz
K = 250                        # 1 s of preview
EVERY = 25                     # a preview every 25 targets (100 ms)
FIRST = 3                      # preview m continues target seq 25 m + 3
DRIVEN = range(7)              # the right arm; the left arm is not driven (sigma 0)
# the point of each default horizon: point j is (j + 1) periods ahead (0.25 s -> 62.5: 63 periods)
POINT_OF = {0.1: 24, 0.25: 62, 0.5: 124, 1.0: 249}
PKG_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def q(seq, a, commander=7):
    """The published target of joint a at target seq (commander 9 is 1 rad off commander 7)."""
    return 0.1 * a + 0.3 * math.sin(0.002 * seq * (a + 1)) + (1.0 if commander == 9 else 0.0)


def growing_sigma(j, a):
    return 0.002 + 0.00002 * j


def write_log(path, err=lambda m, j, a: 0.0, sig=growing_sigma, commanders=(7,), gap_at=None, flags=None,
              damage=None, points=K):
    """Targets (seq 0..N_TARGETS-1) and previews of ``points`` points of each commander on the
    default channels.

    Target k of commander c goes out in slot k (k + 1 from ``gap_at`` on: a slot without a
    target) at a phase that varies within the slot. Preview m continues target 25 m + 3
    (+ 12 for the second commander): point j = the target seq + j + 1 + err(m, j, a), sigma
    sig(j, a) on the driven joints; the other joints carry 5 rad and sigma 0. ``flags``:
    {(m, j, joint): value}; ``damage``: {(m, "position"|"sigma", j, joint): value}."""
    events = []
    for ci, cid in enumerate(commanders):
        utime = {}
        for k in range(N_TARGETS):
            slot = k + (1 if gap_at is not None and k >= gap_at else 0)
            phase = 300 + 137 * (k % 11) if gap_at is None else (800 if k >= gap_at else 300)
            j = msgs.joint_target_t()
            j.utime = T0 + PERIOD_US * slot + phase + 5 * ci
            j.seq, j.pose_seq, j.pose_utime, j.task_id, j.mode = k, k, j.utime - 1500, 0, 1
            j.position = [q(k, a, cid) for a in range(14)]
            j.sigma = [0.001 if a in DRIVEN else 0.0 for a in range(14)]
            j.valid, j.commander_id = True, cid
            utime[k] = j.utime
            events.append((j.utime + 50, "TANDEM_JOINT_TARGET", j))
        m = 0
        while FIRST + 12 * ci + EVERY * m < N_TARGETS:
            s = FIRST + 12 * ci + EVERY * m
            p = msgs.joint_preview_t()
            p.utime, p.seq, p.target_seq, p.task_id, p.mode = utime[s] + 700, m, s, 0, 1
            p.period_s, p.points, p.commander_id = PERIOD_US / 1e6, points, cid
            p.position = [[q(s + j + 1, a, cid) + err(m, j, a) if a in DRIVEN else 5.0 for a in range(14)]
                          for j in range(points)]
            p.sigma = [[sig(j, a) if a in DRIVEN else 0.0 for a in range(14)] for j in range(points)]
            p.limit_flags = [[(flags or {}).get((m, j, a), 0) for a in range(14)] for j in range(points)]
            for (dm, what, dj, da), v in (damage or {}).items():
                if dm == m:
                    getattr(p, what)[dj][da] = v
            events.append((p.utime + 100, "TANDEM_JOINT_PREVIEW", p))
            m += 1
    events.sort(key=lambda e: e[0])
    with EventLogWriter(path) as w:
        for t, c, msg in events:
            w.write(c, msg, t)
    return events


def previews_of(events):
    return [(t, m) for t, c, m in events if c == "TANDEM_JOINT_PREVIEW"]


def expected_accuracy(previews, j, err, sig, n_targets=N_TARGETS):
    """RMSE, max |error| and ±2σ coverage at point j over the previews whose target seq
    target_seq + j + 1 was published, from the construction; and how many were missing."""
    e2, inside, worst, n, missing = 0.0, 0, 0.0, 0, 0
    for m, (_, p) in enumerate(previews):
        if p.target_seq + j + 1 >= n_targets:
            missing += 1
            continue
        for a in DRIVEN:
            e = err(m, j, a)
            e2 += e * e
            inside += abs(e) <= 2 * sig(j, a)
            worst = max(worst, abs(e))
            n += 1
    return math.sqrt(e2 / n), worst, inside / n, len(previews) - missing, missing


def varying_err(m, j, a):
    return 0.01 * ((m + a) % 5 - 2) * (j + 1) / K


class Analyze(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.log = os.path.join(self.dir.name, "preview.lcmlog")

    def tearDown(self):
        self.dir.cleanup()

    def test_exact_continuations_counts_flags_and_sigma_growth(self):
        flags = {(2, j, 3): 1 | 2 for j in range(100, 110)}          # 10 points: position + velocity
        flags[(5, 249, 9)] = 8                                         # workspace on a non-driven joint
        flags[(6, 0, 0)] = flags[(6, 0, 1)] = 4                        # one point, two joints: acceleration
        events = write_log(self.log, flags=flags)
        pv = previews_of(events)
        self.assertEqual(len(pv), 40)
        rep = analyze_log(self.log)
        p = rep["previews"]
        self.assertEqual(rep["channels"]["TANDEM_JOINT_PREVIEW"]["type"], "joint_preview_t")
        self.assertEqual(p["count"], 40)
        self.assertEqual(p["channels"], ["TANDEM_JOINT_PREVIEW"])
        span = (pv[-1][0] - pv[0][0]) / 1e6
        self.assertAlmostEqual(p["rate_hz"], 39 / span, places=9)
        self.assertAlmostEqual(p["rate_hz"], 10.0, delta=0.01)
        self.assertEqual(p["points"], {"min": 250, "max": 250})
        self.assertEqual(p["period_s"], {"min": 0.004, "max": 0.004})
        self.assertAlmostEqual(p["ahead_s"], 1.0, places=12)
        self.assertEqual(p["modes"], {"tracking": 40})
        self.assertEqual((p["nonfinite_values"], p["negative_sigma"], p["malformed"]), (0, 0, 0))
        self.assertEqual(p["driven_joints"], JOINTS[:7])
        self.assertEqual(p["points_with_limit_flags"], 12)
        self.assertEqual(p["limit_flags"], {"position": 10, "velocity": 10, "acceleration": 1, "workspace": 1})
        growth = (0.002 + 0.00002 * 249) / 0.002
        self.assertEqual(p["sigma_growth"]["n"], 40)
        self.assertAlmostEqual(p["sigma_growth"]["p50"], growth, places=12)
        self.assertAlmostEqual(p["sigma_growth"]["max"], growth, places=12)
        self.assertEqual([c["commander_id"] for c in p["commanders"]["TANDEM_JOINT_PREVIEW"]], [7])
        acc = p["accuracy"]
        self.assertEqual([a["horizon_s"] for a in acc], [0.1, 0.25, 0.5, 1.0])
        for a in acc:
            j = POINT_OF[a["horizon_s"]]
            _, _, _, compared, missing = expected_accuracy(pv, j, lambda m, j, a: 0.0, growing_sigma)
            self.assertAlmostEqual(a["ahead_s"], (j + 1) * 0.004, places=12)
            self.assertEqual((a["previews"], a["missing"], a["off_slot"]), (compared, missing, 0))
            self.assertEqual(a["pairs"], 7 * compared)
            self.assertLess(a["rmse_rad"], 1e-15)
            self.assertEqual(a["within_2sigma"], 1.0)
            self.assertEqual(sorted(a["rmse_per_joint_rad"]), sorted(JOINTS[:7]))
        # 0.1 s: only the last preview (target 978 + 25 > 999) misses; 1 s: those after target 749
        self.assertEqual([(a["previews"], a["missing"]) for a in acc], [(39, 1), (38, 2), (35, 5), (30, 10)])
        text = format_report(rep)
        for s in ("joint previews: 40 on TANDEM_JOINT_PREVIEW, 10.00 Hz; K = 250 points every 4.000 ms "
                  "(1.000 s ahead); tracking 40; 7 driven joints; non-finite values 0, negative sigmas 0",
                  "preview limit flags: 12 points (position 10, velocity 10, acceleration 1, workspace 1)",
                  "median 3.49, max 3.49 over 40 previews",
                  "  0.252 s ahead: RMSE 0.0000 rad, max 0.0000, 100.0% within ±2σ (38 previews, 266 joint values; "
                  "2 missing, 0 off their slot)"):
            self.assertIn(s, text)
        self.assertNotIn("WARNING", text)
        print(text)

    def test_constant_offset_of_10_mrad(self):
        events = write_log(self.log, err=lambda m, j, a: 0.01, sig=lambda j, a: 0.006)
        rep = analyze_log(self.log)
        acc = rep["previews"]["accuracy"]
        self.assertEqual(len(acc), 4)
        for a in acc:
            self.assertAlmostEqual(a["rmse_rad"], 0.01, places=14)
            self.assertAlmostEqual(a["max_abs_rad"], 0.01, places=14)
            self.assertEqual(a["within_2sigma"], 1.0)                  # 2σ = 12 mrad covers 10 mrad
            for v in a["rmse_per_joint_rad"].values():
                self.assertAlmostEqual(v, 0.01, places=14)
        self.assertEqual(rep["previews"]["sigma_growth"]["p50"], 1.0)
        self.assertIn("RMSE 0.0100 rad, max 0.0100, 100.0% within ±2σ", format_report(rep))
        # the same offset with σ = 4 mm (2σ = 8 mrad): never inside
        write_log(self.log, err=lambda m, j, a: 0.01, sig=lambda j, a: 0.004)
        for a in analyze_log(self.log)["previews"]["accuracy"]:
            self.assertAlmostEqual(a["rmse_rad"], 0.01, places=14)
            self.assertEqual(a["within_2sigma"], 0.0)
        self.assertEqual(len(previews_of(events)), 40)

    def test_error_varying_with_preview_joint_and_horizon(self):
        events = write_log(self.log, err=varying_err)
        pv = previews_of(events)
        acc = analyze_log(self.log)["previews"]["accuracy"]
        cover = []
        for a in acc:
            j = POINT_OF[a["horizon_s"]]
            rmse, worst, inside, compared, missing = expected_accuracy(pv, j, varying_err, growing_sigma)
            self.assertAlmostEqual(a["rmse_rad"], rmse, places=14)
            self.assertAlmostEqual(a["max_abs_rad"], worst, places=14)
            self.assertAlmostEqual(a["within_2sigma"], inside, places=14)
            self.assertEqual((a["previews"], a["missing"]), (compared, missing))
            cover.append(inside)
        # 2σ grows from 4.96 to 13.96 mrad, |error| from 0..2 to 0..20 mrad (in 5 steps): all
        # inside at 0.1 s, the ±2 steps outside from 0.5 s on
        self.assertEqual(cover[0], 1.0)
        self.assertLess(cover[-1], 0.7)
        self.assertGreater(cover[-1], 0.5)

    def test_a_slot_without_a_target_is_left_out_as_off_slot(self):
        events = write_log(self.log, gap_at=500)
        pv = previews_of(events)
        acc = analyze_log(self.log)["previews"]["accuracy"]
        for a in acc:
            j = POINT_OF[a["horizon_s"]]
            # the previews from before the gap whose point j is after it: its target went out a
            # period (and 500 µs) later than the slot the preview was for
            across = sum(1 for _, p in pv if p.target_seq < 500 <= p.target_seq + j + 1 < N_TARGETS)
            _, _, _, compared, missing = expected_accuracy(pv, j, lambda m, j, a: 0.0, growing_sigma)
            self.assertGreater(across, 0)
            self.assertEqual((a["off_slot"], a["previews"], a["missing"]), (across, compared - across, missing))
            self.assertLess(a["rmse_rad"], 1e-15)

    def test_two_commanders_with_the_same_seqs_are_kept_apart(self):
        events = write_log(self.log, commanders=(7, 9))
        rep = analyze_log(self.log)
        p = rep["previews"]
        self.assertEqual(p["count"], len(previews_of(events)))
        cmd = p["commanders"]["TANDEM_JOINT_PREVIEW"]
        self.assertEqual([(c["commander_id"], c["previews"]) for c in cmd], [(7, 40), (9, 40)])
        self.assertEqual([(c["commander_id"], c["targets"]) for c in rep["commanders"]["TANDEM_JOINT_TARGET"]],
                         [(7, 1000), (9, 1000)])
        for a in p["accuracy"]:
            self.assertLess(a["rmse_rad"], 1e-15)                       # each against its own targets
            self.assertEqual(a["within_2sigma"], 1.0)
        text = format_report(rep)
        self.assertIn("WARNING: 2 commanders published joint previews on TANDEM_JOINT_PREVIEW: id 7: 40 previews", text)
        self.assertIn("WARNING: 2 commanders published joint targets on TANDEM_JOINT_TARGET", text)

    def test_nonfinite_and_negative_values_are_counted_and_left_out(self):
        damage = {(0, "position", 24, 2): float("nan"), (1, "sigma", 24, 3): float("inf"),
                  (3, "sigma", 30, 4): -0.001}
        write_log(self.log, damage=damage)
        p = analyze_log(self.log)["previews"]
        self.assertEqual((p["nonfinite_values"], p["negative_sigma"]), (2, 1))
        a = p["accuracy"][0]
        self.assertEqual(a["horizon_s"], 0.1)
        self.assertEqual(a["pairs"], 7 * 39 - 2)                       # the NaN point and the infinite sigma
        self.assertLess(a["rmse_rad"], 1e-15)
        self.assertEqual(p["accuracy"][1]["pairs"], 7 * 38)

    def test_short_previews_get_their_own_end_as_horizon_and_no_previews_no_section(self):
        # 40 points (0.16 s): the horizons 0.1 s and the end, 0.16 s
        events = write_log(self.log, err=lambda m, j, a: 0.002 * (j + 1) / 40, points=40)
        acc = analyze_log(self.log)["previews"]["accuracy"]
        self.assertEqual([a["horizon_s"] for a in acc], [0.1, 40 * 0.004])
        self.assertAlmostEqual(acc[0]["rmse_rad"], 0.002 * 25 / 40, places=14)
        self.assertAlmostEqual(acc[1]["rmse_rad"], 0.002, places=14)
        self.assertEqual(acc[1]["previews"], sum(1 for _, p in previews_of(events) if p.target_seq + 40 < N_TARGETS))
        with EventLogWriter(self.log) as w:
            w.write("TANDEM_JOINT_TARGET", msgs.joint_target_t(), T0)
        rep = analyze_log(self.log)
        self.assertNotIn("previews", rep)
        self.assertNotIn("joint previews", format_report(rep))

    def test_cli_json_and_listen_line(self):
        events = write_log(self.log, err=lambda m, j, a: 0.01, sig=lambda j, a: 0.006)
        r = subprocess.run([sys.executable, "-m", "tandem_client", "analyze", self.log, "--json"],
                           capture_output=True, text=True, cwd=PKG_DIR)
        self.assertEqual(r.returncode, 0, r.stderr)
        rep = json.loads(r.stdout)
        self.assertEqual(rep["previews"]["count"], 40)
        self.assertAlmostEqual(rep["previews"]["accuracy"][3]["rmse_rad"], 0.01, places=14)
        p = previews_of(events)[0][1]
        line = cli._summary_line("TANDEM_JOINT_PREVIEW", msgs.decode(p.encode()), T0)
        self.assertIn("TANDEM_JOINT_PREVIEW joint_preview_t seq 0 target_seq 3 mode 1 task 0 K 250 period 4.000 ms",
                      line)
        self.assertIs(msgs.CHANNELS["TANDEM_JOINT_PREVIEW"], msgs.joint_preview_t)


def _points(d):
    return d.count("L") + 1


class Plot(unittest.TestCase):
    def test_joint_preview_svg(self):
        with tempfile.TemporaryDirectory() as d:
            log = os.path.join(d, "preview.lcmlog")
            write_log(log)
            out = plot_log(log, os.path.join(d, "plots"))
            self.assertEqual(sorted(out["skipped"]), ["human_trajectory.svg", "task_probabilities.svg"])
            # 40 previews, every 5th drawn: 8; 7 driven joints
            self.assertEqual(out["joint_preview.svg"], {"panels": 7, "series": 7 * 9, "bands": 7 * 8,
                                                        "previews": 8, "points": N_TARGETS})
            root = ET.parse(os.path.join(d, "plots", "joint_preview.svg")).getroot()
            series = [p for p in root.iter(NS + "path") if p.get("class") == "series"]
            bands = [p for p in root.iter(NS + "path") if p.get("class") == "band"]
            self.assertEqual(len(series), 63)
            self.assertEqual(len(bands), 56)
            target_lines = [p for p in series if p.get("stroke") == "#d62728"]
            preview_lines = [p for p in series if p.get("stroke") == "#1f77b4"]
            self.assertEqual(len(target_lines), 7)
            self.assertEqual({_points(p.get("d")) for p in target_lines}, {N_TARGETS})
            self.assertEqual(len(preview_lines), 56)
            self.assertEqual({_points(p.get("d")) for p in preview_lines}, {K + 1})      # origin + K points
            self.assertEqual({_points(p.get("d")) for p in bands}, {2 * K})
            texts = [t.text for t in root.iter(NS + "text")]
            self.assertIn("yumi_joint_1_r (right arm)", texts)
            self.assertNotIn("yumi_joint_1_l (left arm)", texts)             # not driven
            for s in ("preview", "preview ±2σ", "published target"):
                self.assertIn(s, texts)
            self.assertEqual(sum(1 for g in root.iter(NS + "g") if g.get("class") == "axes"), 7)
            self.assertTrue(any(t and t.startswith("joint previews with ±2σ (8 of 40 previews drawn, every 5")
                                for t in texts))
            r = subprocess.run([sys.executable, "-m", "tandem_client", "plot", log, "-o", os.path.join(d, "cli")],
                               capture_output=True, text=True, cwd=PKG_DIR)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("joint_preview.svg (panels 7, series 63, bands 56, previews 8, points 1000)", r.stdout)


if __name__ == "__main__":
    unittest.main()

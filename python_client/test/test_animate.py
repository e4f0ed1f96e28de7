"""The animated replay (``animate``) and the forward kinematics it draws with (``urdf_fk``).

FK is checked against references that do not go through :mod:`tandem_client.urdf_fk`'s own
matrix code: KDL's positions of the fact sheet (../shared/yumi-kinematics.md §3.4, also
test/validate/test_urdf_chain.cpp; the C++ ``tandem`` CLI has no FK command to ask), a planar
arm solved by hand, an independent quaternion FK over seeded random configurations, the
rotation of the downstream joints about a joint's axis, and finite differences for the Jacobian.

The page is built from a synthetic log written with the client's own encoders (no daemon), and
then rendered by a real browser, Debian's ``chromium`` headless: the drawn arm positions read
back from the DOM equal the FK of the target in effect at that time, the hand is the last
pose, the mode and task are the target's, playback advances at the speed asked, and the
screenshot shows the arms and the hand (the PNG decoded with zlib + struct). The browser part
skips with a message when ``chromium`` is not installed (scripts/debian-packages-test.txt lists it).
"""

import html.parser
import json
import math
import os
import pathlib
import random
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET
import zlib

from tandem_client import msgs
from tandem_client.analysis import JOINTS
from tandem_client.animate import ARMS, animate_log, arm_chains, default_urdf
from tandem_client.errors import InputError
from tandem_client.eventlog import EventLogWriter, read_events
from tandem_client.urdf_fk import load_urdf

PKG_DIR = pathlib.Path(__file__).resolve().parent.parent
URDF = str(PKG_DIR.parent / "urdf" / "yumi.urdf")
T0 = 1_700_000_000_000_000
REST = [0.0, -2.268928, 2.356194, 0.523599, 0.0, 0.698132, 0.0]      # the synthetic hand-over's rest pose
DIRECTION = [1.0, 0.5, -0.5, 0.8, 0.3, -0.4, 0.6]                     # how the right arm moves while tracking
TASKS = ["handover_mid", "handover_low"]


# ---------------------------------------------------------------------------------------------
# Forward kinematics


def quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)


def quat_axis(axis, angle):
    n = math.sqrt(sum(a * a for a in axis))
    s = math.sin(angle / 2)
    return (math.cos(angle / 2),) + tuple(s * a / n for a in axis)


def quat_rotate(q, v):
    w, x, y, z = quat_mul(quat_mul(q, (0.0,) + tuple(v)), (q[0], -q[1], -q[2], -q[3]))
    return (x, y, z)


def quaternion_fk(urdf_path, base, tip, q):
    """An FK of the test's own, from the URDF text: quaternions (rpy as yaw·pitch·roll about the
    fixed axes), no matrix. Returns the positions of the link frames after the base."""
    root = ET.parse(urdf_path).getroot()
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    chain, link = [], tip
    while link != base:
        j = by_child[link]
        chain.append(j)
        link = j.find("parent").get("link")
    rot, pos, out = (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), []
    for j in reversed(chain):
        o = j.find("origin")
        xyz = [float(v) for v in o.get("xyz").split()]
        r, p, y = [float(v) for v in o.get("rpy").split()]
        pos = tuple(a + b for a, b in zip(pos, quat_rotate(rot, xyz)))
        rpy = quat_mul(quat_axis((0, 0, 1), y), quat_mul(quat_axis((0, 1, 0), p), quat_axis((1, 0, 0), r)))
        rot = quat_mul(rot, rpy)
        if j.get("type") == "revolute":
            rot = quat_mul(rot, quat_axis([float(v) for v in j.find("axis").get("xyz").split()], q[j.get("name")]))
        out.append(pos)
    return out


def rotate_about(point, origin, axis, angle):
    """``point`` turned by ``angle`` about the line through ``origin`` along unit ``axis`` (Rodrigues)."""
    v = [a - b for a, b in zip(point, origin)]
    c, s = math.cos(angle), math.sin(angle)
    kxv = (axis[1] * v[2] - axis[2] * v[1], axis[2] * v[0] - axis[0] * v[2], axis[0] * v[1] - axis[1] * v[0])
    kv = sum(a * b for a, b in zip(axis, v))
    return tuple(o + vi * c + k * s + a * kv * (1 - c) for o, vi, k, a in zip(origin, v, kxv, axis))


PLANAR = """<?xml version="1.0"?>
<robot name="planar">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="tool"/><link name="other"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0" rpy="0 0 1.5707963267948966"/><axis xyz="0 0 2"/>
    <limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="0.5 0 0"/></joint>
  <joint name="free" type="floating"><parent link="base"/><child link="other"/></joint>
</robot>
"""


class ForwardKinematics(unittest.TestCase):
    def test_yumi_matches_kdl_regression_values(self):
        # KDL ChainFkSolverPos_recursive, yumi_body -> yumi_link_7_*, from the fact sheet §3.4
        ref = {("r", 0.0): (0.564465, 0.00153031, 0.418386), ("r", 0.3): (0.35884, 0.207623, 0.472693),
               ("l", 0.0): (0.564597, -0.000648654, 0.417407), ("l", 0.3): (0.402521, 0.0841543, 0.184503)}
        robot = load_urdf(URDF)
        for (side, q), p in ref.items():
            chain = robot.chain("yumi_body", "yumi_link_7_" + side)
            self.assertEqual(chain.movable, ["yumi_joint_%s_%s" % (a, side) for a in (1, 2, 7, 3, 4, 5, 6)])
            tip = chain.points([q] * 7)[-1]
            for a, b in zip(tip, p):
                self.assertAlmostEqual(a, b, delta=1e-5, msg="%s arm, q = %g" % (side, q))

    def test_planar_arm_by_hand(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "planar.urdf")
            with open(path, "w") as f:
                f.write(PLANAR)
            chain = load_urdf(path).chain("base", "tool")
            self.assertEqual(chain.movable, ["j1", "j2"])
            # zero angles: the origins add up, j2's yaw of 90 degrees turns the tool offset to +y
            cases = {(0.0, 0.0): [(0, 0, 0.5), (1, 0, 0.5), (1, 0.5, 0.5)],
                     (math.pi / 2, 0.0): [(0, 0, 0.5), (0, 1, 0.5), (-0.5, 1, 0.5)],
                     (0.0, math.pi / 2): [(0, 0, 0.5), (1, 0, 0.5), (0.5, 0, 0.5)],   # axis 0 0 2 normalised
                     (math.pi, -math.pi / 2): [(0, 0, 0.5), (-1, 0, 0.5), (-1.5, 0, 0.5)]}
            for q, want in cases.items():
                got = chain.points(q)
                for g, w in zip(got, want):
                    for a, b in zip(g, w):
                        self.assertAlmostEqual(a, b, places=12, msg="q = %s" % (q,))
            self.assertEqual(chain.points({"j1": math.pi / 2, "j2": 0.0}), chain.points([math.pi / 2, 0.0]))
            # the tool moves along +y at j1 = 0 when j1 turns, at distance 1.5
            J = chain.position_jacobian([0.0, 0.0])
            self.assertEqual([[round(v, 12) for v in row] for row in J], [[-0.5, -0.5], [1.0, 0.0], [0.0, 0.0]])
            with self.assertRaisesRegex(InputError, "floating"):
                load_urdf(path).chain("base", "other")
            with self.assertRaisesRegex(InputError, "not an ancestor"):
                load_urdf(path).chain("tool", "l1")
            with self.assertRaisesRegex(InputError, "no link 'nope'"):
                load_urdf(path).chain("base", "nope")
            with self.assertRaisesRegex(InputError, "2 joint values for 2|1 joint values for 2"):
                chain.points([0.0])
            with self.assertRaisesRegex(InputError, "no value for joint j2"):
                chain.points({"j1": 0.0})
            with open(path, "w") as f:
                f.write("<robot><link name='a'/><joint name='j' type='revolute'><parent link='a'/>"
                        "<child link='b'/></joint></robot>")
            with self.assertRaisesRegex(InputError, "no link 'b'"):
                load_urdf(path)
            with open(path, "w") as f:
                f.write("not xml")
            with self.assertRaisesRegex(InputError, "not XML"):
                load_urdf(path)
            with self.assertRaisesRegex(InputError, "cannot read"):
                load_urdf(os.path.join(d, "missing.urdf"))

    def test_yumi_equals_an_independent_quaternion_fk(self):
        robot, rng = load_urdf(URDF), random.Random(20)
        worst = 0.0
        for side in "rl":
            chain = robot.chain("yumi_body", "gripper_%s_base" % side)
            for _ in range(50):
                q = {n: rng.uniform(-2.5, 2.5) for n in chain.movable}
                for a, b in zip(chain.points(q), quaternion_fk(URDF, "yumi_body", "gripper_%s_base" % side, q)):
                    worst = max(worst, max(abs(x - y) for x, y in zip(a, b)))
        self.assertLess(worst, 1e-12)

    def test_a_joint_turned_by_90_degrees_turns_what_follows_about_its_axis(self):
        robot = load_urdf(URDF)
        q0 = [0.2, -1.0, 0.7, 0.3, -0.4, 0.9, 0.1]
        for side in "rl":
            chain = robot.chain("yumi_body", "gripper_%s_base" % side)
            before = chain.frames(q0)
            for i in range(7):
                q = list(q0)
                q[i] += math.pi / 2
                after = chain.points(q)
                f = before[i + 1]                       # the link that joint i moves
                axis = [sum(f.R[r][c] * f.joint.axis[c] for c in range(3)) for r in range(3)]
                for k, (a, b) in enumerate(zip([g.p for g in before[1:]], after)):
                    want = a if k <= i else rotate_about(a, f.p, axis, math.pi / 2)
                    for x, y in zip(want, b):
                        self.assertAlmostEqual(x, y, places=12, msg="%s arm, joint %d, point %d" % (side, i, k))

    def test_jacobian_equals_finite_differences(self):
        robot, rng, h = load_urdf(URDF), random.Random(7), 1e-6
        for side in "rl":
            chain = robot.chain("yumi_body", "gripper_%s_base" % side)
            for _ in range(5):
                q = [rng.uniform(-2, 2) for _ in range(7)]
                J = chain.position_jacobian(q)
                for k in range(7):
                    qp, qm = list(q), list(q)
                    qp[k] += h
                    qm[k] -= h
                    d = [(a - b) / (2 * h) for a, b in zip(chain.points(qp)[-1], chain.points(qm)[-1])]
                    for r in range(3):
                        self.assertAlmostEqual(J[r][k], d[r], delta=1e-8)

    def test_arm_chains_of_the_shipped_urdf(self):
        self.assertEqual(os.path.realpath(default_urdf()), os.path.realpath(URDF))
        chains = arm_chains(URDF)
        self.assertEqual(sorted(chains), ["left", "right"])
        self.assertEqual(chains["right"].movable + chains["left"].movable, JOINTS)
        self.assertEqual(len(chains["right"].points([0.0] * 7)), 8)


# ---------------------------------------------------------------------------------------------
# A synthetic run: waiting at rest, tracking (the right arm moves, its sigma grows), predict-only,
# then hold; poses at 25 Hz, targets at 100 Hz, beliefs at 10 Hz, a few status messages.


def target_at(j):
    """The target of step j (100 Hz, from 0.005 s): (mode, task_id, position[14], sigma[14])."""
    if j < 60:
        return 0, -1, REST + REST, [0.0] * 14
    k = min(j, 179) - 60
    right = [r + 0.01 * k * d for r, d in zip(REST, DIRECTION)]
    if j >= 180:
        return 3, 0, right + REST, [0.0] * 14
    sigma = [0.01 + 0.0004 * k * (1 + a / 7) for a in range(7)] + [0.0] * 7
    return (1 if j < 160 else 2), 0, right + REST, sigma


def write_run(path, targets=True, poses=True):
    events = []
    if poses:
        for k in range(50):
            p = msgs.human_pose_t()
            p.utime, p.seq = T0 + 100_000 + 40_000 * k, k
            p.position = [0.9 - 0.008 * k, -0.3 + 0.002 * k, 0.15 + 0.003 * k]
            p.orientation = [1.0, 0.0, 0.0, 0.0]
            p.position_cov = [[1e-4, 0, 0], [0, 1e-4, 0], [0, 0, 1e-4]]
            events.append(("TANDEM_HUMAN_POSE", p, p.utime + 50))
    if targets:
        for j in range(220):
            m = msgs.joint_target_t()
            m.utime, m.seq, m.pose_seq = T0 + 5000 + 10_000 * j, j, -1
            m.mode, m.task_id, m.position, m.sigma = target_at(j)
            m.valid = True
            events.append(("TANDEM_JOINT_TARGET", m, m.utime + 20))
    for k in range(22):
        b = msgs.task_belief_t()
        b.utime, b.seq, b.num_tasks, b.task_names = T0 + 100_000 * k, k, 2, TASKS
        b.probability, b.normalised = [0.7, 0.2], [0.7 / 0.9, 0.2 / 0.9]
        b.decision, b.decision_name = (-1, "unknown") if k < 6 else (0, "handover_mid")
        b.observed_fraction = min(1.0, k / 10)
        events.append(("TANDEM_TASK_BELIEF", b, b.utime + 30))
    for at, state, name in ((0, 1, "waiting for human"), (600_000, 2, "tracking"), (1_600_000, 3, "predict-only"),
                            (1_800_000, 4, "human lost")):
        s = msgs.daemon_status_t()
        s.utime, s.state, s.state_name = T0 + at, state, name
        events.append(("TANDEM_STATUS", s, T0 + at))
    with EventLogWriter(path) as w:
        for channel, m, t in sorted(events, key=lambda e: e[2]):
            w.write(channel, m, t)


def in_effect(log_t, t):
    """The last element of the sorted (log time [s], item) list at or before t."""
    best = None
    for lt, item in log_t:
        if lt <= t:
            best = item
    return best


def page_data(text):
    m = re.search(r'<script id="replay-data" type="application/json">(.*?)</script>', text, re.S)
    return json.loads(m.group(1).replace("<\\/", "</"))


class ReplayPage(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.log = os.path.join(self.dir.name, "run.lcmlog")
        self.html = os.path.join(self.dir.name, "replay.html")
        write_run(self.log)

    def tearDown(self):
        self.dir.cleanup()

    def cli(self, *args):
        return subprocess.run([sys.executable, "-m", "tandem_client"] + list(args), capture_output=True, text=True,
                              cwd=str(PKG_DIR), timeout=120)

    def test_cli_writes_one_self_contained_page(self):
        r = self.cli("animate", self.log, "-o", self.html)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("220 targets as 122 drawings, 50 poses", r.stdout)
        text = open(self.html, encoding="utf-8").read()
        # nothing fetched: no URL, no external script, style sheet, image or font
        for bad in ("http:", "https:", "file:", "src=", "<link", "@import", "@font-face", "href="):
            self.assertNotIn(bad, text, bad)
        self.assertEqual(re.findall(r"url\((?!#)", text), [], "a url() that is not a fragment of the page")
        d = page_data(text)
        f = d["frames"]
        # 1 rest drawing (60 identical targets), 100 tracking, 20 predict-only, 1 hold (40 identical)
        self.assertEqual(len(f["t"]), 122)
        self.assertEqual([f["mode"].count(m) for m in range(4)], [1, 100, 20, 1])
        self.assertEqual(d["task_names"], TASKS)
        self.assertEqual(d["status"]["state"], ["waiting for human", "tracking", "predict-only", "human lost"])
        self.assertAlmostEqual(d["t_end"], (T0 + 5000 + 2_190_000 + 20 - T0) / 1e6, places=6)
        chains = arm_chains(URDF)
        rng = random.Random(3)
        for i in [0, 1, 70, 100, 121] + rng.sample(range(122), 5):
            j = next(j for j in range(220) if round((5000 + 10_000 * j + 20) / 1e6, 6) == f["t"][i])
            mode, task, pos, sig = target_at(j)
            self.assertEqual((f["mode"][i], f["task"][i]), (mode, task))
            q = dict(zip(JOINTS, pos))
            for arm, _, _, _ in ARMS:
                pts = chains[arm].points(q)
                self.assertEqual(d["frames"]["arms"]["top." + arm]["pts"][i],
                                 [round(c, 4) + 0.0 for p in pts for c in (p[0], p[1])])
                self.assertEqual(d["frames"]["arms"]["side." + arm]["pts"][i],
                                 [round(c, 4) + 0.0 for p in pts for c in (p[0], p[2])])
                # the 2-sigma ellipse from the test's own finite-difference Jacobian
                chain, h = chains[arm], 1e-6
                names = chain.movable
                cols = []
                for n in names:
                    qp, qm = dict(q), dict(q)
                    qp[n] += h
                    qm[n] -= h
                    cols.append([(a - b) / (2 * h) for a, b in zip(chain.points(qp)[-1], chain.points(qm)[-1])])
                var = [sig[JOINTS.index(n)] ** 2 for n in names]
                for view, (u, v) in (("top", (0, 1)), ("side", (0, 2))):
                    cuu = sum(c[u] * c[u] * s for c, s in zip(cols, var))
                    cvv = sum(c[v] * c[v] * s for c, s in zip(cols, var))
                    cuv = sum(c[u] * c[v] * s for c, s in zip(cols, var))
                    tr, det = cuu + cvv, cuu * cvv - cuv * cuv
                    l1 = tr / 2 + math.sqrt(max(tr * tr / 4 - det, 0))
                    l2 = max(tr / 2 - math.sqrt(max(tr * tr / 4 - det, 0)), 0)
                    rx, ry, angle = d["frames"]["arms"]["%s.%s" % (view, arm)]["ell"][i]
                    self.assertAlmostEqual(rx, 2 * math.sqrt(l1), delta=1.5e-4)
                    self.assertAlmostEqual(ry, 2 * math.sqrt(l2), delta=1.5e-4)
                    if rx > 1.2 * ry:        # the major axis: an eigenvector of the covariance
                        a = math.radians(angle)
                        cu, cv = math.cos(a), math.sin(a)
                        ru, rv = cuu * cu + cuv * cv, cuv * cu + cvv * cv
                        self.assertAlmostEqual(ru * cv - rv * cu, 0.0, delta=2e-3 * l1)
                        self.assertAlmostEqual(ru * cu + rv * cv, l1, delta=2e-3 * l1)
                    if arm == "left" or mode in (0, 3):
                        self.assertEqual((rx, ry), (0.0, 0.0))
            self.assertEqual(f["sigma2_deg"][i], [round(math.degrees(2 * s), 3) for s in sig])

    def test_logs_without_targets_or_poses_are_refused_with_a_message(self):
        for kw, what in (({"targets": False}, "no joint targets"), ({"poses": False}, "no human poses")):
            write_run(self.log, **kw)
            r = self.cli("animate", self.log, "-o", self.html)
            self.assertEqual(r.returncode, 1, r.stderr)
            self.assertIn("tandem_client: error: %s: %s" % (self.log, what), r.stderr)
            self.assertNotIn("Traceback", r.stderr)
            self.assertFalse(os.path.exists(self.html))
        empty = os.path.join(self.dir.name, "empty.lcmlog")
        open(empty, "wb").close()
        for args, what in (([empty], "empty log"), ([os.path.join(self.dir.name, "missing.lcmlog")], "cannot read"),
                           ([self.log, "--urdf", os.path.join(self.dir.name, "no.urdf")], "cannot read"),
                           ([self.log, "--trail", "nan"], "trail")):
            r = self.cli("animate", *args, "-o", self.html)
            self.assertEqual(r.returncode, 1, (args, r.stderr))
            self.assertIn(what, r.stderr)
            self.assertNotIn("Traceback", r.stderr)
        r = self.cli("animate")                        # usage error: argparse's exit code
        self.assertEqual(r.returncode, 2)
        write_run(self.log, targets=False)
        with self.assertRaisesRegex(InputError, "no joint targets"):
            animate_log(self.log, self.html)


# ---------------------------------------------------------------------------------------------
# In a real browser


class _Dom(html.parser.HTMLParser):
    """Attributes of every element with an id, and the text of the td/span ones."""

    def __init__(self):
        super().__init__()
        self.attrs, self.text, self._open = {}, {}, []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.attrs[a["id"]] = a
            if tag in ("td", "span"):
                self.text[a["id"]] = ""
                self._open.append((tag, a["id"]))

    def handle_endtag(self, tag):
        if self._open and self._open[-1][0] == tag:
            self._open.pop()

    def handle_data(self, data):
        for _, i in self._open:
            self.text[i] += data


def decode_png(path):
    """(width, height, rows of (r, g, b) tuples) of an 8-bit RGB or RGBA PNG, by zlib + struct."""
    with open(path, "rb") as f:
        raw = f.read()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, w = 8, b"", None
    while pos < len(raw):
        n, kind = struct.unpack(">I4s", raw[pos:pos + 8])
        body = raw[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and colour in (2, 6) and interlace == 0, (depth, colour, interlace)
            bpp = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    data, stride = zlib.decompress(idat), w * bpp
    prev, rows = bytearray(stride), []
    for y in range(h):
        ftype, line = data[y * (stride + 1)], bytearray(data[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if ftype == 1:
                line[i] = (line[i] + a) & 255
            elif ftype == 2:
                line[i] = (line[i] + b) & 255
            elif ftype == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif ftype == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append([tuple(line[x * bpp:x * bpp + 3]) for x in range(w)])
        prev = line
    return w, h, rows


CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--window-size=1000,700"]


class InTheBrowser(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.chromium = shutil.which("chromium")
        cls.dir = tempfile.TemporaryDirectory()
        cls.log = os.path.join(cls.dir.name, "run.lcmlog")
        cls.html = os.path.join(cls.dir.name, "replay.html")
        write_run(cls.log)
        animate_log(cls.log, cls.html)
        cls.url = pathlib.Path(cls.html).as_uri()

    @classmethod
    def tearDownClass(cls):
        cls.dir.cleanup()

    def setUp(self):
        if not self.chromium:
            self.skipTest("chromium is not installed (apt-get install chromium; scripts/debian-packages-test.txt "
                          "lists it): the page is not rendered")

    def run_chromium(self, fragment, *args, budget=2000):
        profile = tempfile.mkdtemp(dir=self.dir.name)      # a fresh profile every time
        r = subprocess.run([self.chromium] + CHROMIUM_FLAGS + ["--user-data-dir=" + profile,
                                                               "--virtual-time-budget=%d" % budget]
                           + list(args) + [self.url + fragment],
                           capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        return r

    def dom(self, fragment, budget=2000):
        p = _Dom()
        p.feed(self.run_chromium(fragment, "--dump-dom", budget=budget).stdout)
        self.assertIn("replay", p.attrs, "the page did not load")
        return p

    def log_items(self):
        targets, poses = [], []
        events, _ = read_events(self.log)
        t0 = min(e.timestamp for e in events)
        for e in events:
            m = msgs.decode(e.data)
            if isinstance(m, msgs.joint_target_t):
                targets.append(((e.timestamp - t0) / 1e6, m))
            elif isinstance(m, msgs.human_pose_t):
                poses.append(((e.timestamp - t0) / 1e6, m))
        return targets, poses

    def test_the_drawn_arms_and_hand_are_the_fk_of_the_logged_target_at_that_time(self):
        chains = arm_chains(URDF)
        targets, poses = self.log_items()
        for t, mode, daemon in ((1.2345, "tracking", "tracking"), (1.7021, "predict-only", "predict-only"),
                                (2.1, "hold", "human lost")):
            p = self.dom("#t=%g" % t)
            root = p.attrs["replay"]
            self.assertAlmostEqual(float(root["data-t"]), t, places=4)
            self.assertEqual((root["data-mode"], root["data-task"], root["data-daemon-state"]), (mode, "0", daemon))
            self.assertEqual(p.text["st-task"], "0 handover_mid")
            self.assertEqual(p.text["st-decision"].split(" ")[0], "handover_mid")
            target = in_effect(targets, t)
            self.assertEqual(target.mode, {"tracking": 1, "predict-only": 2, "hold": 3}[mode])
            q = dict(zip(JOINTS, target.position))
            views = page_data(open(self.html, encoding="utf-8").read())["views"]
            for arm, _, _, _ in ARMS:
                fk = chains[arm].points(q)
                for view, (u, v) in (("top", (0, 1)), ("side", (0, 2))):
                    line = p.attrs["%s-%s-arm" % (view, arm)]
                    drawn = [tuple(map(float, xy.split(","))) for xy in line["data-points"].split()]
                    self.assertEqual(len(drawn), 8)
                    for (a, b), w in zip(drawn, fk):
                        self.assertAlmostEqual(a, w[u], delta=0.51e-4, msg="%s %s at %g" % (view, arm, t))
                        self.assertAlmostEqual(b, w[v], delta=0.51e-4, msg="%s %s at %g" % (view, arm, t))
                    # the pixels are those metres through the view's scale and origin
                    g = views[view]
                    pix = [tuple(map(float, xy.split(","))) for xy in line["points"].split()]
                    for (a, b), (x, y) in zip(drawn, pix):
                        self.assertAlmostEqual(x, g["ox"] + g["s"] * a, delta=0.051)
                        self.assertAlmostEqual(y, g["oy"] - g["s"] * b, delta=0.051)
                    ee = p.attrs["%s-%s-ee" % (view, arm)]
                    self.assertEqual((float(ee["data-x"]), float(ee["data-y"])), drawn[-1])
                    self.assertEqual(ee["visibility"], "visible")
                    sig = p.attrs["%s-%s-sigma" % (view, arm)]
                    self.assertEqual(sig["visibility"], "visible" if arm == "right" and mode != "hold" else "hidden")
            pose = in_effect(poses, t)
            for view, (u, v) in (("top", (0, 1)), ("side", (0, 2))):
                hand = p.attrs[view + "-hand"]
                self.assertAlmostEqual(float(hand["data-x"]), pose.position[u], delta=0.51e-4)
                self.assertAlmostEqual(float(hand["data-y"]), pose.position[v], delta=0.51e-4)
            for j in range(14):
                want = round(math.degrees(2 * target.sigma[j]), 3)
                self.assertAlmostEqual(float(p.attrs["sigma-bar-%d" % j]["data-value"]), want, places=3)

    def test_before_the_first_target_nothing_is_drawn(self):
        p = self.dom("#t=0")
        self.assertEqual(p.attrs["replay"]["data-frame"], "-1")
        self.assertEqual(p.attrs["top-right-arm"].get("points"), "")
        self.assertEqual(p.attrs["top-hand"]["visibility"], "hidden")
        self.assertEqual(p.text["st-mode"], "no target yet")

    def test_playback_advances_at_the_speed_asked(self):
        # the player runs on a timer, which headless chromium runs in virtual time (1.5 s of it);
        # a loaded machine may let fewer timer ticks through, so this checks that it plays and the
        # ratio of the two speeds' advances, not the absolute advance
        advance = {}
        for speed in (1, 0.5):
            p = self.dom("#t=0.2&play&speed=%g" % speed, budget=1500)
            advance[speed] = float(p.attrs["replay"]["data-t"]) - 0.2
            self.assertGreater(advance[speed], 0.2 * 1.5 * speed, "speed %g" % speed)
            self.assertLess(advance[speed], 1.2 * 1.5 * speed, "speed %g" % speed)
        ratio = advance[0.5] / advance[1]
        self.assertGreater(ratio, 0.3, advance)
        self.assertLess(ratio, 0.7, advance)

    def test_the_screenshot_shows_both_arms_and_the_hand(self):
        png = os.path.join(self.dir.name, "shot.png")
        self.run_chromium("#t=1.2345", "--screenshot=" + png)
        w, h, rows = decode_png(png)
        self.assertEqual((w, h), (1000, 700))

        def near(colour, px, tol=40):
            return sum(abs(a - b) for a, b in zip(colour, px)) <= tol

        def rgb(hexcode):
            return tuple(int(hexcode[i:i + 2], 16) for i in (1, 3, 5))

        # the views' region: the two view SVGs stacked below the header line, from the page's own sizes
        text = open(self.html, encoding="utf-8").read()
        sizes = {v: tuple(map(int, re.search(r'<svg id="view-%s" class="view" width="(\d+)" height="(\d+)"' % v,
                                             text).groups())) for v in ("top", "side")}
        x_end, y_end = 8 + sizes["top"][0], 40 + sizes["top"][1] + sizes["side"][1]
        counts = {"background": 0, "right arm": 0, "left arm": 0, "hand": 0}
        want = {"right arm": rgb(ARMS[0][2]), "left arm": rgb(ARMS[1][2]), "hand": rgb("#2ca02c")}
        for y, row in enumerate(rows):
            for x, px in enumerate(row):
                if px == (255, 255, 255):
                    counts["background"] += 1
                if x >= x_end or y >= y_end:
                    continue
                for k, c in want.items():
                    if near(c, px):
                        counts[k] += 1
        drawn = w * h - counts["background"]
        self.assertGreater(drawn, 0.05 * w * h, counts)             # not blank
        for k in want:
            self.assertGreater(counts[k], 100, counts)          # the arms' lines and the hand's disc are in the views


if __name__ == "__main__":
    unittest.main()

"""Fault injection against a running tandemd over LCM on loopback (issue 9; docs/reliability.md).

One daemon is started on a model trained from the shipped synthetic hand-overs and attacked in
phases, each followed by a stretch of normal poses (a hand-over replayed from
data/synthetic_handover): garbage and truncated payloads on its pose channel, another type's
fingerprint, LCM datagrams that are not LCM (short, bad magic, no channel terminator),
fragments that are malformed or never completed, a 10 kHz burst, the sender's clock jumping
forward and backward, NaN/Inf and 1e300 poses, covariances that are not symmetric PSD, bad
quaternions, a person who vanishes and returns, tracker glitches (1 km, and a 0.2 s burst of
1 m: the innovation gate), a person who really moves 0.5 m (re-acquisition) and a second tandemd
started on the same channels (it must yield). A checker subscribed to the targets asserts
that none is non-finite or outside the URDF's position and velocity limits or the configured
acceleration limit, that the status counters equal what was injected, and that after every
attack the first good pose is answered by a tracking target within 2 loop cycles (counted in
target sequence numbers, the daemon's own clock), and that predict-only and hold start within
2 cycles of the configured timeouts. A second test starts tandemd on a model whose joint names
the URDF does not have: it must refuse to start with a message naming the joint.

Run directly for a longer attack mix with an RSS record (the issue's 10-minute soak):
    python3 python_client/test/test_fault_injection.py --soak-s 600
"""

import csv
import math
import os
import pathlib
import random
import struct
import subprocess
import sys
import time
import unittest
import xml.etree.ElementTree as ET

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from lcm_test_util import GROUP, port_of, raw_sender  # noqa: E402
from test_daemon_interop import REPO, DaemonTestCase  # noqa: E402
from tandem_client import msgs  # noqa: E402
from tandem_client.lcm import MAGIC_LONG, MAGIC_SHORT, Lcm  # noqa: E402

RATE_HZ = 250.0
PERIOD = 1.0 / RATE_HZ
PREDICT_AFTER_S, LOST_AFTER_S = 0.1, 0.4
ACCEL_LIMIT = 20.0
JOINTS = ["yumi_joint_%s_%s" % (k, arm) for arm in "rl" for k in ("1", "2", "7", "3", "4", "5", "6")]


def urdf_limits(path):
    """(lower, upper, max velocity) per joint of JOINTS, read from the URDF."""
    root = ET.parse(path).getroot()
    lim = {}
    for j in root.iter("joint"):
        el = j.find("limit")
        if el is not None:
            lim[j.get("name")] = (float(el.get("lower")), float(el.get("upper")), float(el.get("velocity")))
    return [lim[n] for n in JOINTS]


def human_track(path):
    """The human's hand positions of one shipped demonstration (x, y, z per row)."""
    with open(path) as f:
        return [(float(r["hand_x"]), float(r["hand_y"]), float(r["hand_z"])) for r in csv.DictReader(f)]


def rss_kb(pid):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return -1


class Checker:
    """Every target and status the daemon publishes, with the safety checks on each target."""

    def __init__(self, limits):
        self.limits = limits
        self.targets, self.status = [], []
        self.nonfinite = self.position = self.velocity = self.accel = 0
        self.accel_hold_exempt = 0
        self.max_accel = 0.0
        self.undecodable = 0

    def on_target(self, channel, m, t):
        prev = self.targets[-1] if self.targets else None
        self.targets.append((time.monotonic(), m))
        vals = list(m.position) + list(m.velocity) + list(m.sigma)
        if not all(math.isfinite(v) for v in vals) or not m.valid:
            self.nonfinite += 1
            return
        for q, v, (lo, hi, vmax) in zip(m.position, m.velocity, self.limits):
            if not lo <= q <= hi:
                self.position += 1
            if abs(v) > vmax * (1 + 1e-9):
                self.velocity += 1
        if prev is not None and m.seq == prev[1].seq + 1:
            a = max(abs(v1 - v0) / PERIOD for v0, v1 in zip(prev[1].velocity, m.velocity))
            if a > ACCEL_LIMIT * (1 + 1e-6):
                # A held target stops the joints at once (docs/validation.md): exempt, counted.
                if m.mode == 3 or prev[1].mode == 3:
                    self.accel_hold_exempt += 1
                else:
                    self.accel += 1
            self.max_accel = max(self.max_accel, a if m.mode != 3 and prev[1].mode != 3 else 0.0)

    def on_status(self, channel, m, t):
        self.status.append(m)


class Attacker:
    """Sends poses (with a harness-side tally of what the daemon must count) and raw datagrams."""

    def __init__(self, lc, url, channel, pace=0.002):
        self.lc, self.channel = lc, channel
        # Seconds between two injected messages (the receiver is pumped meanwhile), so that the
        # kernel's socket buffers never overflow outside the deliberate 10 kHz burst.
        self.pace = pace
        self.raw = raw_sender()
        self.addr = (GROUP, port_of(url))
        self.seq = 0
        self.sent = 0          # pose-channel messages that are LCM messages (the daemon sees them)
        self.burst = 0         # of which sent in 10 kHz bursts (the kernel may drop some: see below)
        self.expect = {k: 0 for k in ("accepted", "undecodable", "fingerprint", "nonfinite", "covariance",
                                      "stale", "future", "out_of_order", "quaternion")}

    def pose(self, p, cov=None, quat=(1.0, 0.0, 0.0, 0.0), dt_us=0, seq=None, expect="accepted"):
        m = msgs.human_pose_t()
        m.utime = int(time.time() * 1e6) + dt_us
        if seq is None:
            self.seq += 1
            seq = self.seq
        m.seq = seq
        m.source_id = 0
        m.position = list(p)
        m.orientation = list(quat)
        m.position_cov = cov if cov is not None else [[1e-4 if r == c else 0.0 for c in range(3)] for r in range(3)]
        self.lc.publish(self.channel, m.encode())
        self.sent += 1
        if self.pace:
            self.lc.handle_for(self.pace)
        self.expect[expect] += 1
        return m

    def payload(self, data, expect):
        self.lc.publish(self.channel, bytes(data))
        self.sent += 1
        self.expect[expect] += 1
        if self.pace:
            self.lc.handle_for(self.pace)

    def datagram(self, data):
        self.raw.sendto(bytes(data), self.addr)
        if self.pace:
            self.lc.handle_for(self.pace)


class FaultInjectionTest(DaemonTestCase):
    def setUp(self):
        super().setUp()
        self.urdf = str(REPO / "urdf" / "yumi.urdf")
        self.track = human_track(REPO / "data" / "synthetic_handover" / "handover_mid_01.csv")

    def tearDown(self):
        if getattr(self, "err", None):
            self.err.close()
        super().tearDown()

    def start_daemon(self, ch, model=None, run_for_s=120, task="handover_mid", err=None):
        """tandemd on the channels `ch`; its stderr goes to `err` (a file), by default self.err."""
        # stderr to a file: a pipe nobody reads could fill and block the daemon.
        if err is None:
            self.err = err = open(os.path.join(self.tmp.name, "tandemd.err"), "w+")
        return subprocess.Popen(
            [self.tandemd, "--model", model or self.model, "--task", task, "--lcm-url", self.url,
             "--urdf", self.urdf, "--channel-pose", ch["pose"], "--channel-target", ch["target"],
             "--channel-belief", ch["belief"], "--channel-status", ch["status"], "--realtime", "false",
             "--rate-hz", str(RATE_HZ), "--status-rate-hz", "50", "--accel-limit", str(ACCEL_LIMIT),
             "--predict-after-s", str(PREDICT_AFTER_S), "--lost-after-s", str(LOST_AFTER_S),
             "--run-for-s", str(run_for_s)],
            stdout=subprocess.DEVNULL, stderr=err, text=True)

    def daemon_stderr(self):
        self.err.flush()
        self.err.seek(0)
        return self.err.read()

    def test_model_whose_joints_the_urdf_lacks_is_refused_at_start(self):
        with open(self.model) as f:
            text = f.read()
        bad = os.path.join(self.tmp.name, "bad_joints.json")
        with open(bad, "w") as f:
            f.write(text.replace("yumi_joint_2_r", "yumi_joint_2_x"))
        sfx = "_FIBAD_%d" % os.getpid()
        ch = {k: k.upper() + sfx for k in ("pose", "target", "belief", "status")}
        d = self.start_daemon(ch, model=bad, run_for_s=5)
        try:
            d.wait(timeout=30)
        finally:
            if d.poll() is None:
                d.kill()
        err = self.daemon_stderr()
        self.assertNotEqual(d.returncode, 0, "tandemd started on a model the URDF does not describe")
        self.assertIn("yumi_joint_2_x", err, "the refusal must name the unknown joint: %r" % err)
        print("fault injection: mismatched DoF names refused at start, exit %d: %s"
              % (d.returncode, err.strip().splitlines()[-1]))

    def run_attacks(self, soak_s=0.0):
        sfx = "_FI_%d" % os.getpid()
        ch = {k: k.upper() + sfx for k in ("pose", "target", "belief", "status")}
        daemon = self.start_daemon(ch, run_for_s=int(60 + soak_s * 1.5))
        report = {}
        try:
            lc = Lcm(self.url)
            chk = Checker(urdf_limits(self.urdf))
            lc.subscribe_messages(ch["target"], chk.on_target, msgs.joint_target_t)
            lc.subscribe_messages(ch["status"], chk.on_status, msgs.daemon_status_t)
            end = time.monotonic() + 10
            while not chk.targets and time.monotonic() < end:
                lc.handle(0.05)
            self.assertTrue(chk.targets, "no targets from tandemd")
            atk = Attacker(lc, self.url, ch["pose"])
            k = [0]
            recoveries = []

            good_sent = [0.0]  # when the last good pose was sent (time.monotonic())

            def normal(n, dt=0.02):
                """n good poses along the hand-over (cycling), pumping the receiver between them."""
                first = None
                for _ in range(n):
                    m = atk.pose(self.track[k[0] % len(self.track)])
                    good_sent[0] = time.monotonic()
                    k[0] += 1
                    if first is None:
                        first = m.seq
                    lc.handle_for(dt)
                return first

            def recovered(name, first_seq):
                """Targets (daemon cycles) from the first good pose after an attack to the first
                tracking target that used it or a later pose."""
                lc.handle_for(0.1)
                idx = [i for i, (_, t) in enumerate(chk.targets) if t.pose_seq >= first_seq]
                self.assertTrue(idx, "%s: no target answered the poses after the attack" % name)
                i = idx[0]
                track = next((j for j in range(i, len(chk.targets)) if chk.targets[j][1].mode == 1), None)
                self.assertIsNotNone(track, "%s: not back to tracking" % name)
                # seq of the first target using the new pose vs the last one before it.
                before = chk.targets[i - 1][1] if i > 0 else None
                cycles = chk.targets[track][1].seq - (before.seq if before else chk.targets[track][1].seq)
                recoveries.append((name, cycles))
                self.assertLessEqual(cycles, 2, "%s: %d cycles to recover" % (name, cycles))

            def counters():
                st = chk.status[-1]
                return {"received": st.poses_received, "accepted": st.poses_accepted,
                        "undecodable": st.rejected_undecodable, "fingerprint": st.rejected_fingerprint,
                        "nonfinite": st.rejected_nonfinite, "covariance": st.rejected_covariance,
                        "stale": st.rejected_stale, "future": st.rejected_future,
                        "out_of_order": st.rejected_out_of_order, "quaternion": st.rejected_quaternion}

            per_attack = []

            def attack(name, fn):
                lc.handle_for(0.1)
                c0, e0, s0 = counters(), dict(atk.expect), atk.sent
                fn()
                report[name] = atk.sent - s0
                first = normal(15)
                recovered(name, first)
                c1 = counters()
                got = {k: c1[k] - c0[k] for k in c1}
                want = {k: atk.expect[k] - e0[k] for k in atk.expect}
                want["received"] = atk.sent - s0
                per_attack.append((name, want, got))

            normal(30)
            rng = random.Random(9)
            p0 = self.track[0]
            good = atk.pose(p0)
            raw_pose = good.encode()
            lc.handle_for(0.05)

            # 1. Garbage and truncated payloads, another type's fingerprint.
            def garbage():
                for n in (0, 1, 7):  # shorter than a fingerprint
                    atk.payload(bytes(rng.randrange(256) for _ in range(n)), "undecodable")
                for n in (8, 50, len(raw_pose), 4000):  # random bytes: a fingerprint of no type
                    atk.payload(bytes(rng.randrange(256) for _ in range(n)), "fingerprint")
                for cut in (8, 20, len(raw_pose) - 8):
                    atk.payload(raw_pose[:cut], "undecodable")
                atk.payload(raw_pose + b"\0", "undecodable")
                for _ in range(5):
                    atk.payload(msgs.joint_target_t().encode(), "fingerprint")
                atk.payload(msgs.daemon_status_t().encode(), "fingerprint")
            attack("garbage_truncated_fingerprint", garbage)

            # 2. Datagrams that are not LCM and fragments that are malformed or never complete
            # (liblcm drops them before tandemd: no counter may move).
            chan = ch["pose"].encode()

            def not_lcm():
                for g in (b"", b"LC", b"\x00" * 7, struct.pack(">II", 0xDEADBEEF, 1) + chan + b"\0" + raw_pose):
                    atk.datagram(g)

            def lc02_no_terminator():
                # An LC02 datagram whose channel lacks its NUL terminator. liblcm looks for the
                # NUL past the datagram's end, in its reused receive buffer: whether it then
                # delivers an empty message on the channel depends on what an earlier datagram
                # left there. tandemd must count such a delivery as undecodable (checked below).
                atk.datagram(struct.pack(">II", MAGIC_SHORT, 2) + chan)

            def fragments_never_completed():
                for s in range(100):  # the first fragment of 3, the others never sent
                    atk.datagram(struct.pack(">IIIIHH", MAGIC_LONG, 1000 + s, 130000, 0, 0, 3) + chan + b"\0"
                                 + bytes(1000))

            def fragments_malformed():
                for hdr in ((MAGIC_LONG, 5000, 1 << 30, 0, 0, 2), (MAGIC_LONG, 5001, 100, 5000, 1, 2),
                            (MAGIC_LONG, 5002, 100, 0, 7, 2), (MAGIC_LONG, 5003, 100, 0, 0, 0)):
                    atk.datagram(struct.pack(">IIIIHH", *hdr) + chan + b"\0" + bytes(50))

            def lcm_level():
                not_lcm()  # (lc02_no_terminator is left out: its count is not predictable)
                fragments_never_completed()
                fragments_malformed()
            attack("not_lcm_datagrams", not_lcm)
            attack("lc02_no_terminator", lc02_no_terminator)
            _, want, got_a = per_attack[-1]
            delivered = got_a["received"] - want["received"]
            self.assertIn(delivered, (0, 1))
            self.assertEqual(got_a["undecodable"], delivered)
            atk.sent += delivered
            atk.expect["undecodable"] += delivered
            per_attack[-1] = ("lc02_no_terminator", dict(want, received=want["received"] + delivered,
                                                         undecodable=delivered), got_a)
            attack("fragments_never_completed", fragments_never_completed)
            attack("fragments_malformed", fragments_malformed)

            # 3. A 10 kHz burst of good poses for 0.2 s.
            def burst():
                atk.pace = 0.0
                t0 = time.perf_counter()
                for i in range(2000):
                    while time.perf_counter() < t0 + i * 1e-4:
                        pass
                    atk.pose(self.track[(k[0] + i // 50) % len(self.track)])
                atk.burst += 2000
                atk.pace = 0.002
            attack("burst_10kHz", burst)

            # 4. The sender's clock jumps forward 5 s, then back 5 s, then is right again.
            def clock():
                for _ in range(20):
                    atk.pose(p0, dt_us=5_000_000, expect="future")
                for _ in range(20):
                    atk.pose(p0, dt_us=-5_000_000, expect="stale")
            attack("clock_jumps", clock)

            # 5. NaN/Inf/huge poses, bad covariances, bad quaternions, out of order.
            def values():
                nan, inf = float("nan"), float("inf")
                for p in ((nan, 0.1, 0.2), (0.4, inf, 0.2), (0.4, 0.1, -inf)):
                    atk.pose(p, expect="nonfinite")
                atk.pose(p0, cov=[[nan, 0, 0], [0, 1e-4, 0], [0, 0, 1e-4]], expect="nonfinite")
                atk.pose(p0, quat=(nan, 0, 0, 0), expect="nonfinite")
                atk.pose(p0, cov=[[1e-4, 0, 0], [0, -1e-3, 0], [0, 0, 1e-4]], expect="covariance")  # not PSD
                atk.pose(p0, cov=[[1e-4, 5e-5, 0], [0, 1e-4, 0], [0, 0, 1e-4]], expect="covariance")  # asymmetric
                atk.pose(p0, cov=[[1.0, 2.0, 0], [2.0, 1.0, 0], [0, 0, 1.0]], expect="covariance")  # indefinite
                atk.pose(p0, quat=(0.5, 0.0, 0.0, 0.0), expect="quaternion")
                atk.pose(p0, seq=1, expect="out_of_order")
                for p in ((1e300, 0.1, 0.2), (-1e300, 1e300, 1e300), (1e6, -1e6, 1e6), (5.0, 5.0, 5.0)):
                    atk.pose(p)  # finite: accepted; the filter and validator must keep targets safe
                    lc.handle_for(0.01)
                atk.pose(p0, cov=[[1e300, 0, 0], [0, 1e300, 0], [0, 0, 1e300]])  # huge but PSD
            attack("nonfinite_huge_covariance", values)

            # 6. The person vanishes (no pose for 1 s) and returns.
            def vanish():
                lc.handle_for(1.0)
            last_before = chk.targets[-1][1].pose_utime if chk.targets else 0
            attack("vanish_return", vanish)
            after = [t for _, t in chk.targets if t.pose_utime == last_before]
            pred = next((t for t in after if t.mode == 2), None)
            hold = next((t for t in after if t.mode == 3), None)
            self.assertIsNotNone(pred, "no predict-only target while the person was away")
            self.assertIsNotNone(hold, "no held target while the person was away")
            # Measured on the daemon's clock from the first target that answered the last pose
            # (published on its arrival) to the first predict-only and held targets.
            first = next(t for t in after if t.mode == 1)
            ref = first.utime
            pred_s, hold_s = (pred.utime - ref) / 1e6, (hold.utime - ref) / 1e6

            def missed(t):
                # Loop periods that passed with no target at all before t (the loop thread was not
                # run: tandemd is not real-time here and the machine may be loaded; the daemon
                # counts them as overruns). The bound is 2 of the daemon's own cycles beyond them.
                return max(0, round((t.utime - ref) / 1e6 / PERIOD) - (t.seq - first.seq))
            self.assertLessEqual(pred_s, PREDICT_AFTER_S + (2 + missed(pred)) * PERIOD)
            self.assertLessEqual(hold_s, LOST_AFTER_S + (2 + missed(hold)) * PERIOD,
                                 "%d periods without a target before the hold" % missed(hold))
            self.assertGreaterEqual(pred_s, PREDICT_AFTER_S - PERIOD)
            self.assertGreaterEqual(hold_s, LOST_AFTER_S - PERIOD)

            # 7. Tracker glitches (issue 17): a pose 1 km off after every fifth good one, then a
            # 0.2 s burst 1 m off (a marker swap). Finite, valid covariance: accepted, and the
            # innovation gate must turn them away (predicted through), counted in poses_gated.
            def gated_now():
                return chk.status[-1].poses_gated
            g0 = [0]
            late = [0]

            def glitches():
                g0[0] = gated_now()
                for i in range(20):
                    normal(5)
                    p = self.track[k[0] % len(self.track)]
                    atk.pose((p[0] + 1000.0, p[1], p[2]))
                    lc.handle_for(0.02)
                normal(5)
                for _ in range(10):  # 0.2 s at 50 Hz
                    p = self.track[k[0] % len(self.track)]
                    atk.pose((p[0] + 1.0, p[1], p[2]))
                    # A burst pose sent later than the gate's re-acquisition time (0.3 s, less a
                    # margin for delivery) after the last good pose may rightly be taken: on a
                    # loaded machine this sender can be that slow. On time, all 10 are gated.
                    late[0] += time.monotonic() - good_sent[0] > 0.27
                    k[0] += 1
                    lc.handle_for(0.02)
            attack("glitches", glitches)
            lc.handle_for(0.1)
            glitch_gated = gated_now() - g0[0]
            self.assertGreaterEqual(glitch_gated, 30 - late[0], "the gate let glitches through: %d of 30 gated (%d "
                                    "burst poses sent after the re-acquisition time)" % (glitch_gated, late[0]))
            self.assertGreaterEqual(glitch_gated, 20, "the 1 km glitches must all be gated")

            # 8. The person really moves 0.5 m for 1 s: the gate must re-open (re-acquisition)
            # within its 0.3 s, not lock the robot out.
            r0 = [0, 0]

            def jump():
                r0[0], r0[1] = gated_now(), chk.status[-1].reacquisitions
                for _ in range(50):
                    p = self.track[k[0] % len(self.track)]
                    atk.pose((p[0], p[1] + 0.5, p[2]))
                    k[0] += 1
                    lc.handle_for(0.02)
            attack("person_moves_0.5m", jump)
            lc.handle_for(0.1)
            jump_gated = gated_now() - r0[0]
            self.assertLessEqual(jump_gated, 0.3 / 0.02 + 2, "the gate locked a person out: %d poses gated" % jump_gated)
            reacq = chk.status[-1].reacquisitions - r0[1]

            # 9. A second tandemd on the same channels: it must yield, and no target of it may
            # reach the channel.
            ids_before = {t.commander_id for _, t in chk.targets}
            self.assertEqual(len(ids_before), 1, "targets of several commanders before the second daemon")
            second_err = open(os.path.join(self.tmp.name, "tandemd2.err"), "w+")
            second = self.start_daemon(dict(ch, belief=ch["belief"] + "2", status=ch["status"] + "2"),
                                       run_for_s=30, task="handover_low", err=second_err)
            try:
                normal(60)  # 1.2 s of poses while both run
            finally:
                second.terminate()
                second.wait(timeout=10)
                second_err.seek(0)
                second_text = second_err.read()
                second_err.close()
            ids_after = {t.commander_id for _, t in chk.targets}
            self.assertEqual(ids_after, ids_before, "the second daemon's targets reached the channel")
            self.assertIn("yielded", second_text, "the second daemon did not say it yielded: %r" % second_text)
            print("fault injection: glitches gated %d of 30; a 0.5 m move gated %d poses, %d re-acquisitions; "
                  "a second tandemd yielded (%s)" % (glitch_gated, jump_gated, reacq,
                                                     second_text.strip().splitlines()[-1] if second_text else ""))

            # Optional soak: the whole mix again and again, RSS sampled.
            rss = [rss_kb(daemon.pid)]
            t_end = time.monotonic() + soak_s
            rounds = 0
            while time.monotonic() < t_end:
                for name, fn in (("garbage", garbage), ("lcm", lcm_level), ("burst", burst), ("clock", clock),
                                 ("values", values)):
                    fn()
                    normal(10)
                rounds += 1
                rss.append(rss_kb(daemon.pid))
            lc.handle_for(0.3)

            st = chk.status[-1]
            got = {"accepted": st.poses_accepted, "undecodable": st.rejected_undecodable,
                   "fingerprint": st.rejected_fingerprint, "nonfinite": st.rejected_nonfinite,
                   "covariance": st.rejected_covariance, "stale": st.rejected_stale,
                   "future": st.rejected_future, "out_of_order": st.rejected_out_of_order,
                   "quaternion": st.rejected_quaternion}
            print("fault injection: %d pose-channel messages sent, %d targets checked" % (atk.sent, len(chk.targets)))
            print("fault injection: expected counters %s" % atk.expect)
            print("fault injection: daemon counters   %s (received %d, dropped %d, superseded %d, "
                  "filter failures %d, limits pos/vel/acc/ws/nonfinite %d/%d/%d/%d/%d)"
                  % (got, st.poses_received, st.poses_dropped, st.poses_superseded, st.filter_failures,
                     st.limit_position, st.limit_velocity, st.limit_acceleration, st.limit_workspace,
                     st.limit_nonfinite))
            print("fault injection: messages per attack %s" % report)
            for name, want, got_a in per_attack:
                print("fault injection: %s: injected %s" % (name, {k: v for k, v in want.items() if v}))
                print("fault injection: %s: counted  %s" % (name, {k: v for k, v in got_a.items() if v}))
            print("fault injection: recovery cycles %s" % recoveries)
            print("fault injection: predict-only after %.3f s, hold after %.3f s (timeouts %.1f, %.1f s; "
                  "%d and %d loop periods without a target before them)"
                  % (pred_s, hold_s, PREDICT_AFTER_S, LOST_AFTER_S, missed(pred), missed(hold)))
            print("fault injection: checker: %d non-finite, %d position, %d velocity, %d acceleration "
                  "violations (max |a| %.2f rad/s^2 outside holds; %d hold stops exempt)"
                  % (chk.nonfinite, chk.position, chk.velocity, chk.accel, chk.max_accel, chk.accel_hold_exempt))
            if soak_s:
                print("fault injection: soak %d rounds, RSS kB first %d, max %d, last %d"
                      % (rounds, rss[0], max(rss), rss[-1]))
            # Datagrams of a 10 kHz burst can overflow the daemon's UDP receive buffer (the kernel
            # drops them; tandemd never sees them). Every other message must arrive and be
            # counted exactly; the burst's lost ones are taken off the accepted count.
            lost = atk.sent - st.poses_received
            print("fault injection: %d of %d burst datagrams lost in the kernel before tandemd" % (lost, atk.burst))
            self.assertGreaterEqual(lost, 0)
            self.assertLessEqual(lost, atk.burst)
            # A good pose that reaches tandemd more than max_pose_age_s after it was sent (behind
            # a burst's backlog on a loaded machine) is rightly refused as stale: such late ones
            # move from accepted to stale, and nothing else may differ.
            expect = dict(atk.expect)
            expect["accepted"] -= lost
            late = got["stale"] - expect["stale"]
            print("fault injection: %d good poses arrived stale (behind a burst)" % late)
            self.assertGreaterEqual(late, 0)
            expect["accepted"] -= late
            expect["stale"] += late
            self.assertEqual(got, expect)
            for name, want, got_a in per_attack:
                if name == "burst_10kHz":
                    self.assertLessEqual(got_a["received"], want["received"], name)
                    self.assertEqual(got_a["accepted"] + got_a["stale"], got_a["received"], name)
                else:
                    self.assertEqual(got_a, want, name)
            self.assertEqual(chk.nonfinite, 0)
            self.assertEqual(chk.position, 0)
            self.assertEqual(chk.velocity, 0)
            self.assertEqual(chk.accel, 0)
            self.assertIsNone(daemon.poll(), "tandemd died during the attacks: %s" % self.daemon_stderr())
            return rss
        finally:
            if daemon.poll() is None:
                daemon.terminate()
                try:
                    daemon.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    daemon.kill()

    def test_attacks_publish_nothing_unsafe_and_are_counted(self):
        self.run_attacks(float(os.environ.get("TANDEM_FI_SOAK_S", "0")))


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "--soak-s":
        os.environ["TANDEM_FI_SOAK_S"] = sys.argv[2]
        del sys.argv[1:3]
    unittest.main()

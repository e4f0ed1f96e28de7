"""Interoperability with tandemd itself: poses the client publishes are decoded, checked and
accepted by the daemon (its status says so), and the joint targets, task belief and status the
daemon publishes are decoded by the client, with every pose answered by a target. Skips with a
clear message when the tandem binaries are not built or multicast on loopback is not possible."""

import os
import pathlib
import shutil
import subprocess
import tempfile
import time
import unittest

from lcm_test_util import LcmTestCase, handle_until
from tandem_client import msgs
from tandem_client.lcm import Lcm


def find_binary(name):
    """tandem's executables: $TANDEM_BIN, the colcon build/install above this file, or PATH."""
    env = os.environ.get("TANDEM_BIN")
    if env and (pathlib.Path(env) / name).is_file():
        return str(pathlib.Path(env) / name)
    here = pathlib.Path(__file__).resolve()
    for parent in here.parents:
        for rel in ("build/tandem/" + name, "install/tandem/bin/" + name):
            if (parent / rel).is_file():
                return str(parent / rel)
    return shutil.which(name)


REPO = pathlib.Path(__file__).resolve().parents[2]


class DaemonTestCase(LcmTestCase):
    """A test against the built tandem and tandemd, with a model trained from the shipped hand-overs."""

    def setUp(self):
        super().setUp()
        self.tandem, self.tandemd = find_binary("tandem"), find_binary("tandemd")
        if not self.tandem or not self.tandemd:
            self.skipTest("tandem / tandemd not built (build with colcon or set TANDEM_BIN)")
        manifest = REPO / "data" / "synthetic_handover" / "manifest.json"
        if not manifest.is_file():
            self.skipTest("data/synthetic_handover is missing")
        self.tmp = tempfile.TemporaryDirectory()
        self.model = os.path.join(self.tmp.name, "model.json")
        subprocess.run([self.tandem, "train", str(manifest), "-o", self.model, "--budget-us", "300", "--step-cost", "fixed",
                        "--no-progress"], check=True, stdout=subprocess.DEVNULL)

    def tearDown(self):
        self.tmp.cleanup()


class DaemonInteropTest(DaemonTestCase):
    def test_client_poses_in_daemon_targets_out(self):
        sfx = "_PYINTEROP_%d" % os.getpid()
        ch = {k: k.upper() + sfx for k in ("pose", "target", "belief", "status")}
        daemon = subprocess.Popen(
            [self.tandemd, "--model", self.model, "--task", "handover_mid", "--lcm-url", self.url,
             "--urdf", str(REPO / "urdf" / "yumi.urdf"), "--channel-pose", ch["pose"],
             "--channel-target", ch["target"], "--channel-belief", ch["belief"],
             "--channel-status", ch["status"], "--realtime", "false", "--run-for-s", "30",
             "--status-rate-hz", "20"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        try:
            lc = Lcm(self.url)
            got = {"target": [], "belief": [], "status": []}
            lc.subscribe_messages(ch["target"], lambda c, m, t: got["target"].append(m), msgs.joint_target_t)
            lc.subscribe_messages(ch["belief"], lambda c, m, t: got["belief"].append(m), msgs.task_belief_t)
            lc.subscribe_messages(ch["status"], lambda c, m, t: got["status"].append(m), msgs.daemon_status_t)
            self.assertTrue(handle_until(lc, lambda: len(got["target"]) > 10, 10.0), "no targets from tandemd")
            # 30 poses at 20 Hz, as a tracker would send them (the model's period is 50 ms).
            n = 30
            for k in range(n):
                p = msgs.human_pose_t()
                p.utime = int(time.time() * 1e6)
                p.seq = k
                p.position = [0.9 - 0.01 * k, -0.35, 0.15 + 0.005 * k]
                p.orientation = [1.0, 0.0, 0.0, 0.0]
                p.position_cov = [[2.5e-5 if r == c else 0.0 for c in range(3)] for r in range(3)]
                lc.publish(ch["pose"], p.encode())
                lc.handle_for(0.05)
            self.assertTrue(handle_until(
                lc, lambda: got["status"] and got["status"][-1].poses_accepted == n, 5.0),
                "tandemd did not accept the client's poses")
            lc.close()
        finally:
            daemon.terminate()
            _, err = daemon.communicate(timeout=10)
        self.assertEqual(daemon.returncode, 0, err.decode(errors="replace"))
        status = got["status"][-1]
        self.assertEqual(status.poses_received, n)
        self.assertEqual(status.rejected_undecodable + status.rejected_fingerprint, 0)
        answered = {t.pose_seq for t in got["target"]}
        self.assertTrue(set(range(n)) <= answered, "poses without a target: %s" % sorted(set(range(n)) - answered))
        for t in got["target"]:
            self.assertTrue(t.valid)
            self.assertEqual(len(t.position), 14)
        self.assertTrue(any(t.mode == 1 for t in got["target"]))  # tracking
        self.assertTrue(got["belief"])
        self.assertEqual(got["belief"][-1].decision_name, "handover_mid")


if __name__ == "__main__":
    unittest.main()

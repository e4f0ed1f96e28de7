"""The commands over loopback multicast: ``send`` streams a CSV as human_pose_t, ``record``
writes what it hears into a log that ``analyze`` reads, ``listen --json`` prints every field;
bad input exits 1 with a message and no traceback."""

import json
import os
import subprocess
import sys
import tempfile
import unittest

from lcm_test_util import LcmTestCase
from tandem_client.eventlog import read_events
from tandem_client import msgs

PKG_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cli(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "tandem_client"] + list(args), cwd=PKG_DIR,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def wait_ready(proc, word):
    line = proc.stderr.readline()
    if word not in line:
        proc.kill()
        raise AssertionError("did not start: %r %s" % (line, proc.stderr.read()))


class Commands(LcmTestCase):
    def setUp(self):
        super().setUp()
        self.dir = tempfile.TemporaryDirectory()
        self.csv = os.path.join(self.dir.name, "wrist.csv")
        with open(self.csv, "w") as f:
            f.write("t_s,human_x,human_y,human_z,other\n")
            for k in range(20):
                f.write("%g,%g,%g,%g,7\n" % (k * 0.005, 0.4 + 0.01 * k, -0.2, 0.3 - 0.001 * k))

    def tearDown(self):
        self.dir.cleanup()

    def test_send_record_listen_analyze(self):
        log = os.path.join(self.dir.name, "rec.lcmlog")
        rec = cli("record", log, "--url", self.url, "--channel", "TANDEM_.*", "--count", "20", "--duration", "20")
        lis = cli("listen", "--url", self.url, "--json", "--count", "20", "--duration", "20")
        wait_ready(rec, "recording")
        wait_ready(lis, "listening")
        snd = cli("send", self.csv, "--url", self.url, "--time-column", "t_s", "--speed", "2", "--sigma", "0.02",
                  "--source-id", "4", "--quiet")
        out, err = snd.communicate(timeout=30)
        self.assertEqual(snd.returncode, 0, err)
        self.assertIn("sent 20 poses", err)
        rec.communicate(timeout=30)
        lines = lis.communicate(timeout=30)[0].splitlines()
        self.assertEqual(rec.returncode, 0)
        got = [json.loads(x) for x in lines]
        self.assertEqual([g["seq"] for g in got], list(range(20)))
        self.assertEqual({g["_type"] for g in got}, {"human_pose_t"})
        self.assertAlmostEqual(got[3]["position"][0], 0.43)
        self.assertAlmostEqual(got[3]["position_cov"][1][1], 0.02 ** 2)
        self.assertEqual(got[0]["source_id"], 4)
        events, stats = read_events(log)
        self.assertEqual(len(events), 20)
        self.assertEqual(stats.problems(), 0)
        poses = [msgs.decode(e.data) for e in events]
        self.assertEqual([p.seq for p in poses], list(range(20)))
        self.assertTrue(all(b.utime > a.utime for a, b in zip(poses, poses[1:])))
        r = subprocess.run([sys.executable, "-m", "tandem_client", "analyze", log, "--json"], cwd=PKG_DIR,
                           capture_output=True, text=True)
        rep = json.loads(r.stdout)
        self.assertEqual(rep["channels"]["TANDEM_HUMAN_POSE"]["events"], 20)
        print("send -> record: 20 poses, rate %.1f Hz (CSV at 200 Hz, speed 2)"
              % rep["channels"]["TANDEM_HUMAN_POSE"]["rate_hz"])


class BadInput(unittest.TestCase):
    def run_cli(self, *args):
        return subprocess.run([sys.executable, "-m", "tandem_client"] + list(args), cwd=PKG_DIR,
                              capture_output=True, text=True)

    def test_bad_arguments_exit_1_with_a_message(self):
        with tempfile.TemporaryDirectory() as d:
            csv = os.path.join(d, "a.csv")
            with open(csv, "w") as f:
                f.write("t_s,x,y\n0,1,2\n0.1,nan,2\n")
            for args, msg in ((["send", csv, "--rate", "10"], "not a finite number"),
                              (["send", csv + ".missing", "--rate", "10"], "cannot read"),
                              (["send", csv, "--columns", "q,x", "--rate", "10"], "missing column 'q'"),
                              (["listen", "--url", "memq://"], "only udpm"),
                              (["record", os.path.join(d, "x.lcmlog"), "--url", "udpm://1.2.3.4:7667"], "not a multicast"),
                              (["listen", "--channel", "(", "--duration", "0.1"], "channel pattern"),
                              (["predict", csv, "--inputs", "t_s", "--outputs", "x", "--ell", "-1", "--at", "0"], "")):
                r = self.run_cli(*args)
                self.assertEqual(r.returncode, 1, (args, r.stderr))
                self.assertIn("tandem_client: error:", r.stderr)
                self.assertIn(msg, r.stderr)
                self.assertNotIn("Traceback", r.stderr)


if __name__ == "__main__":
    unittest.main()

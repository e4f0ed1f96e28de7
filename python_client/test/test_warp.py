"""tandem_client.warp against its closed form: the warped time of every row, the rows of a stop
(the same pose every row period for its duration), the columns kept, bad profiles refused; and
the CLI writing a CSV that tandem's replay can read (the time column still increasing)."""

import csv
import os
import subprocess
import sys
import tempfile
import unittest

from tandem_client import InputError, warp_csv, warp_rows
from tandem_client.warp import warp_time


class Warp(unittest.TestCase):
    def test_closed_form_of_a_stop_then_faster(self):
        # 41 rows over 2 s (period 0.05 s); stop 0.6 s at 40 % (0.8 s), then 1.5x.
        times = [0.05 * k for k in range(41)]
        rows = [[k, 10 * k] for k in range(41)]
        out = warp_rows(times, rows, hesitate=(0.4, 0.6), speed_after=(0.4, 1.5))
        before = [(t, r) for t, r in out if r[0] <= 16 and t <= 0.8 + 1e-9 and t == r[0] * 0.05]
        self.assertEqual(len(before), 17)                       # rows 0..16 (t <= 0.8 s) unchanged
        still = [(t, r) for t, r in out if r[0] == 16]
        # row 16 at 0.8 s, then the person stands at it every 0.05 s until 0.8 + 0.6 s
        self.assertEqual(len(still), 1 + 12)
        for k, (t, _) in enumerate(still):
            self.assertAlmostEqual(t, 0.8 + 0.05 * k, places=12)
        after = [(t, r) for t, r in out if r[0] > 16]
        for t, r in after:
            self.assertAlmostEqual(t, 0.8 + 0.6 + (0.05 * r[0] - 0.8) / 1.5, places=12)
        self.assertAlmostEqual(out[-1][0], 0.8 + 0.6 + 1.2 / 1.5, places=12)
        self.assertTrue(all(b[0] > a[0] for a, b in zip(out, out[1:])))
        self.assertEqual([r for _, r in out if r[0] != 16], [r for r in rows if r[0] != 16])

    def test_constant_speed_and_the_pieces_compose(self):
        self.assertAlmostEqual(warp_time(3.0, 1.0, 4.0, speed=2.0), 1.0)
        # speed change before the stop: the stop comes at the warped time of its point
        self.assertAlmostEqual(warp_time(4.0, 0.0, 4.0, 1.0, (0.75, 1.0), (0.25, 2.0)), 1.0 + 3.0 / 2.0 + 1.0)
        times = [0.0, 1.0, 2.0]
        self.assertEqual(warp_rows(times, [[0], [1], [2]], speed=0.5), [(0.0, [0]), (2.0, [1]), (4.0, [2])])

    def test_bad_profiles_and_times_are_refused(self):
        for kw in ({"speed": 0.0}, {"hesitate": (1.5, 1.0)}, {"hesitate": (0.5, -1.0)},
                   {"speed_after": (0.5, 0.0)}, {"speed_after": (-0.1, 2.0)}):
            with self.assertRaises(InputError):
                warp_rows([0.0, 1.0], [[0], [1]], **kw)
        with self.assertRaises(InputError):
            warp_rows([0.0, 0.0], [[0], [1]])
        with self.assertRaises(InputError):
            warp_rows([0.0], [[0]])

    def test_cli_writes_a_replayable_csv(self):
        with tempfile.TemporaryDirectory() as d:
            src, dst = os.path.join(d, "in.csv"), os.path.join(d, "out.csv")
            with open(src, "w") as f:
                f.write("t_s,hand_x,yumi_joint_1_r\n")
                for k in range(21):
                    f.write("%.3f,%.3f,%.3f\n" % (0.1 * k, 0.01 * k, -0.02 * k))
            env = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
            r = subprocess.run([sys.executable, "-m", "tandem_client", "warp", src, "-o", dst, "--hesitate", "0.5,0.4",
                                "--speed-after", "0.5,2"], capture_output=True, text=True, env=env)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("21 rows -> 25 rows", r.stdout)
            rows = list(csv.DictReader(open(dst)))
            t = [float(x["t_s"]) for x in rows]
            self.assertTrue(all(b > a for a, b in zip(t, t[1:])))
            self.assertAlmostEqual(t[-1], 1.0 + 0.4 + 0.5, places=6)
            self.assertEqual(rows[-1]["yumi_joint_1_r"], "-0.400")
            r = subprocess.run([sys.executable, "-m", "tandem_client", "warp", src, "-o", dst, "--hesitate", "2,1"],
                               capture_output=True, text=True, env=env)
            self.assertEqual(r.returncode, 1)
            self.assertIn("progress must be in [0, 1]", r.stderr)


if __name__ == "__main__":
    unittest.main()

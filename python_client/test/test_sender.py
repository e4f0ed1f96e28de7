"""send's schedule (checked with a fake clock, not timed), CSV reading and the messages it makes."""

import os
import tempfile
import unittest

from tandem_client import msgs
from tandem_client.errors import InputError
from tandem_client.sender import poses_from_csv, send_poses


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def clock(self):
        return self.now

    def sleep(self, s):
        self.now += s


class Recorder:
    def __init__(self, clk):
        self.clk, self.sent = clk, []

    def publish(self, channel, data):
        self.sent.append((self.clk.now, channel, msgs.decode(data)))


class Sender(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.csv = os.path.join(self.dir.name, "p.csv")
        with open(self.csv, "w") as f:
            f.write("t_s,x,y\n1.0,0.1,0.2\n1.1,0.3,0.4\n1.4,0.5,0.6\n")

    def tearDown(self):
        self.dir.cleanup()

    def run_send(self, poses, **kw):
        clk = FakeClock()
        rec = Recorder(clk)
        n = send_poses(rec, poses, sleep=clk.sleep, clock=clk.clock, **kw)
        return n, [(round(t - 100.0, 9), c, m) for t, c, m in rec.sent]

    def test_real_time_speed_and_repeat(self):
        poses = poses_from_csv(self.csv, time_column="t_s", sigma=0.1)
        n, sent = self.run_send(poses, speed=2.0, repeat=2, first_seq=5, source_id=3)
        self.assertEqual(n, 6)
        # row times 0, 0.1, 0.4 s at speed 2; the second pass starts one mean period after the last
        self.assertEqual([t for t, _, _ in sent], [0.0, 0.05, 0.2, 0.3, 0.35, 0.5])
        self.assertEqual([m.seq for _, _, m in sent], [5, 6, 7, 8, 9, 10])
        m = sent[1][2]
        self.assertEqual((m.source_id, tuple(m.position)), (3, (0.3, 0.4, 0.0)))
        self.assertEqual(tuple(m.orientation), (1.0, 0.0, 0.0, 0.0))
        self.assertAlmostEqual(m.position_cov[0][0], 0.01)
        self.assertEqual(m.position_cov[0][1], 0.0)

    def test_fixed_rate(self):
        poses = poses_from_csv(self.csv)
        n, sent = self.run_send(poses, rate=50.0, channel="X")
        self.assertEqual([t for t, _, _ in sent], [0.0, 0.02, 0.04])
        self.assertEqual({c for _, c, _ in sent}, {"X"})

    def test_bad_inputs(self):
        poses = poses_from_csv(self.csv)
        with self.assertRaisesRegex(InputError, "rate"):
            self.run_send(poses)                                 # no time column and no rate
        with self.assertRaises(InputError):
            self.run_send(poses, rate=0.0)
        with open(self.csv, "w") as f:
            f.write("t_s,x,y\n0,0,0\n0,1,1\n")
        with self.assertRaisesRegex(InputError, "p.csv:3: time"):
            poses_from_csv(self.csv, time_column="t_s")
        with open(self.csv, "w") as f:
            f.write("t_s,a,b\n0,0,0\n")
        with self.assertRaisesRegex(InputError, "no position columns"):
            poses_from_csv(self.csv)
        cov = ["c%d" % k for k in range(9)]
        with open(self.csv, "w") as f:
            f.write("x,y,z," + ",".join(cov) + "\n1,2,3,1,2,0,2,1,0,0,0,1\n")
        with self.assertRaisesRegex(InputError, "positive semi-definite"):
            poses_from_csv(self.csv, cov_columns=cov)            # [[1,2],[2,1]] has eigenvalue -1
        with open(self.csv, "w") as f:
            f.write("x,y,z," + ",".join(cov) + "\n1,2,3,2,1,0,1,2,0,0,0,1\n")
        self.assertEqual(poses_from_csv(self.csv, cov_columns=cov)[0].cov[0], [2.0, 1.0, 0.0])


if __name__ == "__main__":
    unittest.main()

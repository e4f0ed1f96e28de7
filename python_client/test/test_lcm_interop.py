"""Interoperability with the C LCM 1.3.1 tools (liblcm-bin): lcm-logger records what the
client publishes (LC02 and LC03) and the client reads that log; lcm-logplayer replays a log the
client wrote and the client receives every message, including one over 64 KB."""

import os
import shutil
import signal
import subprocess
import tempfile
import time
import unittest

from lcm_test_util import LcmTestCase, handle_until
from tandem_client import msgs
from tandem_client.eventlog import EventLogWriter, read_events
from tandem_client.lcm import Lcm

TOOLS = all(shutil.which(t) for t in ("lcm-logger", "lcm-logplayer"))


def sample_payloads():
    p = msgs.human_pose_t()
    p.utime, p.seq, p.position = 123, 1, [0.1, 0.2, 0.3]
    b = msgs.task_belief_t()
    b.num_tasks = 5000
    b.task_names = ["task number %05d" % k for k in range(b.num_tasks)]
    b.probability = [k / b.num_tasks for k in range(b.num_tasks)]
    b.normalised = list(reversed(b.probability))
    b.decision, b.decision_name = 7, "task number 00007"
    return [("TANDEM_HUMAN_POSE", p.encode()), ("TANDEM_TASK_BELIEF", b.encode()),
            ("RAW_BIG", os.urandom(200000)), ("TANDEM_HUMAN_POSE", p.encode())]


@unittest.skipUnless(TOOLS, "lcm-logger / lcm-logplayer (Debian liblcm-bin) not installed")
class CTools(LcmTestCase):
    def setUp(self):
        super().setUp()
        self.dir = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.dir.cleanup()

    def test_lcm_logger_records_what_the_client_publishes(self):
        path = os.path.join(self.dir.name, "logger.lcmlog")
        payloads = sample_payloads()
        self.assertGreater(len(payloads[1][1]), 65536)
        with Lcm(self.url) as lc:
            lc.subscribe("NOTHING", lambda *a: None)    # opens the receive socket: sees the logger's self test
            logger = subprocess.Popen(["lcm-logger", "-q", "-f", "--lcm-url=" + self.url, path],
                                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
            try:
                # lcm-logger is ready once its LCM_SELF_TEST comes back and a probe reaches its file
                self.assertTrue(handle_until(lc, lambda: lc.stats["self_test"] > 0, 10.0),
                                "lcm-logger did not start")
                end = time.monotonic() + 10.0
                while not os.path.exists(path) or not read_events(path)[0]:
                    self.assertLess(time.monotonic(), end, "lcm-logger records nothing")
                    lc.publish("PROBE", b"probe")
                    time.sleep(0.05)
                for ch, data in payloads:
                    lc.publish(ch, data)
                    time.sleep(0.01)
                time.sleep(0.5)
            finally:
                logger.send_signal(signal.SIGINT)
                out = logger.communicate(timeout=10)[0]
        events, stats = read_events(path)
        self.assertEqual(stats.problems(), 0, out)
        probes = sum(1 for e in events if e.channel == "PROBE")
        self.assertEqual([e.channel for e in events[:probes]], ["PROBE"] * probes)
        events = events[probes:]
        self.assertEqual([(e.channel, bytes(e.data)) for e in events], payloads)
        self.assertEqual([e.eventnum for e in events], list(range(probes, probes + len(payloads))))
        self.assertTrue(all(b.timestamp >= a.timestamp for a, b in zip(events, events[1:])))
        self.assertEqual(msgs.decode(events[1].data).task_names[-1], "task number 04999")
        print("lcm-logger log: %d events, largest %d bytes" % (len(events), max(len(e.data) for e in events)))

    def test_lcm_logplayer_replays_a_log_the_client_wrote(self):
        path = os.path.join(self.dir.name, "client.lcmlog")
        payloads = sample_payloads()
        t0 = time.time_ns() // 1000
        with EventLogWriter(path) as w:
            for k, (ch, data) in enumerate(payloads):
                w.write(ch, data, timestamp=t0 + 20000 * k)      # 20 ms apart
        with Lcm(self.url) as lc:
            got = []
            lc.subscribe(".*", lambda c, d, t: got.append((c, d)))
            player = subprocess.Popen(["lcm-logplayer", "--lcm-url=" + self.url, "-s", "1", path],
                                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
            try:
                self.assertTrue(handle_until(lc, lambda: len(got) >= len(payloads), 10.0))
            finally:
                out = player.communicate(timeout=10)[0]
            self.assertEqual(player.returncode, 0, out)
            self.assertEqual(got, payloads)
            self.assertEqual(lc.stats.skipped(), 0)
            print("lcm-logplayer -> client: %d messages, %d reassembled from %d fragments"
                  % (len(got), lc.stats["reassembled"], lc.stats["fragments"]))


if __name__ == "__main__":
    unittest.main()

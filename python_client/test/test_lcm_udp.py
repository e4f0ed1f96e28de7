"""LCM over UDP multicast on loopback: URL parsing, the LC02/LC03 datagram layout, Python to
Python messages up to 300 KB, channel regular expressions, fragment reassembly and timeouts,
and bad datagrams skipped, warned about and counted."""

import inspect
import math
import os
import struct
import threading
import time
import unittest

from lcm_test_util import GROUP, LcmTestCase, handle_until, port_of, raw_sender
from tandem_client import msgs
from tandem_client.lcm import (DEFAULT_HANDLE_TIMEOUT, FRAGMENT_MAX, MAGIC_LONG, MAGIC_SHORT, SHORT_MAX, Lcm,
                               LcmError, encode_datagrams, parse_url)


class Urls(unittest.TestCase):
    def test_default_and_options(self):
        old = os.environ.pop("LCM_DEFAULT_URL", None)
        try:
            u = parse_url()
            self.assertEqual((u.group, u.port, u.ttl, u.recv_buf_size), ("239.255.76.67", 7667, 0, 0))
            os.environ["LCM_DEFAULT_URL"] = "udpm://239.1.2.3:7000?ttl=1"
            self.assertEqual(parse_url()[:3], ("239.1.2.3", 7000, 1))
        finally:
            os.environ.pop("LCM_DEFAULT_URL", None)
            if old is not None:
                os.environ["LCM_DEFAULT_URL"] = old
        u = parse_url("udpm://239.255.76.67:7667?ttl=0&recv_buf_size=2097152")
        self.assertEqual((u.ttl, u.recv_buf_size), (0, 2097152))
        self.assertEqual(str(u), "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=2097152")
        self.assertEqual(parse_url("udpm://239.255.76.67")[1:3], (7667, 0))

    def test_bad_urls_name_the_problem(self):
        for url, why in (("memq://", "only udpm"), ("udpm://10.0.0.1:7667", "not a multicast"),
                         ("udpm://239.255.76.67:99999", "(?i)port"), ("udpm://239.255.76.67:0", "port 0"), ("udpm://239.255.76.67:7667?ttl=300", "ttl"),
                         ("udpm://239.255.76.67:7667?ttl=x", "not an integer"),
                         ("udpm://239.255.76.67:7667?foo=1", "unknown option"),
                         ("udpm://not.an.ip.addr:7667", "IPv4")):
            with self.assertRaisesRegex(LcmError, why, msg=url):
                parse_url(url)


class DatagramLayout(unittest.TestCase):
    def test_short_message(self):
        (g,) = encode_datagrams("CH", b"payload", 7)
        self.assertEqual(g, struct.pack(">II", MAGIC_SHORT, 7) + b"CH\0payload")
        # the largest LC02: channel + NUL + payload = 65499 bytes
        self.assertEqual(len(encode_datagrams("CH", bytes(SHORT_MAX - 3), 0)), 1)
        self.assertEqual(len(encode_datagrams("CH", bytes(SHORT_MAX - 2), 0)), 2)

    def test_fragments_follow_lcm_wire_3_2(self):
        payload = bytes(range(256)) * 800                            # 204800 bytes
        grams = encode_datagrams("BIG", payload, 0xFFFFFFFF + 5)    # the seqno wraps to 4
        # ceil((3 + 1 + 204800) / 65487) = 4 fragments; offsets within the payload
        self.assertEqual(len(grams), 4)
        expect_offsets = [0, 65487 - 4, 2 * 65487 - 4, 3 * 65487 - 4]
        rebuilt = bytearray(len(payload))
        for k, g in enumerate(grams):
            magic, seq, size, off, no, n = struct.unpack_from(">IIIIHH", g)
            self.assertEqual((magic, seq, size, off, no, n), (MAGIC_LONG, 4, len(payload), expect_offsets[k], k, 4))
            self.assertLessEqual(len(g) - 20, FRAGMENT_MAX)
            body = g[20:]
            if k == 0:
                self.assertEqual(body[:4], b"BIG\0")
                body = body[4:]
            rebuilt[off:off + len(body)] = body
        self.assertEqual(bytes(rebuilt), payload)

    def test_bad_channels_are_refused(self):
        for ch in ("", "x" * 64, "a\0b"):
            with self.assertRaises(LcmError):
                encode_datagrams(ch, b"", 0)


class Loopback(LcmTestCase):
    def test_small_and_large_messages_python_to_python(self):
        with Lcm(self.url) as lc:
            got = []
            lc.subscribe("TANDEM_.*", lambda c, d, t: got.append((c, d, t)))
            small = os.urandom(100)
            large = os.urandom(300000)                            # 5 LC03 fragments
            t_before = time.time_ns() // 1000
            lc.publish("TANDEM_SMALL", small)
            lc.publish("TANDEM_LARGE", large)
            lc.publish("OTHER", b"not subscribed")
            self.assertTrue(handle_until(lc, lambda: len(got) >= 2 and lc.stats["unsubscribed"] >= 1))
            self.assertEqual([(c, d) for c, d, _ in got], [("TANDEM_SMALL", small), ("TANDEM_LARGE", large)])
            self.assertTrue(all(t >= t_before for _, _, t in got))
            self.assertEqual(lc.stats["reassembled"], 1)
            self.assertEqual(lc.stats["fragments"], 5)
            self.assertEqual(lc.stats.skipped(), 0)
            print("300000-byte message: %d fragments reassembled" % lc.stats["fragments"])

    def test_typed_subscription_and_anchored_regex(self):
        with Lcm(self.url) as lc:
            got = []
            lc.subscribe_messages("TANDEM_HUMAN_POSE", lambda c, m, t: got.append(m), msgs.human_pose_t)
            p = msgs.human_pose_t()
            p.seq = 3
            lc.publish("TANDEM_HUMAN_POSE", p)                 # a message object is encoded
            lc.publish("TANDEM_HUMAN_POSE_X", p.encode())      # no match: the pattern is anchored
            lc.publish("XTANDEM_HUMAN_POSE", p.encode())
            self.assertTrue(handle_until(lc, lambda: got and lc.stats["unsubscribed"] >= 2))
            self.assertEqual([m.seq for m in got], [3])

    def test_large_typed_message(self):
        b = msgs.task_belief_t()
        b.num_tasks = 4000
        b.task_names = ["task %04d" % k for k in range(b.num_tasks)]
        b.probability = [k / 4000 for k in range(4000)]
        b.normalised = b.probability
        b.decision, b.decision_name = 3999, "task 3999"
        self.assertGreater(len(b.encode()), 65536)
        with Lcm(self.url) as lc:
            got = []
            lc.subscribe_messages("TANDEM_TASK_BELIEF", lambda c, m, t: got.append(m))
            lc.publish("TANDEM_TASK_BELIEF", b)
            self.assertTrue(handle_until(lc, lambda: got))
            self.assertEqual(got[0].task_names[-1], "task 3999")
            self.assertEqual(got[0].probability, tuple(b.probability))


class HandleTimeout(LcmTestCase):
    def test_default_timeout_is_finite(self):
        default = inspect.signature(Lcm.handle).parameters["timeout"].default
        self.assertIs(default, DEFAULT_HANDLE_TIMEOUT)
        self.assertTrue(isinstance(default, float) and math.isfinite(default) and 0 < default <= 2.0, default)

    def test_handle_without_argument_returns_when_nothing_is_sent(self):
        with Lcm(self.url) as lc:
            lc.subscribe("TANDEM_CLIENT_QUIET_%d" % os.getpid(), lambda c, d, t: None)
            result = {}

            def run():                      # in a thread, so that a handle() that blocks fails, not hangs
                t0 = time.monotonic()
                result["n"] = lc.handle()
                result["s"] = time.monotonic() - t0
            th = threading.Thread(target=run, daemon=True)
            th.start()
            th.join(DEFAULT_HANDLE_TIMEOUT + 4.0)
            self.assertFalse(th.is_alive(), "handle() with no argument did not return when nothing was sent")
            self.assertEqual(result["n"], 0)
            self.assertLess(result["s"], DEFAULT_HANDLE_TIMEOUT + 2.0)
            if lc.stats["datagrams"] == 0:  # nothing at all arrived on this private port: it waited the default
                self.assertGreaterEqual(result["s"], DEFAULT_HANDLE_TIMEOUT * 0.9)
            print("handle() with nothing sent: returned %d after %.3f s" % (result["n"], result["s"]))


class BadDatagrams(LcmTestCase):
    def test_bad_datagrams_are_skipped_warned_and_counted(self):
        port = port_of(self.url)
        dst = (GROUP, port)
        raw = raw_sender()
        pose = msgs.human_pose_t().encode()
        with Lcm(self.url) as lc:
            got = []
            lc.subscribe_messages("T.*", lambda c, m, t: got.append((c, m)), msgs.human_pose_t)
            with self.assertLogs("tandem_client", level="WARNING") as logs:
                raw.sendto(b"LC0", dst)                                             # truncated
                raw.sendto(b"XXXXYYYYchan\0data", dst)                              # bad magic
                raw.sendto(struct.pack(">II", MAGIC_SHORT, 1) + b"x" * 80, dst)     # no NUL in 64 bytes
                raw.sendto(struct.pack(">IIIIHH", MAGIC_LONG, 2, 100, 0, 3, 2) + b"T\0", dst)   # k >= n
                raw.sendto(struct.pack(">IIII", MAGIC_LONG, 2, 100, 0), dst)        # short LC03 header
                raw.sendto(struct.pack(">IIIIHH", MAGIC_LONG, 3, 10, 8, 1, 2) + b"abcdef", dst)  # past size
                raw.sendto(struct.pack(">II", MAGIC_SHORT, 4) + b"TA\0" + bytes(8) + pose[8:], dst)  # fingerprint
                raw.sendto(struct.pack(">II", MAGIC_SHORT, 5) + b"TB\0" + pose[:100], dst)     # truncated payload
                raw.sendto(struct.pack(">II", MAGIC_SHORT, 6) + b"TC\0" + pose, dst)           # good
                self.assertTrue(handle_until(lc, lambda: got))
                lc.handle(0.2)
            st = lc.stats
            self.assertEqual([c for c, _ in got], ["TC"])
            self.assertEqual((st["truncated"], st["bad_magic"], st["bad_channel"], st["bad_fragment"],
                              st["fingerprint"], st["undecodable"]), (2, 1, 1, 2, 1, 1))
            self.assertEqual(st.skipped(), 8)
            kinds = " ".join(logs.output)
            for kind in ("truncated", "bad_magic", "bad_channel", "bad_fragment", "fingerprint", "undecodable"):
                self.assertIn("(%s)" % kind, kinds)
            self.assertEqual(len(logs.output), 6)                 # one warning per kind
            print("bad datagrams: %s" % dict(st))
        raw.close()

    def test_fragments_out_of_order_timeout_and_superseded(self):
        dst = (GROUP, port_of(self.url))
        raw = raw_sender()
        payload = os.urandom(150000)
        grams = encode_datagrams("FRAG", payload, 10)
        self.assertEqual(len(grams), 3)
        with Lcm(self.url, fragment_timeout=0.3) as lc:
            got = []
            lc.subscribe("FRAG", lambda c, d, t: got.append(d))
            for g in reversed(grams):                             # fragment 0 last
                raw.sendto(g, dst)
            self.assertTrue(handle_until(lc, lambda: got))
            self.assertEqual(got, [payload])
            with self.assertLogs("tandem_client", level="WARNING"):
                raw.sendto(grams[0], dst)                         # a message that never completes
                lc.handle_for(0.6)
                self.assertEqual(lc.stats["fragment_timeout"], 1)
                later = encode_datagrams("FRAG", payload, 11)
                raw.sendto(later[0], dst)
                raw.sendto(later[1], dst)
                raw.sendto(grams[2], dst)                         # seqno 10 again: supersedes 11
                for g in encode_datagrams("FRAG", b"short", 12):
                    raw.sendto(g, dst)
                self.assertTrue(handle_until(lc, lambda: len(got) == 2))
            self.assertEqual(got[1], b"short")
            self.assertEqual(lc.stats["fragment_superseded"], 1)
            self.assertEqual(lc.stats["reassembled"], 1)
        raw.close()

    def test_self_test_messages_of_c_programs_are_ignored(self):
        dst = (GROUP, port_of(self.url))
        raw = raw_sender()
        with Lcm(self.url) as lc:
            got = []
            lc.subscribe(".*", lambda c, d, t: got.append(c))
            raw.sendto(struct.pack(">II", MAGIC_SHORT, 0) + b"LCM_SELF_TEST\0lcm self test", dst)
            raw.sendto(struct.pack(">II", MAGIC_SHORT, 1) + b"REAL\0x", dst)
            self.assertTrue(handle_until(lc, lambda: got))
            self.assertEqual(got, ["REAL"])
            self.assertEqual(lc.stats["self_test"], 1)
        raw.close()


if __name__ == "__main__":
    unittest.main()

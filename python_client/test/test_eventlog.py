"""Event logs: the byte layout of lcm-wire.md §6, round trips, and corrupt or truncated logs
read without a traceback (events skipped, warned about and counted, resynchronised on the
sync word)."""

import os
import struct
import tempfile
import unittest

from tandem_client.errors import InputError
from tandem_client.eventlog import SYNC, EventLogReader, EventLogWriter, read_events


def event_bytes(num, ts, channel, data):
    c = channel.encode()
    return struct.pack(">Iqqii", SYNC, num, ts, len(c), len(data)) + c + data


class EventLogs(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.path = os.path.join(self.dir.name, "x.lcmlog")

    def tearDown(self):
        self.dir.cleanup()

    def write_raw(self, blob):
        with open(self.path, "wb") as f:
            f.write(blob)

    def test_writer_layout_and_round_trip(self):
        with EventLogWriter(self.path) as w:
            w.write("A", b"\x01\x02", timestamp=1000)
            w.write("CHANNEL_B", bytes(70000), timestamp=2000)
            w.write("A", b"", timestamp=3000)
        blob = open(self.path, "rb").read()
        self.assertEqual(blob, event_bytes(0, 1000, "A", b"\x01\x02") + event_bytes(1, 2000, "CHANNEL_B", bytes(70000))
                         + event_bytes(2, 3000, "A", b""))
        events, stats = read_events(self.path)
        self.assertEqual([(e.eventnum, e.timestamp, e.channel, bytes(e.data)) for e in events],
                         [(0, 1000, "A", b"\x01\x02"), (1, 2000, "CHANNEL_B", bytes(70000)), (2, 3000, "A", b"")])
        self.assertEqual(stats.problems(), 0)

    def test_empty_and_missing_files(self):
        self.write_raw(b"")
        self.assertEqual(read_events(self.path)[0], [])
        with self.assertRaisesRegex(InputError, "cannot read"):
            EventLogReader(os.path.join(self.dir.name, "missing.lcmlog"))

    def test_garbage_is_skipped_and_the_reader_resynchronises(self):
        good = [event_bytes(k, 100 * k, "C%d" % k, bytes([k]) * (k + 1)) for k in range(4)]
        blob = b"junk" + good[0] + b"\x00\xff garbage \xed\xa1" + good[1] + good[2] + good[3]
        self.write_raw(blob)
        with self.assertLogs("tandem_client", level="WARNING") as logs:
            events, stats = read_events(self.path)
        self.assertEqual([e.channel for e in events], ["C0", "C1", "C2", "C3"])
        self.assertEqual(stats["skipped_bytes"], 4 + len(b"\x00\xff garbage \xed\xa1"))
        self.assertEqual(stats.problems(), 1)
        self.assertEqual(len(logs.output), 1)             # one warning per kind
        self.write_raw(b"junk" + good[0] + good[1] + b"tail")
        self.assertEqual([e.channel for e in read_events(self.path)[0]], ["C0", "C1"])

    def test_corrupt_lengths_truncation_and_bad_channel(self):
        e0 = event_bytes(0, 1, "A", b"aaaa")
        bad_len = bytearray(event_bytes(1, 2, "B", b"bbbb"))
        bad_len[24:28] = struct.pack(">i", 40)                 # data length too long: swallows the next sync
        neg = bytearray(event_bytes(2, 3, "C", b"cc"))
        neg[20:24] = struct.pack(">i", 0)                      # channel length 0: out of range
        huge = bytearray(event_bytes(3, 4, "D", b"dd"))
        huge[24:28] = struct.pack(">i", 10 ** 9)               # runs past the end, more events follow
        badch = event_bytes(4, 5, "E", b"ee").replace(b"E", b"\xff", 1)
        e5 = event_bytes(5, 6, "F", b"ffff")
        e6 = event_bytes(6, 7, "G", b"gggggggg")
        blob = e0 + bytes(bad_len) + bytes(neg) + bytes(huge) + badch + e5 + e6[:-3]   # last one truncated
        self.write_raw(blob)
        with self.assertLogs("tandem_client", level="WARNING"):
            events, stats = read_events(self.path)
        self.assertEqual([(e.channel, bytes(e.data)) for e in events], [("A", b"aaaa"), ("F", b"ffff")])
        self.assertEqual(stats["bad_header"], 3)
        self.assertEqual(stats["bad_channel"], 1)
        self.assertEqual(stats["truncated"], 1)
        self.assertGreater(stats["skipped_bytes"], 0)
        print("corrupt log: %s" % dict(stats))

    def test_every_truncation_of_a_log_reads_a_prefix(self):
        blob = b"".join(event_bytes(k, k, "CH", bytes(range(k * 3))) for k in range(6))
        ends = []
        pos = 0
        for k in range(6):
            pos += 28 + 2 + 3 * k
            ends.append(pos)
        for n in range(len(blob) + 1):
            self.write_raw(blob[:n])
            r = EventLogReader(self.path)
            r_events = [e.eventnum for e in r]
            complete = sum(1 for e in ends if e <= n)
            self.assertEqual(r_events, list(range(complete)), n)
            self.assertEqual(r.stats["truncated"] + (1 if r.stats["skipped_bytes"] else 0), 0 if n in ends or n == 0 else 1, n)

    def test_append_continues_a_log(self):
        with EventLogWriter(self.path) as w:
            w.write("A", b"1", 1)
        with EventLogWriter(self.path, append=True) as w:
            w.write("B", b"2", 2)
        self.assertEqual([e.channel for e in read_events(self.path)[0]], ["A", "B"])


if __name__ == "__main__":
    unittest.main()

"""LCM event-log files (lcm-logger's format, ../shared/lcm-wire.md §6), standard library only.

>>> with EventLogWriter("run.lcmlog") as w:
...     w.write("TANDEM_HUMAN_POSE", pose.encode(), timestamp=pose.utime)
>>> r = EventLogReader("run.lcmlog")
>>> for ev in r:
...     print(ev.eventnum, ev.timestamp, ev.channel, len(ev.data))
>>> r.stats          # events, skipped_bytes, bad_header, truncated, ...

Each event is ``sync 0xEDA1DA01 (u32) | eventnum (i64) | timestamp µs (i64) | channel length
(i32) | data length (i32) | channel | data``, big-endian, with no file header. The reader
scans for the sync word, so it resynchronises after garbage (counted as ``skipped_bytes``);
an event whose lengths are out of range (channel 1..999 bytes, data ≥ 0), whose extent
swallows the next event's sync word, or whose channel is not UTF-8 is skipped, and a last
event cut off by the end of the file is counted as ``truncated``. Each kind is warned about
once per read and counted in :attr:`EventLogReader.stats`.
"""

import collections
import logging
import mmap
import os
import struct
import time

from .errors import InputError

log = logging.getLogger("tandem_client.eventlog")

SYNC = 0xEDA1DA01
SYNC_BYTES = struct.pack(">I", SYNC)
HEADER = struct.Struct(">Iqqii")

Event = collections.namedtuple("Event", "eventnum timestamp channel data")
Event.__doc__ = "One log event: eventnum (int), timestamp (µs since the epoch), channel (str), data (bytes)."


class LogStats(collections.Counter):
    """Counters of an :class:`EventLogReader`: ``events`` read, and the problems
    ``skipped_bytes`` (garbage between events), ``bad_header`` (lengths out of range or no
    sync word after the event), ``bad_channel`` (not UTF-8), ``truncated`` (an event cut off
    at the end of the file)."""

    PROBLEMS = ("bad_header", "bad_channel", "truncated")

    def problems(self):
        return sum(self[k] for k in self.PROBLEMS) + (1 if self["skipped_bytes"] else 0)


class EventLogReader:
    """Iterate over the events of an LCM log file; the counters are in :attr:`stats`.

    A missing or unreadable file raises :class:`InputError`; corrupt content never raises."""

    def __init__(self, path):
        self.path = str(path)
        self.stats = LogStats()
        self._warned = set()
        try:
            with open(self.path, "rb") as f:
                self.size = os.fstat(f.fileno()).st_size
        except OSError as e:
            raise InputError("%s: cannot read (%s)" % (self.path, e.strerror)) from None

    def _warn(self, kind, offset, detail):
        if kind not in self._warned:
            self._warned.add(kind)
            log.warning("%s: offset %d: %s; further problems of this kind are only counted",
                        self.path, offset, detail)

    def __iter__(self):
        self.stats = LogStats()
        self._warned = set()
        if self.size == 0:
            return
        with open(self.path, "rb") as f:
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as m:
                yield from self._scan(m, len(m))

    def _scan(self, m, size):
        pos = 0
        while pos < size:
            i = m.find(SYNC_BYTES, pos)
            if i < 0:
                self.stats["skipped_bytes"] += size - pos
                self._warn("garbage", pos, "%d bytes without a sync word at the end" % (size - pos))
                return
            if i > pos:
                self.stats["skipped_bytes"] += i - pos
                self._warn("garbage", pos, "%d bytes of garbage before a sync word" % (i - pos))
            if i + HEADER.size > size:
                self.stats["truncated"] += 1
                self._warn("truncated", i, "event header cut off by the end of the file")
                return
            _, eventnum, timestamp, clen, dlen = HEADER.unpack_from(m, i)
            if not 0 < clen < 1000 or dlen < 0:
                self.stats["bad_header"] += 1
                self._warn("bad_header", i, "channel length %d or data length %d out of range" % (clen, dlen))
                pos = i + 1
                continue
            end = i + HEADER.size + clen + dlen
            if end > size:
                if m.find(SYNC_BYTES, i + 1) >= 0:      # a later event exists: the lengths are corrupt
                    self.stats["bad_header"] += 1
                    self._warn("bad_header", i, "event runs past the end of the file but more events follow")
                    pos = i + 1
                    continue
                self.stats["truncated"] += 1
                self._warn("truncated", i, "last event cut off (%d of %d bytes)" % (size - i, end - i))
                return
            if end + 4 <= size and m[end:end + 4] != SYNC_BYTES and m.find(SYNC_BYTES, i + 1, end) >= 0:
                # not followed by a sync word and another event starts inside: the lengths are corrupt
                self.stats["bad_header"] += 1
                self._warn("bad_header", i, "event overlaps the next sync word (length corrupt?)")
                pos = i + 1
                continue
            raw = m[i + HEADER.size:i + HEADER.size + clen]
            try:
                channel = raw.decode("utf-8")
            except UnicodeDecodeError:
                self.stats["bad_channel"] += 1
                self._warn("bad_channel", i, "channel name is not UTF-8")
                pos = i + 1
                continue
            self.stats["events"] += 1
            yield Event(eventnum, timestamp, channel, m[i + HEADER.size + clen:end])
            pos = end


def read_events(path):
    """All events of a log as a list, and the reader's counters: ``(events, stats)``."""
    r = EventLogReader(path)
    events = list(r)
    return events, r.stats


class EventLogWriter:
    """Write an LCM log that lcm-logplayer and lcm-logger's readers accept.

    Event numbers count 0, 1, 2, … as lcm-logger writes them; ``timestamp`` defaults to now
    (µs since the epoch). ``append=True`` continues an existing log (numbering restarts at 0,
    as the C writer does)."""

    def __init__(self, path, append=False):
        self.path = str(path)
        try:
            self._f = open(self.path, "ab" if append else "wb")
        except OSError as e:
            raise InputError("%s: cannot write (%s)" % (self.path, e.strerror)) from None
        self.count = 0

    def write(self, channel, data, timestamp=None):
        """Append one event; ``data`` is an encoded payload (bytes) or a message object."""
        if hasattr(data, "encode") and not isinstance(data, (bytes, bytearray, memoryview)):
            data = data.encode()
        raw = channel.encode("utf-8")
        if not 0 < len(raw) < 1000:
            raise InputError("channel %r: must be 1..999 bytes" % channel)
        if timestamp is None:
            timestamp = time.time_ns() // 1000
        self._f.write(HEADER.pack(SYNC, self.count, int(timestamp), len(raw), len(data)) + raw + bytes(data))
        self.count += 1

    def flush(self):
        self._f.flush()

    def close(self):
        if not self._f.closed:
            self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

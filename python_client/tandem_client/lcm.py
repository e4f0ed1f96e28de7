"""LCM 1.3.1 over UDP multicast with the standard library only (../shared/lcm-wire.md §1–§3).

>>> with Lcm("udpm://239.255.76.67:7667?ttl=0") as lc:
...     lc.subscribe("TANDEM_.*", lambda channel, data, recv_utime: print(channel, len(data)))
...     lc.publish("TANDEM_HUMAN_POSE", pose.encode())
...     lc.handle(timeout=0.1)      # 0 when nothing arrived; without an argument it waits 1 s

Messages up to 65499 bytes (channel + NUL + payload) go out as one "LC02" datagram, larger
ones as "LC03" fragments of 65487 bytes, exactly as the C library sends them. The receiver
reassembles fragments that arrive in any order, drops partial messages after
``fragment_timeout`` seconds, and skips (warns about once per kind and counts in
:attr:`Lcm.stats`) every datagram it cannot use: too short, unknown magic, bad fragment
header, channel name missing or longer than 63 bytes. Channel ``LCM_SELF_TEST`` (the C
library's start-up probe) is dropped silently and counted as ``self_test``.
"""

import collections
import logging
import os
import re
import select
import socket
import struct
import time
import urllib.parse

from .errors import TandemClientError

log = logging.getLogger("tandem_client.lcm")

DEFAULT_URL = "udpm://239.255.76.67:7667?ttl=0"
MAGIC_SHORT = 0x4C433032
MAGIC_LONG = 0x4C433033
SHORT_MAX = 65499          # channel + NUL + payload in one LC02 datagram (Linux)
FRAGMENT_MAX = 65487       # content bytes per LC03 fragment (Linux)
CHANNEL_MAX = 63
MESSAGE_MAX = 1 << 28
SELF_TEST_CHANNEL = "LCM_SELF_TEST"
DEFAULT_HANDLE_TIMEOUT = 1.0   # s: how long Lcm.handle() waits when no timeout is given


class LcmError(TandemClientError):
    """A bad LCM URL, channel or message, or a socket that cannot be set up."""


class Url(collections.namedtuple("Url", "group port ttl recv_buf_size")):
    """A parsed ``udpm://GROUP:PORT?ttl=N&recv_buf_size=N`` URL."""

    def __str__(self):
        q = "ttl=%d" % self.ttl
        if self.recv_buf_size:
            q += "&recv_buf_size=%d" % self.recv_buf_size
        return "udpm://%s:%d?%s" % (self.group, self.port, q)


def parse_url(url=None):
    """Parse an LCM UDP multicast URL; ``None`` means ``$LCM_DEFAULT_URL`` or the LCM default.

    Only the ``udpm`` provider is supported. The group must be an IPv4 multicast address
    (224.0.0.0/4), the port 1–65535, ``ttl`` 0–255 (default 0: never leaves the host).
    Raises :class:`LcmError` naming the problem."""
    if url is None:
        url = os.environ.get("LCM_DEFAULT_URL") or DEFAULT_URL
    try:
        u = urllib.parse.urlsplit(url)
        port = u.port
    except ValueError as e:
        raise LcmError("LCM URL %r: %s" % (url, e)) from None
    if u.scheme != "udpm":
        raise LcmError("LCM URL %r: provider %r is not supported (only udpm://)" % (url, u.scheme))
    group = u.hostname or "239.255.76.67"
    try:
        packed = socket.inet_aton(group)
    except OSError:
        raise LcmError("LCM URL %r: %r is not an IPv4 address" % (url, group)) from None
    if not 224 <= packed[0] <= 239 or group.count(".") != 3:
        raise LcmError("LCM URL %r: %s is not a multicast group (224.0.0.0/4)" % (url, group))
    if port is None:
        port = 7667
    if not 1 <= port <= 65535:
        raise LcmError("LCM URL %r: port %d out of range" % (url, port))
    opts = {"ttl": 0, "recv_buf_size": 0}
    for key, values in urllib.parse.parse_qs(u.query, keep_blank_values=True).items():
        if key not in opts:
            raise LcmError("LCM URL %r: unknown option %r (known: ttl, recv_buf_size)" % (url, key))
        try:
            opts[key] = int(values[-1])
        except ValueError:
            raise LcmError("LCM URL %r: %s=%r is not an integer" % (url, key, values[-1])) from None
    if not 0 <= opts["ttl"] <= 255:
        raise LcmError("LCM URL %r: ttl=%d out of range 0..255" % (url, opts["ttl"]))
    if opts["recv_buf_size"] < 0:
        raise LcmError("LCM URL %r: recv_buf_size must be >= 0" % url)
    return Url(group, port, opts["ttl"], opts["recv_buf_size"])


def check_channel(channel):
    """Return ``channel`` encoded as UTF-8 after checking 1..63 bytes without NUL."""
    if not isinstance(channel, str):
        raise LcmError("channel must be a string, not %s" % type(channel).__name__)
    raw = channel.encode("utf-8")
    if not raw or len(raw) > CHANNEL_MAX or b"\0" in raw:
        raise LcmError("channel %r: must be 1..%d bytes without NUL" % (channel, CHANNEL_MAX))
    return raw


def encode_datagrams(channel, payload, seqno):
    """The datagrams the C library sends for one message: one LC02, or LC03 fragments."""
    raw = check_channel(channel)
    payload = bytes(payload)
    if len(payload) > MESSAGE_MAX:
        raise LcmError("message of %d bytes exceeds LCM's %d" % (len(payload), MESSAGE_MAX))
    seqno &= 0xFFFFFFFF
    body = raw + b"\0" + payload
    if len(body) <= SHORT_MAX:
        return [struct.pack(">II", MAGIC_SHORT, seqno) + body]
    nfrag = -(-len(body) // FRAGMENT_MAX)
    if nfrag > 65535:
        raise LcmError("message needs %d fragments, more than 65535" % nfrag)
    out = []
    for k in range(nfrag):
        chunk = body[k * FRAGMENT_MAX:(k + 1) * FRAGMENT_MAX]
        offset = 0 if k == 0 else k * FRAGMENT_MAX - len(raw) - 1
        out.append(struct.pack(">IIIIHH", MAGIC_LONG, seqno, len(payload), offset, k, nfrag) + chunk)
    return out


class Subscription:
    """A channel regular expression (anchored, as LCM's ``^…$``) and its handler."""

    def __init__(self, pattern, handler):
        self.pattern = pattern
        self.regex = re.compile("(?:%s)\\Z" % pattern)
        self.handler = handler

    def matches(self, channel):
        return self.regex.match(channel) is not None


class _Partial:
    __slots__ = ("seqno", "size", "nfrag", "buf", "got", "channel", "started")

    def __init__(self, seqno, size, nfrag, now):
        self.seqno, self.size, self.nfrag = seqno, size, nfrag
        self.buf = bytearray(size)
        self.got = set()
        self.channel = None
        self.started = now


class Stats(collections.Counter):
    """Counters of an :class:`Lcm` (a :class:`collections.Counter`; missing keys read 0).

    Keys: ``datagrams``, ``messages``, ``short``, ``fragments``, ``reassembled``,
    ``published``, ``self_test``, ``unsubscribed``, ``decoded``, and the skipped kinds
    ``truncated``, ``bad_magic``, ``bad_fragment``, ``bad_channel``, ``fragment_timeout``,
    ``fragment_superseded`` (datagrams) and ``fingerprint``, ``undecodable`` (payloads of
    :meth:`Lcm.subscribe_messages`)."""

    SKIPPED = ("truncated", "bad_magic", "bad_fragment", "bad_channel", "fragment_timeout",
               "fragment_superseded", "fingerprint", "undecodable")

    def skipped(self):
        return sum(self[k] for k in self.SKIPPED)


class Lcm:
    """An LCM UDP multicast endpoint: :meth:`publish`, :meth:`subscribe`, :meth:`handle`.

    The transmit socket is opened at construction (with LCM's connectivity check: it fails
    with a clear :class:`LcmError` when there is no multicast route), the receive socket at
    the first :meth:`subscribe`. ``fragment_timeout`` (s) bounds how long a partial LC03
    message waits for its missing fragments."""

    def __init__(self, url=None, fragment_timeout=1.0, max_partials=64):
        self.url = parse_url(url) if not isinstance(url, Url) else url
        self.fragment_timeout = float(fragment_timeout)
        self.max_partials = int(max_partials)
        self.stats = Stats()
        self._subs = []
        self._rx = None
        self._seqno = 0
        self._partials = collections.OrderedDict()   # sender address -> _Partial
        self._warned = set()
        self._addr = (self.url.group, self.url.port)
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            probe.connect(self._addr)
        except OSError as e:
            raise LcmError("%s: no multicast route (%s); LCM needs one, see scripts/loopback-multicast.sh"
                           % (self.url, e.strerror)) from None
        finally:
            probe.close()
        self._tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, self.url.ttl)
            self._tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        except OSError as e:
            self._tx.close()
            raise LcmError("%s: cannot set up the transmit socket (%s)" % (self.url, e.strerror)) from None

    # ---- sending -------------------------------------------------------------------------
    def publish(self, channel, data):
        """Send one message (``data``: an encoded payload, bytes) on ``channel``."""
        if hasattr(data, "encode") and not isinstance(data, (bytes, bytearray, memoryview)):
            data = data.encode()
        grams = encode_datagrams(channel, data, self._seqno)
        self._seqno = (self._seqno + 1) & 0xFFFFFFFF
        try:
            for g in grams:
                self._tx.sendto(g, self._addr)
        except OSError as e:
            raise LcmError("publish on %s: %s" % (channel, e.strerror)) from None
        self.stats["published"] += 1

    # ---- receiving -----------------------------------------------------------------------
    def subscribe(self, pattern, handler):
        """Call ``handler(channel, data, recv_utime)`` for every message whose channel matches
        the regular expression ``pattern`` in full. Returns the :class:`Subscription`."""
        try:
            sub = Subscription(pattern, handler)
        except re.error as e:
            raise LcmError("channel pattern %r: %s" % (pattern, e)) from None
        if self._rx is None:
            self._open_rx()
        self._subs.append(sub)
        return sub

    def subscribe_messages(self, pattern, handler, msg_type=None):
        """Like :meth:`subscribe`, but decode each payload first and call
        ``handler(channel, msg, recv_utime)`` with the message object. With ``msg_type`` only
        that type is accepted; without it any type of :mod:`tandem_client.msgs`. A payload
        with a wrong fingerprint or that does not decode is skipped, warned about (once per
        kind) and counted in :attr:`stats` as ``fingerprint`` or ``undecodable``."""
        from . import msgs

        def on_raw(channel, data, recv_utime):
            try:
                msg = msgs.decode(data, msg_type)
            except msgs.DecodeError as e:
                self._skip(e.reason, "channel %s: %s" % (channel, e))
                return
            self.stats["decoded"] += 1
            handler(channel, msg, recv_utime)

        return self.subscribe(pattern, on_raw)

    def unsubscribe(self, sub):
        """Remove a subscription returned by :meth:`subscribe`."""
        self._subs.remove(sub)

    def _open_rx(self):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            if hasattr(socket, "SO_REUSEPORT") and os.uname().sysname in ("Darwin", "FreeBSD"):
                s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
            want = self.url.recv_buf_size or 2 * 1024 * 1024
            try:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, want)
            except OSError:
                pass
            s.bind(("", self.url.port))
            mreq = struct.pack("4s4s", socket.inet_aton(self.url.group), socket.inet_aton("0.0.0.0"))
            s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, mreq)
        except OSError as e:
            s.close()
            raise LcmError("%s: cannot set up the receive socket (%s)" % (self.url, e.strerror)) from None
        s.setblocking(False)
        self._rx = s

    def fileno(self):
        """The receive socket's descriptor (for ``select``); -1 before the first subscribe."""
        return self._rx.fileno() if self._rx is not None else -1

    def handle(self, timeout=DEFAULT_HANDLE_TIMEOUT):
        """Wait up to ``timeout`` seconds (default :data:`DEFAULT_HANDLE_TIMEOUT`, 1 s; ``0``:
        do not wait; ``None``: wait forever) for datagrams, then process every datagram already
        queued and drop partial LC03 messages older than ``fragment_timeout``.

        Returns the number of complete messages dispatched to subscribers: ``0`` when the
        timeout passed with nothing received (no exception is raised), and also ``0`` when
        only datagrams that are skipped, unsubscribed or fragments of a message not yet
        complete arrived. Call it in a loop to keep receiving; the finite default keeps such a
        loop responsive (its condition, Ctrl-C) and the fragment expiry running when the
        network is quiet."""
        if self._rx is None:
            raise LcmError("handle() before subscribe(): nothing to receive")
        ready, _, _ = select.select([self._rx], [], [], timeout)
        n = 0
        if ready:
            while True:
                try:
                    data, addr = self._rx.recvfrom(65536)
                except (BlockingIOError, InterruptedError):
                    break
                n += self._on_datagram(data, addr, time.time_ns() // 1000)
        self._expire(time.monotonic())
        return n

    def handle_for(self, seconds):
        """Handle messages for ``seconds`` (wall time); returns how many were dispatched."""
        end = time.monotonic() + seconds
        n = 0
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return n
            n += self.handle(left)

    def _skip(self, kind, detail):
        self.stats[kind] += 1
        if kind not in self._warned:
            self._warned.add(kind)
            log.warning("skipped (%s): %s; further ones of this kind are only counted", kind, detail)

    def _on_datagram(self, data, addr, recv_utime):
        self.stats["datagrams"] += 1
        if len(data) < 8:
            self._skip("truncated", "%d bytes from %s:%d" % (len(data), addr[0], addr[1]))
            return 0
        magic, seqno = struct.unpack_from(">II", data)
        if magic == MAGIC_SHORT:
            end = data.find(b"\0", 8, 8 + CHANNEL_MAX + 1)
            if end < 0:
                self._skip("bad_channel" if len(data) > 8 + CHANNEL_MAX else "truncated",
                           "LC02 from %s:%d without a NUL-terminated channel of <= 63 bytes" % addr)
                return 0
            self.stats["short"] += 1
            return self._deliver(data[8:end], data[end + 1:], recv_utime)
        if magic == MAGIC_LONG:
            return self._on_fragment(data, addr, seqno, recv_utime)
        self._skip("bad_magic", "magic 0x%08x from %s:%d" % ((magic,) + addr))
        return 0

    def _on_fragment(self, data, addr, seqno, recv_utime):
        if len(data) < 20:
            self._skip("truncated", "LC03 header of %d bytes" % len(data))
            return 0
        size, offset, k, nfrag = struct.unpack_from(">IIHH", data, 8)
        chunk = memoryview(data)[20:]
        if nfrag == 0 or k >= nfrag or size > MESSAGE_MAX or size == 0 and nfrag > 1:
            self._skip("bad_fragment", "fragment %d of %d, message size %d" % (k, nfrag, size))
            return 0
        self.stats["fragments"] += 1
        now = time.monotonic()
        p = self._partials.get(addr)
        if p is not None and (p.seqno != seqno or p.size != size or p.nfrag != nfrag):
            del self._partials[addr]
            self._skip("fragment_superseded", "message %d from %s:%d incomplete (%d of %d fragments) when "
                       "message %d began" % (p.seqno, addr[0], addr[1], len(p.got), p.nfrag, seqno))
            p = None
        if p is None:
            if len(self._partials) >= self.max_partials:
                _, old = self._partials.popitem(last=False)
                self._skip("fragment_timeout", "too many partial messages; dropped message %d" % old.seqno)
            p = self._partials[addr] = _Partial(seqno, size, nfrag, now)
        if k in p.got:
            return 0
        if k == 0:
            end = bytes(chunk[:CHANNEL_MAX + 1]).find(b"\0")
            if end < 0:
                del self._partials[addr]
                self._skip("bad_channel", "LC03 fragment 0 without a NUL-terminated channel of <= 63 bytes")
                return 0
            p.channel = bytes(chunk[:end])
            chunk = chunk[end + 1:]
        if offset + len(chunk) > size:
            del self._partials[addr]
            self._skip("bad_fragment", "fragment %d: offset %d + %d bytes > message size %d"
                       % (k, offset, len(chunk), size))
            return 0
        p.buf[offset:offset + len(chunk)] = chunk
        p.got.add(k)
        if len(p.got) < p.nfrag:
            return 0
        del self._partials[addr]
        self.stats["reassembled"] += 1
        return self._deliver(p.channel, bytes(p.buf), recv_utime)

    def _expire(self, now):
        for addr in [a for a, p in self._partials.items() if now - p.started > self.fragment_timeout]:
            p = self._partials.pop(addr)
            self._skip("fragment_timeout", "message %d from %s:%d: %d of %d fragments after %.3g s"
                       % (p.seqno, addr[0], addr[1], len(p.got), p.nfrag, self.fragment_timeout))

    def _deliver(self, raw_channel, payload, recv_utime):
        try:
            channel = raw_channel.decode("utf-8")
        except UnicodeDecodeError:
            self._skip("bad_channel", "channel is not UTF-8: %r" % raw_channel)
            return 0
        if not channel:
            self._skip("bad_channel", "empty channel name")
            return 0
        if channel == SELF_TEST_CHANNEL:
            self.stats["self_test"] += 1
            return 0
        subs = [s for s in self._subs if s.matches(channel)]
        if not subs:
            self.stats["unsubscribed"] += 1
            return 0
        self.stats["messages"] += 1
        for s in subs:
            s.handler(channel, payload, recv_utime)
        return 1

    # ---- lifetime ------------------------------------------------------------------------
    def close(self):
        """Close both sockets (idempotent)."""
        for s in (self._tx, self._rx):
            if s is not None:
                s.close()
        self._rx = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def multicast_available(url=None):
    """``(True, "")`` when an :class:`Lcm` on ``url`` can publish and receive its own
    message within 1 s, else ``(False, reason)``. Tests use it to skip with a clear message."""
    try:
        with Lcm(url) as lc:
            got = []
            lc.subscribe("TANDEM_CLIENT_PROBE", lambda c, d, t: got.append(d))
            token = os.urandom(8)
            lc.publish("TANDEM_CLIENT_PROBE", token)
            end = time.monotonic() + 1.0
            while token not in got and time.monotonic() < end:
                lc.handle(0.05)
            return (True, "") if token in got else (False, "own multicast message not received in 1 s")
    except LcmError as e:
        return False, str(e)

"""Helpers shared by the LCM tests: a private port per test, a multicast check that skips
with a clear message, and a raw socket for injecting datagrams."""

import os
import socket
import time
import unittest

from tandem_client.lcm import multicast_available

GROUP = "239.255.76.67"
# Ports 7800-7899, shifted by the process id so that parallel runs do not share a port.
_BASE = 7800 + (os.getpid() % 10) * 10
_next = [0]
_checked = {}


def fresh_url():
    _next[0] += 1
    return "udpm://%s:%d?ttl=0" % (GROUP, _BASE + _next[0] % 10)


def need_multicast(test, url):
    ok, why = _checked.get(url) or multicast_available(url)
    _checked[url] = (ok, why)
    if not ok:
        test.skipTest("LCM UDP multicast on this host is not possible (%s); run "
                      "scripts/loopback-multicast.sh as root to route 224.0.0.0/4 through lo" % why)


def raw_sender(ttl=0):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, ttl)
    s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
    return s


def port_of(url):
    return int(url.split(":")[2].split("?")[0])


def handle_until(lc, cond, timeout=3.0):
    end = time.monotonic() + timeout
    while not cond() and time.monotonic() < end:
        lc.handle(0.05)
    return cond()


class LcmTestCase(unittest.TestCase):
    def setUp(self):
        self.url = fresh_url()
        need_multicast(self, self.url)

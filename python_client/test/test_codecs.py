"""The committed lcm-gen modules equal a fresh lcm-gen run, their fingerprints equal an
independent implementation of lcm-gen's hash (lcm-wire.md §5), and every type round-trips and
has the byte layout of lcm-wire.md §4."""

import math
import pathlib
import re
import shutil
import struct
import subprocess
import tempfile
import unittest

import tandem_client
from tandem_client import msgs

HERE = pathlib.Path(__file__).resolve().parent
LCMTYPES = HERE.parent.parent / "lcmtypes"
GENERATED = HERE.parent / "tandem_client" / "msgs" / "tandem"
PRIMITIVES = {"int8_t", "int16_t", "int32_t", "int64_t", "byte", "float", "double", "string", "boolean"}
M64 = (1 << 64) - 1


# ---- an independent fingerprint, from the .lcm text (lcm-wire.md §5) ------------------------
def parse_lcm(text):
    """{struct name: [(member name, type, [dimension strings])]} of a .lcm file (the subset
    tandem uses: primitive members, fixed or variable array dimensions, one member per line)."""
    text = re.sub(r"//[^\n]*", "", text)
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    out = {}
    for name, body in re.findall(r"struct\s+(\w+)\s*\{(.*?)\}", text, flags=re.S):
        members = []
        for decl in body.split(";"):
            decl = decl.strip()
            if not decl:
                continue
            m = re.fullmatch(r"([\w.]+)\s+(\w+)\s*((?:\[\s*\w+\s*\])*)", decl)
            assert m, "cannot parse member %r" % decl
            dims = re.findall(r"\[\s*(\w+)\s*\]", m.group(3))
            members.append((m.group(2), m.group(1), dims))
        out[name] = members
    return out


def _s64(v):
    v &= M64
    return v - (1 << 64) if v >> 63 else v


def hash_update(v, c):
    c = c & 0xFF
    c = c - 256 if c > 127 else c                        # C char is signed on x86
    return _s64(((v << 8) ^ (v >> 55)) + c)              # v is a signed int64: >> is arithmetic


def hash_string(v, s):
    v = hash_update(v, len(s))
    for b in s.encode():
        v = hash_update(v, b)
    return v


def base_hash(members):
    v = 0x12345678
    for name, typ, dims in members:
        v = hash_string(v, name)
        if typ in PRIMITIVES:
            v = hash_string(v, typ)
        v = hash_update(v, len(dims))
        for d in dims:
            v = hash_update(v, 0 if d.isdigit() else 1)
            v = hash_string(v, d)
    return v


def fingerprint_of(members):
    assert all(t in PRIMITIVES for _, t, _ in members), "nested types are not used by tandem"
    h = base_hash(members) & M64
    return ((h << 1) + ((h >> 63) & 1)) & M64


class Fingerprints(unittest.TestCase):
    def test_reference_vector_of_lcm_wire_md(self):
        members = parse_lcm("struct x { int64_t utime; int32_t seq; string frame; double position[3];"
                            " double orientation[4]; int32_t n; float values[n]; }")["x"]
        self.assertEqual(base_hash(members) & M64, 0x1cc22325a3db05a2)
        self.assertEqual(fingerprint_of(members), 0x3984464b47b60b44)

    def test_generated_fingerprints_equal_the_independent_hash(self):
        files = sorted(LCMTYPES.glob("*.lcm"))
        self.assertEqual(len(files), 6)
        seen = 0
        for f in files:
            for name, members in parse_lcm(f.read_text()).items():
                mine = fingerprint_of(members)
                gen = getattr(msgs, name)
                self.assertEqual(msgs.fingerprint(gen), mine, name)
                self.assertEqual(gen().encode()[:8], struct.pack(">Q", mine), name)
                print("fingerprint %-20s 0x%016x" % (name, mine))
                seen += 1
        self.assertEqual(seen, 6)

    @unittest.skipUnless(shutil.which("lcm-gen"), "lcm-gen (liblcm-bin) not installed")
    def test_cpp_headers_carry_the_same_hash(self):
        with tempfile.TemporaryDirectory() as d:
            subprocess.run(["lcm-gen", "-x", "--cpp-hpath", d] + [str(p) for p in sorted(LCMTYPES.glob("*.lcm"))],
                           check=True, stdout=subprocess.DEVNULL)
            for t in msgs.TYPES:
                text = (pathlib.Path(d) / "tandem" / (t.__name__ + ".hpp")).read_text()
                m = re.search(r"int64_t hash = (0x[0-9a-f]+)LL", text)
                self.assertIsNotNone(m, t.__name__)
                base = int(m.group(1), 16)
                self.assertEqual(((base << 1) + (base >> 63)) & M64, msgs.fingerprint(t), t.__name__)


@unittest.skipUnless(shutil.which("lcm-gen"), "lcm-gen (liblcm-bin) not installed: cannot check the committed codecs")
class GeneratedModules(unittest.TestCase):
    def test_committed_modules_equal_a_fresh_lcm_gen_run(self):
        with tempfile.TemporaryDirectory() as d:
            subprocess.run(["lcm-gen", "-p", "--ppath", d, "--package-prefix", "tandem_client.msgs"]
                           + [str(p) for p in sorted(LCMTYPES.glob("*.lcm"))], check=True, stdout=subprocess.DEVNULL)
            fresh = pathlib.Path(d) / "tandem_client" / "msgs" / "tandem"
            names = sorted(p.name for p in fresh.glob("*.py"))
            self.assertEqual(names, sorted(p.name for p in GENERATED.glob("*.py")),
                             "run python_client/tools/regen-msgs.sh")
            for n in names:
                self.assertEqual((fresh / n).read_bytes(), (GENERATED / n).read_bytes(),
                                 "%s differs from lcm-gen's output: run python_client/tools/regen-msgs.sh" % n)


def sample_messages():
    p = msgs.human_pose_t()
    p.utime, p.seq, p.source_id = 1700000000123456, 42, -3
    p.position = [0.5, -0.25, 1.0 / 3.0]
    p.orientation = [1.0, 0.0, 0.0, 0.0]
    p.position_cov = [[1e-4, 1e-6, 0.0], [1e-6, 2e-4, 0.0], [0.0, 0.0, 3e-4]]
    r = msgs.robot_joint_state_t()
    r.utime, r.seq = 5, 6
    r.position = [0.1 * k for k in range(14)]
    r.velocity = [-0.01 * k for k in range(14)]
    r.effort = [float(k) for k in range(14)]
    j = msgs.joint_target_t()
    j.utime, j.seq, j.pose_seq, j.pose_utime, j.task_id, j.mode = 10, 11, 41, 9, 2, 1
    j.position = [math.sin(k) for k in range(14)]
    j.velocity = [math.cos(k) for k in range(14)]
    j.sigma = [0.01 * (k + 1) for k in range(14)]
    j.limit_flags = [k % 16 - 8 if k % 3 == 0 else 0 for k in range(14)]
    j.valid = True
    b = msgs.task_belief_t()
    b.utime, b.seq, b.num_tasks = 7, 8, 3
    b.task_names = ["handover", "rivet", "sealing \u00e9"]
    b.probability = [0.7, 0.2, 0.05]
    b.normalised = [0.7 / 0.95, 0.2 / 0.95, 0.05 / 0.95]
    b.decision, b.decision_name, b.observed_fraction = 0, "handover", 0.3
    s = msgs.daemon_status_t()
    for k, name in enumerate(s.__slots__):
        v = getattr(s, name)
        setattr(s, name, True if isinstance(v, bool) else "t%d" % k if isinstance(v, str)
                else k + 0.5 if isinstance(v, float) else k)
    s.state = 2
    v = msgs.joint_preview_t()
    v.utime, v.seq, v.target_seq, v.task_id, v.mode, v.period_s, v.points = 12, 13, 11, 2, 2, 0.004, 3
    v.position = [[math.sin(k + 14 * i) for k in range(14)] for i in range(3)]
    v.sigma = [[0.01 * (k + 1) * (i + 1) for k in range(14)] for i in range(3)]
    v.limit_flags = [[(k + i) % 16 - 8 if k % 4 == i else 0 for k in range(14)] for i in range(3)]
    v.commander_id = -(2 ** 40) - 5
    return [p, r, j, b, s, v]


def as_plain(msg):
    return msgs.to_dict(msg)


class RoundTrips(unittest.TestCase):
    def test_every_type_round_trips_exactly(self):
        for m in sample_messages():
            data = m.encode()
            back = msgs.decode(data)                      # type found by fingerprint
            self.assertIs(type(back), type(m))
            self.assertEqual(as_plain(back), as_plain(m), type(m).__name__)
            self.assertEqual(as_plain(msgs.decode(data, type(m))), as_plain(m))
            self.assertEqual(back.encode(), data)

    def test_human_pose_byte_layout_is_lcm_wire_section_4(self):
        p = sample_messages()[0]
        expect = (struct.pack(">Q", msgs.fingerprint(msgs.human_pose_t))
                  + struct.pack(">qqi", p.utime, p.seq, p.source_id)
                  + struct.pack(">3d", *p.position) + struct.pack(">4d", *p.orientation)
                  + struct.pack(">9d", *[v for row in p.position_cov for v in row]))
        self.assertEqual(len(expect), 156)
        self.assertEqual(p.encode(), expect)

    def test_joint_preview_byte_layout(self):
        v = sample_messages()[5]
        expect = (struct.pack(">Q", msgs.fingerprint(msgs.joint_preview_t))
                  + struct.pack(">qqqibdh", v.utime, v.seq, v.target_seq, v.task_id, v.mode, v.period_s, v.points)
                  + b"".join(struct.pack(">14d", *row) for row in v.position)
                  + b"".join(struct.pack(">14d", *row) for row in v.sigma)
                  + b"".join(struct.pack(">14b", *row) for row in v.limit_flags)
                  + struct.pack(">q", v.commander_id))
        self.assertEqual(len(expect), 8 + 39 + 3 * (112 + 112 + 14) + 8)
        self.assertEqual(v.encode(), expect)

    def test_task_belief_strings_carry_length_with_nul(self):
        b = msgs.task_belief_t()
        b.num_tasks, b.task_names, b.probability, b.normalised = 1, ["ab"], [1.0], [1.0]
        b.decision, b.decision_name = -1, "unknown"
        data = b.encode()
        self.assertEqual(data[8 + 20:8 + 20 + 7], struct.pack(">I", 3) + b"ab\0")


class BadPayloads(unittest.TestCase):
    def test_every_truncation_is_undecodable_never_another_exception(self):
        for m in sample_messages():
            data = m.encode()
            for n in range(8, len(data)):
                with self.assertRaises(msgs.DecodeError) as cm:
                    msgs.decode(data[:n])
                self.assertEqual(cm.exception.reason, "undecodable", (type(m).__name__, n))
            with self.assertRaises(msgs.DecodeError) as cm:
                msgs.decode(data + b"\0")
            self.assertIn("trailing", str(cm.exception))

    def test_wrong_or_short_fingerprint(self):
        p = sample_messages()[0].encode()
        for bad in (b"", b"\x01\x02", bytes(8) + p[8:], p[:7] + bytes([p[7] ^ 1]) + p[8:]):
            with self.assertRaises(msgs.DecodeError) as cm:
                msgs.decode(bad)
            self.assertEqual(cm.exception.reason, "fingerprint")
        with self.assertRaises(msgs.DecodeError) as cm:
            msgs.decode(p, msgs.joint_target_t)           # right bytes, wrong expected type
        self.assertEqual(cm.exception.reason, "fingerprint")

    def test_corrupt_lengths_are_undecodable(self):
        b = sample_messages()[3]
        data = bytearray(b.encode())
        for n in (-1, -2 ** 31, 2 ** 31 - 1, 4):
            data[24:28] = struct.pack(">i", n)            # num_tasks
            with self.assertRaises(msgs.DecodeError) as cm:
                msgs.decode(bytes(data))
            self.assertEqual(cm.exception.reason, "undecodable", n)

    def test_decode_error_is_a_client_error_and_still_a_value_error(self):
        self.assertIs(tandem_client.DecodeError, msgs.DecodeError)
        self.assertTrue(issubclass(msgs.DecodeError, tandem_client.TandemClientError))
        self.assertTrue(issubclass(msgs.DecodeError, ValueError))       # as before, for old callers
        for base in (tandem_client.TandemClientError, ValueError):
            with self.assertRaises(base) as cm:
                msgs.decode(b"\x01\x02")
            self.assertIsInstance(cm.exception, msgs.DecodeError)
            self.assertEqual(cm.exception.reason, "fingerprint")


if __name__ == "__main__":
    unittest.main()

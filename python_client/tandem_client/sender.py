"""Stream human poses from a CSV file as ``human_pose_t`` (``python3 -m tandem_client send``).

>>> poses = poses_from_csv("wrist.csv", columns=("x", "y", "z"), time_column="t_s", sigma=0.01)
>>> with Lcm() as lc:
...     send_poses(lc, poses, channel="TANDEM_HUMAN_POSE")            # in real time
...     send_poses(lc, poses, rate=100.0)                             # or at 100 Hz

Each message gets ``utime`` = the sender's clock at publication (µs since the epoch), ``seq``
counting up from ``first_seq``, the given ``source_id``, the orientation (1, 0, 0, 0) unless
quaternion columns are named, and ``position_cov`` = σ² I (or the nine named covariance
columns, which must form a symmetric PSD matrix). This is what tandemd's input checks expect:
finite numbers, a symmetric PSD covariance, strictly increasing ``seq`` and a current ``utime``.
"""

import collections
import math
import time

from . import msgs
from .errors import InputError
from .plots import read_csv_columns

Pose = collections.namedtuple("Pose", "t position orientation cov")
Pose.__doc__ = "One row: t (s from the first row, or None), position (3), orientation (w, x, y, z), cov (3×3)."

AUTO_COLUMNS = (("human_x", "human_y", "human_z"), ("x", "y", "z"), ("x", "y"))


def _psd3(c):
    """True when the 3×3 matrix c is symmetric and positive semi-definite (leading and all
    principal minors ≥ −tol)."""
    scale = max(1e-300, max(abs(v) for row in c for v in row))
    tol = 1e-12 * scale
    if any(abs(c[i][j] - c[j][i]) > tol for i in range(3) for j in range(3)):
        return False
    d = [c[i][i] for i in range(3)]
    m2 = [c[0][0] * c[1][1] - c[0][1] ** 2, c[0][0] * c[2][2] - c[0][2] ** 2, c[1][1] * c[2][2] - c[1][2] ** 2]
    m3 = (c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1]) - c[0][1] * (c[1][0] * c[2][2] - c[1][2] * c[2][0])
          + c[0][2] * (c[1][0] * c[2][1] - c[1][1] * c[2][0]))
    return min(d) >= -tol and min(m2) >= -tol * scale and m3 >= -tol * scale * scale


def poses_from_csv(path, columns=None, time_column=None, sigma=0.01, quaternion_columns=None,
                   cov_columns=None):
    """Read poses from a CSV with a header line (tandem's demonstration format).

    ``columns``: 2 or 3 position column names (a missing z is 0); default: the first of
    ``human_x,human_y,human_z``, ``x,y,z``, ``x,y`` present. ``time_column``: seconds,
    strictly increasing (optional; needed to send in real time). ``sigma``: isotropic standard
    deviation in metres for ``position_cov`` unless ``cov_columns`` names nine columns
    (row-major). Raises :class:`InputError` with the file and line of a bad value."""
    cols = read_csv_columns(path)
    if columns is None:
        columns = next((c for c in AUTO_COLUMNS if all(n in cols for n in c)), None)
        if columns is None:
            raise InputError("%s: no position columns (tried %s); name them with --columns"
                             % (path, "; ".join(",".join(c) for c in AUTO_COLUMNS)))
    columns = list(columns)
    if not 2 <= len(columns) <= 3:
        raise InputError("%s: give 2 or 3 position columns, not %d" % (path, len(columns)))
    for n in columns + ([time_column] if time_column else []) + list(quaternion_columns or []) + list(cov_columns or []):
        if n not in cols:
            raise InputError("%s:1: missing column '%s' (header has: %s)" % (path, n, ",".join(cols)))
    if quaternion_columns is not None and len(quaternion_columns) != 4:
        raise InputError("quaternion columns: give 4 names (w, x, y, z)")
    if cov_columns is not None and len(cov_columns) != 9:
        raise InputError("covariance columns: give 9 names (row-major 3×3)")
    if not (math.isfinite(sigma) and sigma >= 0):
        raise InputError("sigma must be a finite number >= 0, not %r" % sigma)
    n = len(cols[columns[0]])
    if n == 0:
        raise InputError("%s: no data rows" % path)
    out = []
    prev_t = None
    for k in range(n):
        line = k + 2
        pos = [cols[c][k] for c in columns] + [0.0] * (3 - len(columns))
        q = [cols[c][k] for c in quaternion_columns] if quaternion_columns else [1.0, 0.0, 0.0, 0.0]
        if cov_columns:
            flat = [cols[c][k] for c in cov_columns]
            cov = [flat[0:3], flat[3:6], flat[6:9]]
        else:
            cov = [[sigma * sigma if i == j else 0.0 for j in range(3)] for i in range(3)]
        vals = pos + q + [v for r in cov for v in r]
        if not all(math.isfinite(v) for v in vals):
            raise InputError("%s:%d: not a finite number in the pose" % (path, line))
        if cov_columns and not _psd3(cov):
            raise InputError("%s:%d: covariance is not symmetric positive semi-definite" % (path, line))
        t = None
        if time_column:
            t = cols[time_column][k]
            if not math.isfinite(t) or (prev_t is not None and t <= prev_t):
                raise InputError("%s:%d: time %g is not greater than the previous row's" % (path, line, t))
            prev_t = t
        out.append(Pose(t, pos, q, cov))
    if time_column:
        t0 = out[0].t
        out = [p._replace(t=p.t - t0) for p in out]
    return out


def make_pose_msg(pose, seq, source_id=0, utime=None):
    """A ``human_pose_t`` for one :class:`Pose`; ``utime`` defaults to now."""
    m = msgs.human_pose_t()
    m.utime = time.time_ns() // 1000 if utime is None else int(utime)
    m.seq = int(seq)
    m.source_id = int(source_id)
    m.position = list(pose.position)
    m.orientation = list(pose.orientation)
    m.position_cov = [list(r) for r in pose.cov]
    return m


def send_poses(lc, poses, channel="TANDEM_HUMAN_POSE", rate=None, speed=1.0, source_id=0, first_seq=0,
               repeat=1, on_sent=None, sleep=time.sleep, clock=time.monotonic):
    """Publish ``poses`` on ``channel`` through ``lc`` (an :class:`~tandem_client.lcm.Lcm` or
    anything with ``publish(channel, bytes)``).

    Timing: at ``rate`` Hz if given, else at the rows' own times divided by ``speed`` (real
    time for 1). The schedule is absolute (no drift). ``repeat`` plays the sequence that many
    times (seq keeps increasing). Returns the number of messages sent."""
    if rate is None and any(p.t is None for p in poses):
        raise InputError("no time column: give a rate (--rate HZ) or a time column (--time-column)")
    if rate is not None and not (math.isfinite(rate) and rate > 0):
        raise InputError("rate must be > 0 Hz, not %r" % rate)
    if not (math.isfinite(speed) and speed > 0):
        raise InputError("speed must be > 0, not %r" % speed)
    seq = first_seq
    start = clock()
    offset = 0.0
    sent = 0
    for _ in range(max(1, int(repeat))):
        for k, p in enumerate(poses):
            due = start + offset + (k / rate if rate is not None else p.t / speed)
            wait = due - clock()
            if wait > 0:
                sleep(wait)
            m = make_pose_msg(p, seq, source_id)
            lc.publish(channel, m.encode())
            if on_sent is not None:
                on_sent(m)
            seq += 1
            sent += 1
        period = 1.0 / rate if rate is not None else (poses[-1].t / max(1, len(poses) - 1)) / speed
        offset += (len(poses) / rate) if rate is not None else poses[-1].t / speed + period
    return sent

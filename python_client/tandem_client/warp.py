"""A recorded demonstration replayed by a person who changes speed within the motion
(``python3 -m tandem_client warp IN.csv -o OUT.csv``): the time column is remapped, every other
column (the human and the robot's ground truth alike) keeps its values, so the output is the
same motion, hesitating or faster, with its truth warped the same way.

The profile, in the motion's own progress p = (t − t_first) / duration ∈ [0, 1]:

- ``speed``: the speed of the whole motion (1 = as recorded);
- ``hesitate=(AT, SECONDS)``: at progress AT the person stops for SECONDS (the row at AT is
  repeated every row period meanwhile: a still person still sends poses);
- ``speed_after=(AT, FACTOR)``: from progress AT on, FACTOR times the speed.

With both at the same AT the person stops, then goes on faster: the main job's profile
(scripts/run.sh). The warped time of a row at original time t before AT is (t − t₀) / speed;
after it, AT·D / speed + SECONDS + (t − t₀ − AT·D) / (speed · FACTOR), D the duration.

>>> rows = warp_rows([0.0, 1.0, 2.0], [[0, 0], [1, 1], [2, 2]], hesitate=(0.5, 0.5), speed_after=(0.5, 2.0))
"""

import csv

from .errors import InputError


def warp_time(t, t0, duration, speed=1.0, hesitate=None, speed_after=None):
    """Warped time (from 0) of original time ``t`` of a motion starting at ``t0`` lasting ``duration``."""
    u = t - t0
    at_h = hesitate[0] * duration if hesitate else None
    pause = hesitate[1] if hesitate else 0.0
    at_s = speed_after[0] * duration if speed_after else None
    factor = speed_after[1] if speed_after else 1.0
    # piecewise: the speed changes at at_s, the stop happens at at_h (either may be absent)
    if at_s is None or u <= at_s:
        w = u / speed
    else:
        w = at_s / speed + (u - at_s) / (speed * factor)
    if at_h is not None and u > at_h:
        w += pause
    return w


def warp_rows(times, rows, speed=1.0, hesitate=None, speed_after=None):
    """Rows (lists of values, ``times`` their original times, increasing) warped by the profile:
    a list of ``(warped time, row)``, with the row at the hesitation repeated every median row
    period while the person stands still."""
    if len(times) < 2:
        raise InputError("warp: need at least two rows")
    if any(b <= a for a, b in zip(times, times[1:])):
        raise InputError("warp: the time column must increase")
    if not speed > 0:
        raise InputError("warp: speed must be > 0")
    for name, v in (("hesitate", hesitate), ("speed after", speed_after)):
        if v is not None and not (0.0 <= v[0] <= 1.0):
            raise InputError("warp: %s: the progress must be in [0, 1], got %g" % (name, v[0]))
    if hesitate is not None and not hesitate[1] >= 0:
        raise InputError("warp: hesitate: the stop must last >= 0 s")
    if speed_after is not None and not speed_after[1] > 0:
        raise InputError("warp: speed after: the factor must be > 0")
    t0, duration = times[0], times[-1] - times[0]
    periods = sorted(b - a for a, b in zip(times, times[1:]))
    period = periods[len(periods) // 2] / speed
    out = []
    stop_done = hesitate is None or hesitate[1] == 0
    for t, r in zip(times, rows):
        if not stop_done and t - t0 > hesitate[0] * duration:
            # The person stands still at the last row before the stop, for the stop's duration,
            # from the warped time of the stop point on (no pause added at the point itself).
            w_h = warp_time(t0 + hesitate[0] * duration, t0, duration, speed, hesitate, speed_after)
            last = out[-1][1] if out else r
            k = 0 if (not out or out[-1][0] < w_h - 1e-9) else 1
            while k * period <= hesitate[1] + 1e-9:
                out.append((w_h + k * period, list(last)))
                k += 1
            stop_done = True
        out.append((warp_time(t, t0, duration, speed, hesitate, speed_after), list(r)))
    return out


def warp_csv(in_path, out_path, time_column="t_s", speed=1.0, hesitate=None, speed_after=None):
    """Warp a CSV with a header line (see the module doc); returns (input rows, output rows)."""
    try:
        with open(in_path, newline="", encoding="utf-8") as f:
            lines = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    except OSError as e:
        raise InputError("%s: cannot read (%s)" % (in_path, e.strerror)) from None
    if len(lines) < 3:
        raise InputError("%s: need a header line and at least two rows" % in_path)
    header = [h.strip() for h in lines[0]]
    if time_column not in header:
        raise InputError("%s: missing time column '%s'" % (in_path, time_column))
    ti = header.index(time_column)
    times, rows = [], []
    for lineno, row in enumerate(lines[1:], start=2):
        if len(row) != len(header):
            raise InputError("%s:%d: %d fields, header has %d" % (in_path, lineno, len(row), len(header)))
        try:
            times.append(float(row[ti]))
        except ValueError:
            raise InputError("%s:%d: time '%s' is not a number" % (in_path, lineno, row[ti])) from None
        rows.append(row)
    warped = warp_rows(times, rows, speed, hesitate, speed_after)
    with open(out_path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        for t, r in warped:
            r = list(r)
            r[ti] = "%.6f" % t
            w.writerow(r)
    return len(rows), len(warped)

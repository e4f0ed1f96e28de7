"""Analysis of an LCM log of a tandem run (``python3 -m tandem_client analyze LOG``).

>>> report = analyze_log("run.lcmlog")
>>> report["channels"]["TANDEM_JOINT_TARGET"]["rate_hz"]
>>> print(format_report(report))

What is measured (every time in the log's own timestamps unless stated):

- per channel: events, message type (by fingerprint), span, mean rate, inter-arrival gaps
  (median, max, and the gaps longer than ``gap_factor`` × the median);
- pose → target latency: ``joint_target_t.utime − joint_target_t.pose_utime`` (the daemon's
  publication time minus the pose's measurement time: two clocks, one host), and, on the
  logger's single clock, the log time of a target minus the log time of the pose it names
  (matched by ``pose_seq``); both over the first target that answers each pose;
- rejected inputs and limit counters: the last ``daemon_status_t`` (cumulative counters),
  and the limit flags of the joint targets (per joint and kind);
- task decisions: every change of ``task_belief_t.decision`` with its time and probability;
- joint previews (``joint_preview_t``, tandemd ``--preview-points K``), when the log has them:
  count, rate, points per message and period, modes, points with limit flags (per kind),
  non-finite values and negative sigmas (both must be 0), the growth of sigma along a preview
  (last point / first point, the largest over the driven joints; median and max over the
  previews), their publishers (``commander_id`` per channel), and how well they predicted what
  the daemon then published: point j of a preview continuing target ``target_seq`` is compared
  with the published target of seq ``target_seq + j + 1`` of the same commander (one target
  per loop period), at the horizons :data:`PREVIEW_HORIZONS_S` that fit in K·period (and at
  K·period itself); RMSE, largest error and the fraction inside ±2σ over the driven joints
  (sigma > 0 at that point). A target whose ``utime`` is a loop period or more away from
  ``origin.utime + (j + 1)·period_s`` belongs to another slot (a slot without a target came
  between) and is left out, counted as ``off_slot``; targets not in the log (its end, a
  withheld target) are counted as ``missing``;
- log problems: the reader's counters, and payloads that did not decode;
- with ``truth`` (a CSV of the replayed motion's robot joints, e.g. the held-out demonstration,
  warped like the human by :mod:`tandem_client.warp`): the published targets against it, per
  joint and overall RMSE over the targets of mode tracking inside the truth's time span. The
  truth's first row is taken at the first human pose's ``utime`` (the replay sends that row
  first) and interpolated linearly at each target's ``utime``.
"""

import bisect
import json
import math

from . import msgs
from .eventlog import EventLogReader

LIMIT_BITS = ((0, "position"), (1, "velocity"), (2, "acceleration"), (3, "workspace"))
MODES = {0: "waiting", 1: "tracking", 2: "predict-only", 3: "hold"}
REJECTED = ("rejected_undecodable", "rejected_fingerprint", "rejected_nonfinite", "rejected_covariance",
            "rejected_stale", "rejected_future", "rejected_out_of_order", "rejected_quaternion",
            "poses_dropped")
LIMITS = ("limit_position", "limit_velocity", "limit_acceleration", "limit_workspace", "limit_nonfinite",
          "filter_failures")
JOINTS = ["yumi_joint_%s_%s" % (a, side) for side in ("r", "l") for a in (1, 2, 7, 3, 4, 5, 6)]
PREVIEW_HORIZONS_S = (0.1, 0.25, 0.5, 1.0)


def percentile(sorted_vals, q):
    """Linear-interpolation percentile (q in 0..100) of an already sorted list; NaN if empty."""
    if not sorted_vals:
        return float("nan")
    k = (len(sorted_vals) - 1) * q / 100.0
    lo = int(math.floor(k))
    hi = min(lo + 1, len(sorted_vals) - 1)
    return sorted_vals[lo] + (sorted_vals[hi] - sorted_vals[lo]) * (k - lo)


def summary(values):
    """n, mean, p50, p90, p99, min, max of a list of numbers (None entries when empty)."""
    v = sorted(values)
    if not v:
        return {"n": 0, "mean": None, "p50": None, "p90": None, "p99": None, "min": None, "max": None}
    return {"n": len(v), "mean": sum(v) / len(v), "p50": percentile(v, 50), "p90": percentile(v, 90),
            "p99": percentile(v, 99), "min": v[0], "max": v[-1]}


def load_log(path):
    """Read and decode a log: returns ``(decoded, reader_stats, undecodable, events)`` where
    ``decoded`` is a list of ``(timestamp_us, channel, msg)`` for every event of a known type,
    ``undecodable`` counts, per channel, the events that did not decode (``fingerprint``:
    unknown type, ``undecodable``: bad payload), and ``events`` lists ``(timestamp_us,
    channel)`` of every event read. Never raises on corrupt content."""
    reader = EventLogReader(path)
    decoded, bad = [], {}
    raw = []
    for ev in reader:
        raw.append((ev.timestamp, ev.channel))
        try:
            decoded.append((ev.timestamp, ev.channel, msgs.decode(ev.data)))
        except msgs.DecodeError as e:
            slot = bad.setdefault(ev.channel, {"fingerprint": 0, "undecodable": 0})
            slot[e.reason] += 1
    return decoded, reader.stats, bad, raw


def _channel_stats(times, gap_factor):
    times = sorted(times)
    out = {"events": len(times), "first_us": times[0], "last_us": times[-1],
           "span_s": (times[-1] - times[0]) / 1e6}
    out["rate_hz"] = (len(times) - 1) / out["span_s"] if out["span_s"] > 0 else None
    gaps = [(b - a) / 1e3 for a, b in zip(times, times[1:])]
    if gaps:
        g = sorted(gaps)
        med = percentile(g, 50)
        big = [(times[i] - times[0], gaps[i]) for i in range(len(gaps))
               if med > 0 and gaps[i] > gap_factor * med]
        out["gap_ms"] = {"p50": med, "p99": percentile(g, 99), "max": g[-1]}
        out["long_gaps"] = {"threshold_ms": gap_factor * med, "count": len(big),
                            "largest": [{"at_s": t / 1e6, "ms": ms} for t, ms in sorted(big, key=lambda x: -x[1])[:5]]}
    return out


def read_truth(path, time_column="t_s"):
    """A ground-truth CSV as ``(times [s], {joint name: values})`` for the YuMi joints it has."""
    from .errors import InputError
    from .plots import read_csv_columns
    cols = read_csv_columns(path)
    if time_column not in cols:
        raise InputError("%s: missing time column '%s'" % (path, time_column))
    t = cols[time_column]
    if len(t) < 2 or any(b < a for a, b in zip(t, t[1:])):
        raise InputError("%s: time column '%s' must not decrease" % (path, time_column))
    joints = {j: cols[j] for j in JOINTS if j in cols}
    if not joints:
        raise InputError("%s: no YuMi joint columns (%s, ...)" % (path, JOINTS[0]))
    return t, joints


def interpolate(ts, ys, t):
    """Linear interpolation of (ts, ys) at t (ts non-decreasing); None outside [ts[0], ts[-1]]."""
    if t < ts[0] or t > ts[-1]:
        return None
    lo = min(bisect.bisect_right(ts, t), len(ts) - 1) - 1
    hi = lo + 1
    if ts[hi] == ts[lo]:
        return ys[lo]
    a = (t - ts[lo]) / (ts[hi] - ts[lo])
    return ys[lo] + a * (ys[hi] - ys[lo])


def truth_series(targets, poses, truth):
    """Per joint of the truth: its value at each target (None outside the truth's span), aligned
    as the module doc says."""
    if not poses:
        return {}
    u0 = min(m.utime for _, m in poses)
    tt, joints = truth
    return {j: [interpolate(tt, ys, tt[0] + (m.utime - u0) / 1e6) for _, m in targets] for j, ys in joints.items()}


def _truth_report(targets, poses, truth):
    series = truth_series(targets, poses, truth)
    per, sq, n = {}, 0.0, 0
    for j, pts in series.items():
        k = JOINTS.index(j)
        e = [m.position[k] - v for (_, m), v in zip(targets, pts) if v is not None and m.mode == 1]
        if e:
            per[j] = math.sqrt(sum(x * x for x in e) / len(e))
            sq += sum(x * x for x in e)
            n += len(e)
    return {"joints": len(series), "targets_compared": n // max(1, len(per)),
            "rmse_rad": math.sqrt(sq / n) if n else None, "rmse_per_joint_rad": per}


def target_index(targets):
    """``{(commander_id, seq): (log time, joint_target_t)}`` of a list of ``(log time,
    joint_target_t)``; the first target of each key in log order."""
    out = {}
    for t, m in targets:
        out.setdefault((m.commander_id, m.seq), (t, m))
    return out


def preview_well_formed(m):
    """True when a joint_preview_t has K >= 1 points of 14 values in each of its arrays and a
    finite, positive period (what the analysis and the plot need to use it)."""
    return (m.points >= 1 and math.isfinite(m.period_s) and m.period_s > 0
            and all(len(a) == m.points and all(len(row) == 14 for row in a)
                    for a in (m.position, m.sigma, m.limit_flags)))


def preview_point(m, horizon_s):
    """The index j of the point of preview ``m`` nearest ``horizon_s`` ahead of the target it
    continues (point j is (j + 1)·period_s ahead); None if the preview is shorter."""
    j = max(1, int(math.floor(horizon_s / m.period_s + 0.5 + 1e-9))) - 1
    return j if j < m.points else None


def _preview_report(previews, targets, t0, horizons=PREVIEW_HORIZONS_S):
    by_key = target_index(targets)
    times = sorted(t for t, _, _ in previews)
    span = (times[-1] - times[0]) / 1e6
    commanders = {}
    for t, c, m in previews:
        ids = commanders.setdefault(c, {})
        first, _, n = ids.get(m.commander_id, (t, t, 0))
        ids[m.commander_id] = (first, t, n + 1)
    good = [m for _, _, m in previews if preview_well_formed(m)]
    modes, kinds = {}, {kind: 0 for _, kind in LIMIT_BITS}
    flagged = nonfinite = negative = 0
    driven_any, growth = set(), []
    for _, _, m in previews:
        name = MODES.get(m.mode, "mode %d" % m.mode)
        modes[name] = modes.get(name, 0) + 1
        nonfinite += 0 if math.isfinite(m.period_s) else 1
        for a in (m.position, m.sigma):
            for row in a:
                if not all(map(math.isfinite, row)):
                    nonfinite += sum(1 for v in row if not math.isfinite(v))
        negative += sum(1 for row in m.sigma for v in row if v < 0)
        for row in m.limit_flags:
            bits = 0
            for f in row:
                bits |= f
            if bits:
                flagged += 1
                for bit, kind in LIMIT_BITS:
                    if bits & (1 << bit):
                        kinds[kind] += 1
    for m in good:
        first, last = m.sigma[0], m.sigma[-1]
        driven = [k for k in range(14) if first[k] > 0 and math.isfinite(first[k])]
        driven_any.update(driven)
        ratios = [last[k] / first[k] for k in driven if math.isfinite(last[k])]
        if ratios:
            growth.append(max(ratios))
    rep = {"count": len(previews), "channels": sorted(commanders),
           "rate_hz": (len(times) - 1) / span if span > 0 else None,
           "malformed": len(previews) - len(good),
           "points": {"min": min((m.points for m in good), default=None),
                      "max": max((m.points for m in good), default=None)},
           "period_s": {"min": min((m.period_s for m in good), default=None),
                        "max": max((m.period_s for m in good), default=None)},
           "ahead_s": max((m.points * m.period_s for m in good), default=None),
           "modes": modes, "nonfinite_values": nonfinite, "negative_sigma": negative,
           "driven_joints": [JOINTS[k] for k in sorted(driven_any)],
           "points_with_limit_flags": flagged, "limit_flags": {k: v for k, v in kinds.items() if v},
           "sigma_growth": {"n": len(growth), "p50": percentile(sorted(growth), 50) if growth else None,
                            "max": max(growth) if growth else None},
           "commanders": {c: [{"commander_id": i, "previews": n, "first_s": (a - t0) / 1e6, "last_s": (b - t0) / 1e6}
                              for i, (a, b, n) in sorted(ids.items(), key=lambda kv: kv[1][0])]
                          for c, ids in sorted(commanders.items())},
           "accuracy": []}
    if not good:
        return rep
    # the horizons that fit in the longest preview, and the longest preview's own end
    longest = max(good, key=lambda m: m.points * m.period_s)
    hs = [h for h in horizons if preview_point(longest, h) is not None]
    if not hs or preview_point(longest, hs[-1]) != longest.points - 1:
        hs.append(longest.points * longest.period_s)
    for h in hs:
        sq, pairs, inside, worst, compared, missing, off_slot, ahead = 0.0, 0, 0, 0.0, 0, 0, 0, []
        per = {}
        for m in good:
            j = preview_point(m, h)
            if j is None:
                continue
            origin = by_key.get((m.commander_id, m.target_seq))
            actual = by_key.get((m.commander_id, m.target_seq + j + 1))
            if origin is None or actual is None:
                missing += 1
                continue
            expected = origin[1].utime + (j + 1) * m.period_s * 1e6
            if abs(actual[1].utime - expected) >= m.period_s * 1e6:
                off_slot += 1
                continue
            compared += 1
            ahead.append((j + 1) * m.period_s)
            for k in range(14):
                s = m.sigma[j][k]
                e = m.position[j][k] - actual[1].position[k]
                if not (s > 0 and math.isfinite(s) and math.isfinite(e)):
                    continue
                sq += e * e
                pairs += 1
                inside += abs(e) <= 2 * s
                worst = max(worst, abs(e))
                acc = per.setdefault(JOINTS[k], [0.0, 0])
                acc[0] += e * e
                acc[1] += 1
        rep["accuracy"].append({
            "horizon_s": h, "ahead_s": sum(ahead) / len(ahead) if ahead else None,
            "previews": compared, "missing": missing, "off_slot": off_slot, "pairs": pairs,
            "rmse_rad": math.sqrt(sq / pairs) if pairs else None, "max_abs_rad": worst if pairs else None,
            "within_2sigma": inside / pairs if pairs else None,
            "rmse_per_joint_rad": {j: math.sqrt(a / n) for j, (a, n) in per.items()}})
    return rep


def analyze_log(path, gap_factor=3.0, truth=None):
    """Analyse an LCM log of a tandem run; returns a JSON-ready dict (see the module doc).
    ``truth``: None, or :func:`read_truth`'s result.

    ``report["empty"]`` is true when the log holds no readable event."""
    decoded, rstats, bad, raw = load_log(path)
    rep = {"log": str(path), "empty": not raw, "events": len(raw),
           "log_problems": {k: v for k, v in rstats.items() if k != "events" and v},
           "undecodable": bad, "channels": {}}
    if not raw:
        return rep
    t0 = min(t for t, _ in raw)
    rep["start_us"] = t0
    rep["span_s"] = (max(t for t, _ in raw) - t0) / 1e6
    by_chan = {}
    for t, c in raw:
        by_chan.setdefault(c, []).append(t)
    types = {}
    for _, c, m in decoded:
        types.setdefault(c, type(m).__name__)
    for c in sorted(by_chan):
        rep["channels"][c] = dict(_channel_stats(by_chan[c], gap_factor), type=types.get(c))

    targets = [(t, m) for t, _, m in decoded if isinstance(m, msgs.joint_target_t)]
    # commanders: the distinct commander_id of the joint targets on each channel (one tandemd
    # per channel; 0 is a publisher that is not a tandemd, or one from before the field)
    commanders = {}
    for t, c, m in decoded:
        if isinstance(m, msgs.joint_target_t):
            ids = commanders.setdefault(c, {})
            first, last, n = ids.get(m.commander_id, (t, t, 0))
            ids[m.commander_id] = (first, t, n + 1)
    rep["commanders"] = {c: [{"commander_id": i, "targets": n, "first_s": (a - t0) / 1e6, "last_s": (b - t0) / 1e6}
                             for i, (a, b, n) in sorted(ids.items(), key=lambda kv: kv[1][0])]
                         for c, ids in sorted(commanders.items())}
    poses = [(t, m) for t, _, m in decoded if isinstance(m, msgs.human_pose_t)]
    beliefs = [(t, m) for t, _, m in decoded if isinstance(m, msgs.task_belief_t)]
    status = [(t, m) for t, _, m in decoded if isinstance(m, msgs.daemon_status_t)]

    # latency: the first target that answers each pose (later targets repeat its pose_seq while
    # the daemon extrapolates, predicts or holds, and say nothing about latency)
    answering, seen = [], set()
    for t, m in targets:
        if m.pose_seq >= 0 and m.pose_seq not in seen:
            seen.add(m.pose_seq)
            answering.append((t, m))
    lat_msg = [(m.utime - m.pose_utime) / 1e3 for _, m in answering if m.pose_utime > 0]
    pose_log_time = {}
    for t, m in poses:
        pose_log_time.setdefault(m.seq, t)
    lat_log = [(t - pose_log_time[m.pose_seq]) / 1e3 for t, m in answering if m.pose_seq in pose_log_time]
    rep["latency_ms"] = {"message_utimes": summary(lat_msg), "log_times": summary(lat_log)}

    # joint targets: modes and limit flags
    if targets:
        modes = {}
        flags = {}
        flagged = 0
        for _, m in targets:
            modes[MODES.get(m.mode, "mode %d" % m.mode)] = modes.get(MODES.get(m.mode, "mode %d" % m.mode), 0) + 1
            any_flag = False
            for j, f in enumerate(m.limit_flags):
                for bit, kind in LIMIT_BITS:
                    if f & (1 << bit):
                        any_flag = True
                        key = "%s:%s" % (JOINTS[j], kind)
                        flags[key] = flags.get(key, 0) + 1
            flagged += any_flag
        rep["targets"] = {"count": len(targets), "modes": modes, "with_limit_flags": flagged,
                          "limit_flags": dict(sorted(flags.items())),
                          "invalid_on_wire": sum(1 for _, m in targets if not m.valid)}
        if truth is not None:
            rep["truth"] = _truth_report(targets, poses, truth)

    # joint previews (tandemd --preview-points K): only when the log has them
    previews = [(t, c, m) for t, c, m in decoded if isinstance(m, msgs.joint_preview_t)]
    if previews:
        rep["previews"] = _preview_report(previews, targets, t0)

    # daemon status: last counters, states seen
    if status:
        last = status[-1][1]
        first = status[0][1]
        states = []
        for t, m in status:
            if not states or states[-1]["state"] != m.state_name:
                states.append({"at_s": (t - t0) / 1e6, "state": m.state_name, "message": m.message})
        rep["daemon"] = {
            "status_messages": len(status),
            "rejected": {k.replace("rejected_", ""): getattr(last, k) for k in REJECTED},
            "rejected_total": sum(getattr(last, k) for k in REJECTED),
            "rejected_in_log": sum(getattr(last, k) - getattr(first, k) for k in REJECTED),
            "poses_received": last.poses_received, "poses_accepted": last.poses_accepted,
            "poses_gated": last.poses_gated, "reacquisitions": last.reacquisitions,
            "poses_slipped": last.poses_slipped,
            "commander_id": last.commander_id, "foreign_targets": last.foreign_targets,
            "targets_withheld": last.targets_withheld,
            "limits": {k: getattr(last, k) for k in LIMITS},
            "cycles": last.cycles, "overruns": last.overruns,
            "targets_published": last.targets_published, "targets_held": last.targets_held,
            "realtime_scheduling": bool(last.realtime_scheduling), "memory_locked": bool(last.memory_locked),
            "step_us": {"p50": last.step_us_p50, "p99": last.step_us_p99, "max": last.step_us_max},
            "period_us": {"p50": last.period_us_p50, "p99": last.period_us_p99, "max": last.period_us_max},
            "states": states,
        }

    # task decisions
    if beliefs:
        changes = []
        prev = None
        for t, m in beliefs:
            if m.decision != prev:
                p = m.probability[m.decision] if 0 <= m.decision < len(m.probability) else None
                changes.append({"at_s": (t - t0) / 1e6, "decision": m.decision, "name": m.decision_name,
                                "probability": p, "observed_fraction": m.observed_fraction})
                prev = m.decision
        last = beliefs[-1][1]
        rep["tasks"] = {"beliefs": len(beliefs), "task_names": list(last.task_names),
                        "final_decision": last.decision_name, "final_normalised": list(last.normalised),
                        "decision_changes": changes}
    return rep


def _f(v, fmt="%.3g"):
    return "-" if v is None else fmt % v


def format_report(rep):
    """The report of :func:`analyze_log` as human-readable text."""
    lines = []
    if rep["empty"]:
        lines.append("%s: empty log: no events%s" % (
            rep["log"], " (problems: %s)" % _kv(rep["log_problems"]) if rep["log_problems"] else ""))
        return "\n".join(lines)
    lines.append("%s: %d events over %.3f s" % (rep["log"], rep["events"], rep["span_s"]))
    if rep["log_problems"]:
        lines.append("log problems (skipped): %s" % _kv(rep["log_problems"]))
    lines.append("")
    lines.append("%-24s %-20s %8s %9s %10s %10s %6s" % ("channel", "type", "events", "rate Hz",
                                                       "gap p50 ms", "gap max ms", "long"))
    for c, s in rep["channels"].items():
        g = s.get("gap_ms", {})
        lines.append("%-24s %-20s %8d %9s %10s %10s %6s" % (
            c, s["type"] or "(unknown)", s["events"], _f(s["rate_hz"], "%.2f"), _f(g.get("p50"), "%.3f"),
            _f(g.get("max"), "%.3f"), s.get("long_gaps", {}).get("count", "-")))
    for c, b in rep["undecodable"].items():
        lines.append("undecodable on %s: %d wrong fingerprint, %d malformed" % (c, b["fingerprint"], b["undecodable"]))
    lat = rep["latency_ms"]
    lines.append("")
    for key, what in (("message_utimes", "pose->target latency (target utime - pose utime)"),
                      ("log_times", "pose->target latency (log times, matched by pose_seq)")):
        s = lat[key]
        if s["n"]:
            lines.append("%s: n=%d mean %.3f ms, p50 %.3f, p90 %.3f, p99 %.3f, max %.3f"
                         % (what, s["n"], s["mean"], s["p50"], s["p90"], s["p99"], s["max"]))
        else:
            lines.append("%s: no pairs" % what)
    for c, ids in rep.get("commanders", {}).items():
        if len(ids) > 1:
            lines.append("WARNING: %d commanders published joint targets on %s: %s" % (
                len(ids), c, "; ".join("id %d: %d targets, %.2f-%.2f s" % (
                    x["commander_id"], x["targets"], x["first_s"], x["last_s"]) for x in ids)))
    t = rep.get("targets")
    if t:
        lines.append("joint targets: %d (%s); %d with limit flags%s" % (
            t["count"], _kv(t["modes"]), t["with_limit_flags"],
            (": " + _kv(t["limit_flags"])) if t["limit_flags"] else ""))
    tr = rep.get("truth")
    if tr:
        lines.append("targets against the truth: RMSE %s rad over %d joints, %d tracking targets each (%s)" % (
            _f(tr["rmse_rad"], "%.4f"), len(tr["rmse_per_joint_rad"]), tr["targets_compared"],
            ", ".join("%s %.4f" % kv for kv in tr["rmse_per_joint_rad"].items())))
    pv = rep.get("previews")
    if pv:
        lines.extend(_format_previews(pv))
    d = rep.get("daemon")
    if d:
        lines.append("daemon: %d status messages; poses received %d, accepted %d; rejected %d (%s)"
                     % (d["status_messages"], d["poses_received"], d["poses_accepted"], d["rejected_total"],
                        _kv(d["rejected"])))
        lines.append("daemon innovation gate: %d poses gated as glitches, %d re-acquisitions, "
                     "%d poses taken as phase slips" % (d["poses_gated"], d["reacquisitions"], d["poses_slipped"]))
        if d["foreign_targets"]:
            lines.append("daemon %d saw %d joint targets of another commander on its channel; withheld %d of its own"
                         % (d["commander_id"], d["foreign_targets"], d["targets_withheld"]))
        lines.append("daemon limits: %s; cycles %d, overruns %d, held %d" % (
            _kv(d["limits"]), d["cycles"], d["overruns"], d["targets_held"]))
        lines.append("daemon states: " + " -> ".join("%s@%.2fs" % (s["state"], s["at_s"]) for s in d["states"]))
    k = rep.get("tasks")
    if k:
        lines.append("tasks: %s; final decision %s; normalised %s" % (
            ", ".join(k["task_names"]), k["final_decision"],
            " ".join("%.3f" % p for p in k["final_normalised"])))
        for ch in k["decision_changes"]:
            lines.append("  at %.3f s: decision %s (%s), p=%s, observed %.2f" % (
                ch["at_s"], ch["decision"], ch["name"], _f(ch["probability"]), ch["observed_fraction"]))
    return "\n".join(lines)


def _range(r, fmt, scale=1.0):
    if r["min"] is None:
        return "-"
    if r["min"] == r["max"]:
        return fmt % (r["min"] * scale)
    return (fmt + "..." + fmt) % (r["min"] * scale, r["max"] * scale)


def _format_previews(pv):
    lines = ["joint previews: %d on %s, %s Hz; K = %s points every %s ms (%s s ahead); %s; %d driven joints; "
             "non-finite values %d, negative sigmas %d%s" % (
                 pv["count"], ", ".join(pv["channels"]), _f(pv["rate_hz"], "%.2f"), _range(pv["points"], "%d"),
                 _range(pv["period_s"], "%.3f", 1e3), _f(pv["ahead_s"], "%.3f"), _kv(pv["modes"]),
                 len(pv["driven_joints"]), pv["nonfinite_values"], pv["negative_sigma"],
                 "; %d malformed" % pv["malformed"] if pv["malformed"] else "")]
    lines.append("preview limit flags: %d points%s" % (
        pv["points_with_limit_flags"], " (%s)" % _kv(pv["limit_flags"]) if pv["limit_flags"] else ""))
    g = pv["sigma_growth"]
    if g["n"]:
        lines.append("preview sigma growth (last / first point, largest over the driven joints): median %.3g, "
                     "max %.3g over %d previews" % (g["p50"], g["max"], g["n"]))
    if pv["accuracy"]:
        lines.append("previews against the published targets (point j = target seq target_seq + j + 1, "
                     "same commander):")
    for a in pv["accuracy"]:
        if a["pairs"]:
            lines.append("  %.3f s ahead: RMSE %.4f rad, max %.4f, %.1f%% within ±2σ (%d previews, %d joint values; "
                         "%d missing, %d off their slot)" % (
                             a["ahead_s"], a["rmse_rad"], a["max_abs_rad"], 100 * a["within_2sigma"], a["previews"],
                             a["pairs"], a["missing"], a["off_slot"]))
        else:
            lines.append("  %.3f s ahead: nothing to compare (%d previews compared, %d missing, %d off their slot)"
                         % (a["horizon_s"], a["previews"], a["missing"], a["off_slot"]))
    for c, ids in pv["commanders"].items():
        if len(ids) > 1:
            lines.append("WARNING: %d commanders published joint previews on %s: %s" % (
                len(ids), c, "; ".join("id %d: %d previews, %.2f-%.2f s" % (
                    x["commander_id"], x["previews"], x["first_s"], x["last_s"]) for x in ids)))
    return lines


def _kv(d):
    return ", ".join("%s %s" % (k, v) for k, v in d.items()) if d else "none"


def report_json(rep):
    """The report as JSON text (NaN is written as null)."""
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list):
            return [clean(x) for x in v]
        return v
    return json.dumps(clean(rep), indent=2, sort_keys=False)

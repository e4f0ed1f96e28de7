"""SVG plots of an LCM log of a tandem run (``python3 -m tandem_client plot LOG -o DIR``).

>>> written = plot_log("run.lcmlog", "plots/")
>>> written          # {"joint_targets.svg": {...counts...}, ...}

Files (each only when the log holds the messages it needs):

- ``joint_targets.svg``: per joint, the target position over time with its ±2σ band
  (``joint_target_t.sigma``), like Fig. 5 of the paper: 14 panels, one line and one band each;
  with ``truth`` (:func:`tandem_client.analysis.read_truth`), the replayed motion's robot
  joints as a dashed line on their panels (aligned as ``analyze --truth`` aligns them);
- ``human_trajectory.svg``: the received human position x, y, z over time with ±2σ bands from
  the diagonal of ``position_cov``, and the path seen from above (x–y);
- ``task_probabilities.svg``: each task's one-vs-rest probability over time, and the final
  normalised distribution as a bar chart (like the paper's Fig. 9);
- ``latency.svg``: a histogram of the pose → target latency (target utime − pose utime);
- ``joint_preview.svg`` (only when the log has ``joint_preview_t``, tandemd
  ``--preview-points K``): per driven joint (sigma > 0 in a preview), the published targets of
  the previews' commanders over time, and about :data:`PREVIEWS_SHOWN` previews spread over the
  run (every Nth), each a thin line from the target it continues (its origin) through its K
  points, one loop period apart, with its ±2σ band.

Time is in seconds since the first event of the log (log timestamps).
"""

import math
import os

from . import msgs
from .analysis import JOINTS, load_log, preview_well_formed, target_index, truth_series
from .svg import Figure

PREVIEWS_SHOWN = 8


def _joint_targets(targets, t0, path, truth=None):
    ts = [(t - t0) / 1e6 for t, _ in targets]
    ref = truth or {}
    labelled = False
    fig = Figure(1400, 1100, title="joint targets with ±2σ (%d targets)" % len(targets))
    order = [JOINTS[(i % 2) * 7 + i // 2] for i in range(14)]
    axes = fig.grid(7, 2, titles=["%s (%s arm)" % (j, "right" if j.endswith("_r") else "left") for j in order],
                    xlabels=["time [s]"] * 14, ylabels=["rad"] * 14)
    for i, ax in enumerate(axes):
        j = (i % 2) * 7 + i // 2          # right arm in the left column, left arm in the right
        pos = [m.position[j] for _, m in targets]
        sig = [m.sigma[j] for _, m in targets]
        ax.band(ts, [p - 2 * s for p, s in zip(pos, sig)], [p + 2 * s for p, s in zip(pos, sig)],
                color="#1f77b4", label="±2σ" if i == 0 else None)
        ax.line(ts, pos, color="#d62728", width=1.5, label="target" if i == 0 else None)
        if JOINTS[j] in ref:
            pts = [(t, v) for t, v in zip(ts, ref[JOINTS[j]]) if v is not None]
            ax.line([t for t, _ in pts], [v for _, v in pts], color="#000000", width=1.0, dash="5,3",
                    label=None if labelled else "ground truth")
            labelled = True
    fig.save(path)
    return {"panels": 14, "series": 14 + len(ref), "bands": 14, "points": len(targets)}


def _human(poses, t0, path):
    ts = [(t - t0) / 1e6 for t, _ in poses]
    fig = Figure(1200, 700, title="human position (%d poses)" % len(poses))
    axes = fig.grid(2, 2, titles=["x", "y", "z", "path seen from above"],
                    xlabels=["time [s]"] * 3 + ["x [m]"], ylabels=["x [m]", "y [m]", "z [m]", "y [m]"],
                    equal=[False, False, False, True])
    for d in range(3):
        p = [m.position[d] for _, m in poses]
        s = [math.sqrt(m.position_cov[d][d]) if m.position_cov[d][d] >= 0 else float("nan") for _, m in poses]
        axes[d].band(ts, [a - 2 * b for a, b in zip(p, s)], [a + 2 * b for a, b in zip(p, s)], color="#2ca02c",
                     label="±2σ (own covariance)" if d == 0 else None)
        axes[d].line(ts, p, color="#2ca02c", width=1.5, label="position" if d == 0 else None)
    axes[3].line([m.position[0] for _, m in poses], [m.position[1] for _, m in poses], color="#2ca02c")
    fig.save(path)
    return {"panels": 4, "series": 4, "bands": 3, "points": len(poses)}


def _tasks(beliefs, t0, path):
    ts = [(t - t0) / 1e6 for t, _ in beliefs]
    last = beliefs[-1][1]
    names = list(last.task_names)
    fig = Figure(1200, 420, title="task recognition")
    a, b = fig.grid(1, 2, titles=["one-vs-rest probability over time", "final normalised distribution"],
                    xlabels=["time [s]", "task"], ylabels=["probability", "probability"])
    series = 0
    for k, name in enumerate(names):
        ys = [m.probability[k] if k < len(m.probability) else float("nan") for _, m in beliefs]
        a.line(ts, ys, label=name)
        series += 1
    b.bars(names, list(last.normalised))
    fig.save(path)
    return {"panels": 2, "series": series, "bars": len(names), "points": len(beliefs)}


def _latency(lat_ms, path):
    fig = Figure(700, 420)
    (ax,) = fig.grid(1, 1, titles=["pose → target latency (n = %d)" % len(lat_ms)], xlabels=["ms"],
                     ylabels=["targets"])
    bins = max(5, min(50, int(math.sqrt(len(lat_ms)))))
    ax.histogram(lat_ms, bins=bins)
    fig.save(path)
    return {"panels": 1, "bars": bins, "points": len(lat_ms)}


def _previews(previews, targets, t0, path, shown=PREVIEWS_SHOWN):
    by_key = target_index(targets)
    ids = {m.commander_id for _, m in previews}
    own = [(t, m) for t, m in targets if m.commander_id in ids] or targets
    good = [(t, m) for t, m in previews if preview_well_formed(m)]
    driven = sorted({k for _, m in good for k in range(14) if m.sigma[0][k] > 0}) or list(range(14))
    step = max(1, int(math.ceil(len(good) / float(shown))))
    chosen = good[::step]
    cols = 1 if len(driven) <= 3 else 2
    rows = int(math.ceil(len(driven) / float(cols)))
    fig = Figure(1400 if cols == 2 else 900, 28 + 152 * rows,
                 title="joint previews with ±2σ (%d of %d previews drawn, every %d; %d targets)"
                       % (len(chosen), len(previews), step, len(own)))
    axes = fig.grid(rows, cols, titles=["%s (%s arm)" % (JOINTS[k], "right" if JOINTS[k].endswith("_r") else "left")
                                        for k in driven] + [""] * (rows * cols - len(driven)),
                    xlabels=["time [s]"] * (rows * cols), ylabels=["rad"] * (rows * cols))
    del fig.axes[len(driven):]                                  # no empty panel after the last joint
    ts = [(t - t0) / 1e6 for t, _ in own]
    lines = []
    for t, m in chosen:
        origin = by_key.get((m.commander_id, m.target_seq))
        start = (origin[0] - t0) / 1e6 if origin else (t - t0) / 1e6
        times = [start + (j + 1) * m.period_s for j in range(m.points)]
        lines.append((origin, start, times, m))
    for i, (ax, k) in enumerate(zip(axes, driven)):
        first = i == 0
        for n, (origin, start, times, m) in enumerate(lines):
            pos = [row[k] for row in m.position]
            sig = [row[k] for row in m.sigma]
            ax.band(times, [p - 2 * s for p, s in zip(pos, sig)], [p + 2 * s for p, s in zip(pos, sig)],
                    color="#1f77b4", opacity=0.15, label="preview ±2σ" if first and n == 0 else None)
        ax.line(ts, [m.position[k] for _, m in own], color="#d62728", width=1.2,
                label="published target" if first else None)
        for n, (origin, start, times, m) in enumerate(lines):
            xs, ys = times, [row[k] for row in m.position]
            if origin:
                xs, ys = [start] + xs, [origin[1].position[k]] + ys
            ax.line(xs, ys, color="#1f77b4", width=0.8, label="preview" if first and n == 0 else None)
    fig.save(path)
    return {"panels": len(driven), "series": len(driven) * ((1 if own else 0) + len(chosen)),
            "bands": len(driven) * len(chosen), "previews": len(chosen), "points": len(own)}


def plot_log(log_path, out_dir, truth=None):
    """Draw the SVG files described in the module doc into ``out_dir`` (created if needed);
    ``truth``: None, or :func:`tandem_client.analysis.read_truth`'s result.

    Returns ``{file name: counts}`` for the files written (counts: panels, series, bands,
    bars, points drawn) and ``{"skipped": {file name: reason}}`` for the others."""
    decoded, _, _, raw = load_log(log_path)
    os.makedirs(out_dir, exist_ok=True)
    out, skipped = {}, {}
    if not raw:
        return {"skipped": {"*": "empty log"}}
    t0 = min(t for t, _ in raw)
    targets = [(t, m) for t, _, m in decoded if isinstance(m, msgs.joint_target_t)]
    poses = [(t, m) for t, _, m in decoded if isinstance(m, msgs.human_pose_t)]
    beliefs = [(t, m) for t, _, m in decoded if isinstance(m, msgs.task_belief_t) and m.num_tasks > 0]
    previews = [(t, m) for t, _, m in decoded if isinstance(m, msgs.joint_preview_t)]
    lat = [(m.utime - m.pose_utime) / 1e3 for _, m in targets if m.pose_seq >= 0 and m.pose_utime > 0]
    ref = truth_series(targets, poses, truth) if truth is not None else None
    jobs = (("joint_targets.svg", targets, lambda p: _joint_targets(targets, t0, p, ref)),
            ("human_trajectory.svg", poses, lambda p: _human(poses, t0, p)),
            ("task_probabilities.svg", beliefs, lambda p: _tasks(beliefs, t0, p)),
            ("latency.svg", lat, lambda p: _latency(lat, p)),
            ("joint_preview.svg", previews, lambda p: _previews(previews, targets, t0, p)))
    for name, data, fn in jobs:
        if data:
            out[name] = fn(os.path.join(out_dir, name))
        elif name == "joint_preview.svg":
            skipped[name] = "no joint_preview_t in the log (tandemd --preview-points K)"
        else:
            skipped[name] = "no messages for it in the log"
    if skipped:
        out["skipped"] = skipped
    return out

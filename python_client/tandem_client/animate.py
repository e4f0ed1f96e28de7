"""An animated replay of a tandem run (``python3 -m tandem_client animate LOG -o replay.html``).

>>> counts = animate_log("run.lcmlog", "replay.html")
>>> counts           # {"targets": 1598, "frames": 490, "poses": 100, "duration_s": 6.45, ...}

One self-contained HTML file (inline SVG, CSS and JavaScript; nothing is fetched: no URL, font
or script from anywhere) plays the human's hand and the YuMi's two arms together over time.

What is computed here, in Python, and what the page does:

- **the arms**: for every joint target (``joint_target_t``) the forward kinematics of both arms
  from the URDF (:mod:`tandem_client.urdf_fk`; chains ``yumi_body`` → ``gripper_r_base`` and
  → ``gripper_l_base``, the 14 joints matched by name to the target's order,
  :data:`tandem_client.analysis.JOINTS`): the origins of the chain's link frames, i.e. one point
  per joint and the gripper base at the end, drawn as one polyline per arm and view;
- **±2σ**: the target's per-joint ``sigma`` propagated to the gripper position to first order,
  C = J diag(σ²) Jᵀ with J the FK position Jacobian (joints taken as independent: the message
  has no correlations), projected onto each view and drawn as the 2σ ellipse of that 2-D
  covariance; and a bar per joint with its 2σ in degrees;
- **the hand**: each ``human_pose_t`` position (the yumi_body frame, as the daemon reads it) and
  a trail of the last ``trail_s`` seconds of poses;
- **the projection**: two orthographic views of the yumi_body frame at one common scale, the top
  view (x right, y up, seen from above) above the side view (x right, z up, seen from the robot's
  right, −y), so that x lines up between them as in an engineering drawing;
- **status**: the target's ``mode`` (:data:`tandem_client.analysis.MODES`: waiting, tracking,
  predict-only, hold), its ``task_id`` with the task's name from the ``task_belief_t`` task
  list (the bundle's order, docs/recognition.md), the recognizer's decision, and the daemon's
  state (``daemon_status_t.state_name``, e.g. "human lost");
- **time**: seconds since the first event of the log (log timestamps, as ``plot`` uses). At time
  t every item shows the last message at or before t (sample and hold: a target holds until the
  next one, as for the robot; nothing is interpolated). Consecutive targets that would draw the
  same (same positions, σ, mode and task) are stored once.

The 2-D points are rounded to 0.1 mm and embedded as JSON; the JavaScript only picks the
message in effect at t and maps metres to pixels. Controls: play/pause (also the space bar),
a time slider, the playback speed, and a click on the mode strip. Hooks for tests and links:
``replay.html#t=2.5`` (or ``?t=2.5``) shows t = 2.5 s paused (``#t=2.5&play`` plays from
there, ``&speed=2`` at twice the speed); ``window.tandemReplay.seek(t)``, ``.play()``,
``.pause()``. Playback runs on a 20 ms timer (not ``requestAnimationFrame``), so it also runs
in a headless browser's virtual time. What is drawn is in the DOM: ``#replay`` carries
``data-t``, ``data-frame``, ``data-mode``, ``data-task``, ``data-daemon-state``; each arm
polyline ``#VIEW-ARM-arm`` (VIEW top or side, ARM right or left) has its ``points`` in pixels
and ``data-points`` in metres ("u,v u,v …", the view's two axes), the gripper marker
``#VIEW-ARM-ee`` and the hand ``#VIEW-hand`` have ``data-x`` and ``data-y`` in metres.
"""

import html
import json
import math
import pathlib

from . import msgs
from .analysis import JOINTS, MODES, load_log
from .errors import InputError
from .svg import nice_ticks
from .urdf_fk import load_urdf

BASE_LINK = "yumi_body"
# (id, tip link, colour, label)
ARMS = (("right", "gripper_r_base", "#1f77b4", "right arm"), ("left", "gripper_l_base", "#ff7f0e", "left arm"))
# (id, title, data axes (u, v) as indices into x, y, z, axis labels)
VIEWS = (("top", "top view: seen from above", (0, 1), ("x [m]", "y [m]")),
         ("side", "side view: seen from the robot's right (−y)", (0, 2), ("x [m]", "z [m]")))
MODE_COLOURS = {0: "#7f7f7f", 1: "#2ca02c", 2: "#e6a700", 3: "#d62728"}
HAND_COLOUR = "#2ca02c"
STALE_S = 0.25           # a pose older than this is drawn hollow (the person may be gone)
ROUND_M = 4              # decimals of the embedded metres (0.1 mm)

# Page geometry [px]: the two views stacked on the left (at most VIEW_W wide and VIEWS_H high
# together, as large as one common scale allows), the panel on the right.
VIEW_W, VIEWS_H = 560, 560
MARGIN = {"l": 48, "r": 10, "t": 22, "b": 32}
PAD_M = 0.05             # data padding around everything drawn [m]
STRIP_W = 940            # the mode strip under the slider [px]


def default_urdf():
    """The YuMi URDF next to this package: the source tree's ``urdf/yumi.urdf`` or a colcon
    install's ``share/tandem/urdf/yumi.urdf``; None when neither is found."""
    here = pathlib.Path(__file__).resolve()
    for parent in here.parents:
        for rel in ("urdf/yumi.urdf", "share/tandem/urdf/yumi.urdf", "tandem/share/tandem/urdf/yumi.urdf"):
            if (parent / rel).is_file():
                return str(parent / rel)
    return None


def arm_chains(urdf_path):
    """{arm id: :class:`~tandem_client.urdf_fk.Chain`} of the two YuMi arms, each checked to
    move only joints of ``joint_target_t`` (:data:`~tandem_client.analysis.JOINTS`)."""
    robot = load_urdf(urdf_path)
    chains = {}
    for arm, tip, _, _ in ARMS:
        c = robot.chain(BASE_LINK, tip)
        foreign = [n for n in c.movable if n not in JOINTS]
        if foreign:
            raise InputError("%s: chain %s -> %s moves %s, not joints of joint_target_t (%s, ...)"
                             % (urdf_path, BASE_LINK, tip, ", ".join(foreign), JOINTS[0]))
        chains[arm] = c
    return chains


def _r(v, nd=ROUND_M):
    return round(v, nd) + 0.0          # + 0.0: no "-0.0" in the JSON


def _ellipse(c2):
    """(rx, ry, angle in degrees counter-clockwise from +u) of the 2σ ellipse of a 2×2
    covariance, in the covariance's units (square root of)."""
    a, b, d = c2[0][0], c2[0][1], c2[1][1]
    mid, rad = (a + d) / 2, math.hypot((a - d) / 2, b)
    l1, l2 = mid + rad, max(mid - rad, 0.0)
    ang = 0.5 * math.degrees(math.atan2(2 * b, a - d)) if rad > 0 else 0.0
    return [_r(2 * math.sqrt(max(l1, 0.0))), _r(2 * math.sqrt(l2)), round(ang, 1) + 0.0]


def _finite(vals):
    return all(math.isfinite(v) for v in vals)


def _frames(targets, t0, chains):
    """The distinct drawings of the targets (see the module doc) as columns."""
    index = {n: k for k, n in enumerate(JOINTS)}
    cols = {"t": [], "mode": [], "task": [], "sigma2_deg": [],
            "arms": {"%s.%s" % (v, a): {"pts": [], "ell": []} for v, _, _, _ in VIEWS for a, _, _, _ in ARMS}}
    prev = None
    for t, m in targets:
        key = (tuple(m.position), tuple(m.sigma), m.mode, m.task_id)
        if key == prev:
            continue
        prev = key
        q = dict(zip(JOINTS, m.position))
        cols["t"].append(round((t - t0) / 1e6, 6))
        cols["mode"].append(m.mode)
        cols["task"].append(m.task_id)
        cols["sigma2_deg"].append([round(math.degrees(2 * abs(s)), 3) + 0.0 for s in m.sigma])
        for arm, _, _, _ in ARMS:
            chain = chains[arm]
            fr = chain.frames(q)
            pts = [f.p for f in fr[1:]]
            J = chain.position_jacobian(q, fr)
            var = [m.sigma[index[n]] ** 2 for n in chain.movable]
            C = [[sum(J[i][k] * var[k] * J[j][k] for k in range(len(var))) for j in range(3)] for i in range(3)]
            for view, _, (u, v), _ in VIEWS:
                slot = cols["arms"]["%s.%s" % (view, arm)]
                slot["pts"].append([_r(c) for p in pts for c in (p[u], p[v])])
                slot["ell"].append(_ellipse([[C[u][u], C[u][v]], [C[v][u], C[v][v]]]))
    return cols


def _layout(frames, poses, torso):
    """One scale s [px/m] for both views and each view's origin: pixel = (ox + s·u, oy − s·v)."""
    lo, hi = {}, {}

    # both views have x across (VIEWS), so one u range serves both and x lines up between them
    def extend(view, u, v):
        for k, val in ((0, u), (1, v)):
            key = (view if k else "x", k)
            lo[key] = min(lo.get(key, val), val)
            hi[key] = max(hi.get(key, val), val)

    for view, _, (iu, iv), _ in VIEWS:
        for arm, _, _, _ in ARMS:
            for pts in frames["arms"]["%s.%s" % (view, arm)]["pts"]:
                for k in range(0, len(pts), 2):
                    extend(view, pts[k], pts[k + 1])
        for p in poses[view]:
            extend(view, p[0], p[1])
        for p in torso:
            extend(view, p[iu], p[iv])
    ru = hi[("x", 0)] - lo[("x", 0)] + 2 * PAD_M
    rv = {view: hi[(view, 1)] - lo[(view, 1)] + 2 * PAD_M for view, _, _, _ in VIEWS}
    plot_w = VIEW_W - MARGIN["l"] - MARGIN["r"]
    plot_h = VIEWS_H - len(VIEWS) * (MARGIN["t"] + MARGIN["b"])
    s = min(plot_w / ru, plot_h / sum(rv.values()))
    out = {}
    cu = (lo[("x", 0)] + hi[("x", 0)]) / 2
    for view, _, _, _ in VIEWS:
        w = MARGIN["l"] + MARGIN["r"] + s * ru       # as wide as the data at that scale
        h = MARGIN["t"] + MARGIN["b"] + s * rv[view]
        cv = (lo[(view, 1)] + hi[(view, 1)]) / 2
        out[view] = {"s": round(s, 4), "w": round(w), "h": round(h),
                     "ox": round(MARGIN["l"] + s * ru / 2 - s * cu, 3),
                     "oy": round(MARGIN["t"] + s * rv[view] / 2 + s * cv, 3),
                     "u0": cu - ru / 2, "u1": cu + ru / 2, "v0": cv - rv[view] / 2, "v1": cv + rv[view] / 2}
    return out


def _fmt_tick(v):
    return ("%.2f" % (v + 0.0)).rstrip("0").rstrip(".") if v else "0"


def _view_svg(view, title, axes, labels, g, torso):
    """The static part of one view (frame, grid, labels, body) and its empty dynamic elements."""
    s, ox, oy, w, h = g["s"], g["ox"], g["oy"], g["w"], g["h"]
    x0, y0 = MARGIN["l"], MARGIN["t"]
    x1, y1 = w - MARGIN["r"], h - MARGIN["b"]

    def X(u):
        return ox + s * u

    def Y(v):
        return oy - s * v

    out = ['<svg id="view-%s" class="view" width="%d" height="%d" viewBox="0 0 %d %d">' % (view, w, h, w, h),
           '<defs><clipPath id="clip-%s"><rect x="%.1f" y="%.1f" width="%.1f" height="%.1f"/></clipPath>'
           % (view, x0, y0, x1 - x0, y1 - y0)]
    for arm, _, colour, _ in ARMS:
        out.append('<marker id="joint-%s-%s" viewBox="-4 -4 8 8" markerWidth="8" markerHeight="8" '
                   'markerUnits="userSpaceOnUse"><circle r="3" fill="white" stroke="%s" stroke-width="1.5"/>'
                   '</marker>' % (view, arm, colour))
    out.append('</defs>')
    out.append('<text x="%.1f" y="15" class="title">%s</text>' % (x0, html.escape(title)))
    out.append('<rect x="%.1f" y="%.1f" width="%.1f" height="%.1f" fill="white" stroke="#444"/>'
               % (x0, y0, x1 - x0, y1 - y0))
    for t in nice_ticks(g["u0"], g["u1"], 8):
        if x0 <= X(t) <= x1:
            out.append('<line x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" class="grid"/>' % (X(t), y0, X(t), y1))
            out.append('<text x="%.1f" y="%.1f" class="tick" text-anchor="middle">%s</text>'
                       % (X(t), y1 + 12, _fmt_tick(t)))
    for t in nice_ticks(g["v0"], g["v1"], 5):
        if y0 <= Y(t) <= y1:
            out.append('<line x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" class="grid"/>' % (x0, Y(t), x1, Y(t)))
            out.append('<text x="%.1f" y="%.1f" class="tick" text-anchor="end">%s</text>'
                       % (x0 - 4, Y(t) + 3, _fmt_tick(t)))
    out.append('<text x="%.1f" y="%.1f" class="label" text-anchor="middle">%s</text>'
               % ((x0 + x1) / 2, h - 6, html.escape(labels[0])))
    out.append('<text x="12" y="%.1f" class="label" text-anchor="middle" transform="rotate(-90 12 %.1f)">%s</text>'
               % ((y0 + y1) / 2, (y0 + y1) / 2, html.escape(labels[1])))
    out.append('<g clip-path="url(#clip-%s)">' % view)
    # the body: yumi_body's origin to each arm's first joint (fixed, the same for every target)
    u, v = axes
    b = torso[0]
    for p in torso[1:]:
        out.append('<line x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" class="body"/>'
                   % (X(b[u]), Y(b[v]), X(p[u]), Y(p[v])))
    out.append('<circle cx="%.1f" cy="%.1f" r="4" class="body-origin"/>' % (X(b[u]), Y(b[v])))
    out.append('<polyline id="%s-hand-trail" class="trail" points=""/>' % view)
    for arm, _, colour, _ in ARMS:
        out.append('<ellipse id="%s-%s-sigma" class="sigma" fill="%s" stroke="%s" rx="0" ry="0" visibility="hidden"/>'
                   % (view, arm, colour, colour))
    for arm, _, colour, _ in ARMS:
        m = "url(#joint-%s-%s)" % (view, arm)
        out.append('<polyline id="%s-%s-arm" class="arm" stroke="%s" points="" marker-start="%s" marker-mid="%s"/>'
                   % (view, arm, colour, m, m))
        out.append('<circle id="%s-%s-ee" class="ee" r="5" fill="%s" visibility="hidden"/>' % (view, arm, colour))
    out.append('<circle id="%s-hand" class="hand" r="7" visibility="hidden"/>' % view)
    out.append('</g></svg>')
    return "\n".join(out)


def _bars_svg(max_deg):
    """The per-joint 2σ bars: 14 empty rects (right arm, then left) on a fixed scale from 0 to
    the first round value at or above the largest 2σ of the log; each rect carries its
    baseline and full height (``data-base``, ``data-full``) for the player."""
    w, h, l, r, t, b = 380, 150, 36, 6, 20, 34
    ticks = nice_ticks(0.0, max_deg if max_deg > 0 else 1.0, 4)
    step = ticks[1] - ticks[0] if len(ticks) > 1 else 1.0
    vmax = max(step, math.ceil(max_deg / step - 1e-9) * step)
    ticks = [k * step for k in range(int(round(vmax / step)) + 1)]
    pw, ph = w - l - r, h - t - b
    bw = pw / 15.0                         # 7 bars, a gap, 7 bars
    out = ['<svg id="sigma-bars" width="%d" height="%d" viewBox="0 0 %d %d">' % (w, h, w, h),
           '<text x="%d" y="13" class="title">2σ of each joint target [deg]</text>' % l,
           '<rect x="%d" y="%d" width="%d" height="%d" fill="white" stroke="#444"/>' % (l, t, pw, ph)]
    for v in ticks:
        y = t + ph - v / vmax * ph
        out.append('<line x1="%d" y1="%.1f" x2="%d" y2="%.1f" class="grid"/>' % (l, y, l + pw, y))
        out.append('<text x="%d" y="%.1f" class="tick" text-anchor="end">%s</text>' % (l - 3, y + 3, _fmt_tick(v)))
    for k, name in enumerate(JOINTS):
        arm = 0 if name.endswith("_r") else 1
        x = l + (k + arm) * bw + 0.15 * bw
        out.append('<rect id="sigma-bar-%d" class="bar" x="%.1f" y="%d" width="%.1f" height="0" fill="%s" '
                   'data-base="%d" data-full="%d"><title>%s</title></rect>'
                   % (k, x, t + ph, 0.7 * bw, ARMS[arm][2], t + ph, ph, name))
        out.append('<text x="%.1f" y="%d" class="tick" text-anchor="middle">%s</text>'
                   % (x + 0.35 * bw, t + ph + 12, name.split("_")[2]))
    for arm, (_, _, colour, label) in enumerate(ARMS):
        out.append('<text x="%.1f" y="%d" class="tick" text-anchor="middle" fill="%s">%s (ABB axis)</text>'
                   % (l + (arm * 8 + 3.5) * bw, t + ph + 26, colour, label))
    out.append('</svg>')
    return "\n".join(out), vmax


def _strip_svg(frames, t_end, width):
    """The mode strip under the slider: one rect per run of targets in one mode, and a cursor."""
    h = 16
    out = ['<svg id="mode-strip" width="%d" height="%d" viewBox="0 0 %d %d">' % (width, h, width, h),
           '<rect x="0" y="0" width="%d" height="%d" fill="#f4f4f4" stroke="#bbb"/>' % (width, h)]
    ts, modes = frames["t"], frames["mode"]
    k = 0
    while k < len(ts):
        j = k
        while j + 1 < len(ts) and modes[j + 1] == modes[k]:
            j += 1
        end = ts[j + 1] if j + 1 < len(ts) else t_end
        x0, x1 = ts[k] / t_end * width, end / t_end * width
        out.append('<rect class="mode-run" x="%.1f" y="1" width="%.1f" height="%d" fill="%s" data-mode="%s">'
                   '<title>%s %.2f–%.2f s</title></rect>'
                   % (x0, max(x1 - x0, 0.5), h - 2, MODE_COLOURS.get(modes[k], "#000"),
                      html.escape(MODES.get(modes[k], "mode %d" % modes[k])),
                      html.escape(MODES.get(modes[k], "mode %d" % modes[k])), ts[k], end))
        k = j + 1
    out.append('<line id="cursor" x1="0" y1="0" x2="0" y2="%d" stroke="black" stroke-width="2"/>' % h)
    out.append('</svg>')
    return "\n".join(out)


def _legend(trail_s):
    arms = "".join('<li><svg width="34" height="12"><line x1="2" y1="6" x2="32" y2="6" stroke="%s" '
                   'stroke-width="3"/><circle cx="17" cy="6" r="3" fill="white" stroke="%s"/><circle cx="30" '
                   'cy="6" r="4" fill="%s"/></svg> %s</li>' % (c, c, c, label) for _, _, c, label in ARMS)
    modes = " ".join('<span class="nowrap"><span class="chip" style="background:%s"></span>%s</span>'
                     % (MODE_COLOURS[k], MODES[k]) for k in sorted(MODES))
    return (
        '<ul class="legend">' + arms +
        '<li class="note">Each arm: a line through its joints (white dots) from the shoulder to the gripper base '
        '(filled dot), by forward kinematics of the joint target in effect (urdf/yumi.urdf, frame yumi_body; '
        'grey: the body).</li>'
        '<li><svg width="34" height="12"><ellipse cx="17" cy="6" rx="15" ry="5" fill="#1f77b4" fill-opacity="0.2" '
        'stroke="#1f77b4"/></svg> ±2σ of the gripper position: the target\'s σ per joint propagated through the '
        'FK Jacobian (first order, joints independent) and projected onto the view; none when σ = 0 '
        '(waiting, hold).</li>'
        '<li><svg width="34" height="12"><circle cx="17" cy="6" r="5" fill="%s"/></svg> the human\'s hand '
        '(last pose), with its last %s s as a line; hollow when the last pose is %s s old or older.</li>'
        '<li class="note">Bars: 2σ of each joint target. Mode strip: the target\'s mode over time: %s.</li>'
        '<li class="note">Time: seconds since the first event of the log; everything shows the last message at '
        'or before it (no interpolation). Both views share one scale; x is aligned.</li></ul>'
        % (HAND_COLOUR, _fmt_tick(trail_s), _fmt_tick(STALE_S), modes))


def animate_log(log_path, out_path, urdf=None, trail_s=1.0):
    """Write the replay page of the log at ``log_path`` to ``out_path`` (see the module doc).
    ``urdf``: the YuMi URDF (default :func:`default_urdf`); ``trail_s``: seconds of hand trail.

    Raises :class:`~tandem_client.InputError` for an unreadable or empty log, a log without
    joint targets or without human poses, or a URDF without the two arm chains. Returns counts:
    ``targets``, ``frames`` (distinct drawings), ``poses``, ``beliefs``, ``status``,
    ``skipped_nonfinite``, ``duration_s``, ``bytes``."""
    if not trail_s >= 0 or not math.isfinite(trail_s):
        raise InputError("the hand trail must be a finite number of seconds >= 0")
    urdf = urdf or default_urdf()
    if not urdf:
        raise InputError("no URDF found next to tandem_client: give the YuMi URDF (urdf/yumi.urdf of the sources)")
    chains = arm_chains(urdf)
    decoded, _, _, raw = load_log(log_path)
    if not raw:
        raise InputError("%s: empty log (no readable event): nothing to animate" % log_path)
    t0 = min(t for t, _ in raw)
    t_end = (max(t for t, _ in raw) - t0) / 1e6
    targets = sorted(((t, m) for t, _, m in decoded if isinstance(m, msgs.joint_target_t)), key=lambda e: e[0])
    poses = sorted(((t, m) for t, _, m in decoded if isinstance(m, msgs.human_pose_t)), key=lambda e: e[0])
    n_targets, n_poses = len(targets), len(poses)
    targets = [(t, m) for t, m in targets if _finite(m.position) and _finite(m.sigma)]
    poses = [(t, m) for t, m in poses if _finite(m.position)]
    skipped = n_targets - len(targets) + n_poses - len(poses)
    if not targets:
        raise InputError("%s: no joint targets (joint_target_t with finite values) in the log: nothing to animate "
                         "(was tandemd running while it was recorded?)" % log_path)
    if not poses:
        raise InputError("%s: no human poses (human_pose_t with finite values) in the log: nothing to animate"
                         % log_path)
    beliefs = sorted(((t, m) for t, _, m in decoded if isinstance(m, msgs.task_belief_t)), key=lambda e: e[0])
    status = sorted(((t, m) for t, _, m in decoded if isinstance(m, msgs.daemon_status_t)), key=lambda e: e[0])
    if t_end <= 0:
        t_end = 1e-3

    frames = _frames(targets, t0, chains)
    pose_cols = {"t": [round((t - t0) / 1e6, 6) for t, _ in poses]}
    for view, _, (u, v), _ in VIEWS:
        pose_cols[view] = [[_r(m.position[u]), _r(m.position[v])] for _, m in poses]
    torso = [(0.0, 0.0, 0.0)] + [chains[arm].frames([0.0] * len(chains[arm].movable))[1].p for arm, _, _, _ in ARMS]
    geometry = _layout(frames, pose_cols, torso)
    names = next((list(m.task_names) for _, m in reversed(beliefs) if m.num_tasks > 0), [])
    belief_cols = {"t": [], "decision": [], "p": [], "observed": []}
    for t, m in beliefs:
        belief_cols["t"].append(round((t - t0) / 1e6, 6))
        belief_cols["decision"].append(m.decision_name)
        p = m.probability[m.decision] if 0 <= m.decision < len(m.probability) else None
        belief_cols["p"].append(round(p, 3) if p is not None and math.isfinite(p) else None)
        of = m.observed_fraction
        belief_cols["observed"].append(round(of, 3) if math.isfinite(of) else None)
    status_cols = {"t": [], "state": []}
    for t, m in status:
        if not status_cols["state"] or status_cols["state"][-1] != m.state_name:
            status_cols["t"].append(round((t - t0) / 1e6, 6))
            status_cols["state"].append(m.state_name)
    max_deg = max((max(s) for s in frames["sigma2_deg"]), default=0.0)
    bars, vmax = _bars_svg(max_deg)
    data = {"t_end": round(t_end, 6), "trail_s": trail_s, "stale_s": STALE_S, "frames": frames, "poses": pose_cols,
            "beliefs": belief_cols, "status": status_cols, "task_names": names,
            "modes": {str(k): v for k, v in MODES.items()},
            "mode_colours": {str(k): v for k, v in MODE_COLOURS.items()},
            "views": {v: {k: geometry[v][k] for k in ("s", "ox", "oy")} for v, _, _, _ in VIEWS},
            "arms": [a for a, _, _, _ in ARMS], "bars_max_deg": vmax, "strip_w": STRIP_W}
    # "</" cannot end the script element early once escaped; the data is never parsed as HTML
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")

    name = html.escape(pathlib.Path(str(log_path)).name)
    views = "\n".join(_view_svg(v, title, axes, labels, geometry[v], torso) for v, title, axes, labels in VIEWS)
    page = _PAGE.format(
        title="tandem replay: %s" % name, style=_STYLE, name=name, duration="%.2f" % t_end,
        summary="%d targets (%d distinct drawings), %d poses, %d task beliefs, %d status messages"
                % (len(targets), len(frames["t"]), len(poses), len(beliefs), len(status)),
        views=views, bars=bars, legend=_legend(trail_s), strip=_strip_svg(frames, t_end, STRIP_W),
        t_end="%.6f" % t_end, data=blob, script=_SCRIPT)
    try:
        with open(str(out_path), "w", encoding="utf-8") as f:
            f.write(page)
    except OSError as e:
        raise InputError("%s: cannot write (%s)" % (out_path, e.strerror)) from None
    return {"targets": len(targets), "frames": len(frames["t"]), "poses": len(poses), "beliefs": len(beliefs),
            "status": len(status), "skipped_nonfinite": skipped, "duration_s": t_end, "bytes": len(page.encode())}


_STYLE = """
body { font-family: sans-serif; font-size: 13px; margin: 8px; color: #222; background: white; }
#replay { width: 980px; }
.head { font-size: 15px; margin-bottom: 4px; }
.head .sub { color: #666; font-size: 12px; }
.row { display: flex; gap: 12px; }
.views svg { display: block; }
.panel { flex: 1; min-width: 380px; }
svg text { font-family: sans-serif; }
.title { font-size: 12px; font-weight: bold; }
.tick { font-size: 10px; fill: #333; }
.label { font-size: 11px; }
.grid { stroke: #e4e4e4; }
.body { stroke: #999; stroke-width: 6; stroke-linecap: round; }
.body-origin { fill: #999; }
.arm { fill: none; stroke-width: 3.5; stroke-linejoin: round; }
.sigma { fill-opacity: 0.18; stroke-opacity: 0.7; stroke-width: 1; }
.trail { fill: none; stroke: #2ca02c; stroke-width: 1.5; stroke-opacity: 0.6; }
.hand { fill: #2ca02c; stroke: #2ca02c; stroke-width: 2; }
.hand.stale { fill: white; }
table.status { border-collapse: collapse; margin-bottom: 6px; width: 100%; }
table.status td { padding: 2px 4px; vertical-align: top; }
table.status td:first-child { color: #666; width: 110px; }
.badge { display: inline-block; padding: 1px 8px; border-radius: 8px; color: white; font-weight: bold; }
.controls { display: flex; align-items: center; gap: 8px; margin-top: 6px; }
.controls input[type=range] { width: 640px; }
#time { font-variant-numeric: tabular-nums; width: 130px; }
#mode-strip { cursor: pointer; display: block; margin-top: 2px; }
ul.legend { list-style: none; padding: 0; margin: 4px 0 0 0; font-size: 11.5px; }
ul.legend li { margin: 2px 0; }
ul.legend svg { vertical-align: middle; }
.nowrap { white-space: nowrap; }
.chip { display: inline-block; width: 10px; height: 10px; margin: 0 3px 0 6px; vertical-align: middle; }
"""

# The page; str.format fields are in braces, so the CSS and the script are inserted, not inlined.
_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>{style}</style>
</head>
<body>
<div id="replay" data-t="0" data-frame="-1" data-mode="" data-task="" data-daemon-state="" data-t-end="{t_end}">
<div class="head"><b>tandem replay</b> of {name}, {duration} s <span class="sub">{summary}</span></div>
<div class="row">
<div class="views">
{views}
</div>
<div class="panel">
<table class="status">
<tr><td>time</td><td id="st-time"></td></tr>
<tr><td>target mode</td><td><span id="st-mode" class="badge"></span></td></tr>
<tr><td>task</td><td id="st-task"></td></tr>
<tr><td>recognizer</td><td id="st-decision"></td></tr>
<tr><td>daemon state</td><td id="st-daemon"></td></tr>
<tr><td>gripper ±2σ</td><td id="st-ee"></td></tr>
</table>
{bars}
{legend}
</div>
</div>
<div class="controls">
<button id="play" type="button">&#9654; play</button>
<input id="slider" type="range" min="0" max="{t_end}" step="0.001" value="0">
<span id="time"></span>
<label>speed <select id="speed"><option value="0.1">0.1×</option><option value="0.25">0.25×</option>
<option value="0.5">0.5×</option><option value="1" selected>1×</option><option value="2">2×</option></select></label>
</div>
{strip}
</div>
<script id="replay-data" type="application/json">{data}</script>
<script>{script}</script>
</body>
</html>
"""

# The player: picks the last frame, pose, belief and status at or before t and draws them.
_SCRIPT = r"""
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("replay-data").textContent);
  var F = D.frames, P = D.poses, root = document.getElementById("replay");
  var VIEWS = ["top", "side"];
  var state = { t: 0, playing: false, speed: 1, last: null };

  function $(id) { return document.getElementById(id); }
  // largest i with ts[i] <= t, or -1
  function at(ts, t) {
    var lo = 0, hi = ts.length - 1, ans = -1;
    while (lo <= hi) {
      var mid = (lo + hi) >> 1;
      if (ts[mid] <= t) { ans = mid; lo = mid + 1; } else { hi = mid - 1; }
    }
    return ans;
  }
  function px(view, u, v) { var g = D.views[view]; return [g.ox + g.s * u, g.oy - g.s * v]; }
  function show(el, on) { el.setAttribute("visibility", on ? "visible" : "hidden"); }
  function modeName(m) { return D.modes[String(m)] || ("mode " + m); }
  function taskLabel(id) {
    if (id < 0) { return "none (task_id " + id + ")"; }
    return id + (id < D.task_names.length ? " " + D.task_names[id] : "");
  }

  function drawArm(view, arm, f) {
    var line = $(view + "-" + arm + "-arm"), ee = $(view + "-" + arm + "-ee"), ell = $(view + "-" + arm + "-sigma");
    if (f < 0) {
      line.setAttribute("points", ""); line.setAttribute("data-points", "");
      show(ee, false); show(ell, false);
      return;
    }
    var slot = F.arms[view + "." + arm], pts = slot.pts[f], pix = [], dat = [], p = null;
    for (var i = 0; i < pts.length; i += 2) {
      p = px(view, pts[i], pts[i + 1]);
      pix.push(p[0].toFixed(1) + "," + p[1].toFixed(1));
      dat.push(pts[i] + "," + pts[i + 1]);
    }
    line.setAttribute("points", pix.join(" "));
    line.setAttribute("data-points", dat.join(" "));
    var u = pts[pts.length - 2], v = pts[pts.length - 1];
    ee.setAttribute("cx", p[0].toFixed(1)); ee.setAttribute("cy", p[1].toFixed(1));
    ee.setAttribute("data-x", u); ee.setAttribute("data-y", v); show(ee, true);
    var e = slot.ell[f], s = D.views[view].s;
    if (e[0] > 0) {
      ell.setAttribute("cx", p[0].toFixed(1)); ell.setAttribute("cy", p[1].toFixed(1));
      ell.setAttribute("rx", (e[0] * s).toFixed(1)); ell.setAttribute("ry", (e[1] * s).toFixed(1));
      ell.setAttribute("transform", "rotate(" + (-e[2]) + " " + p[0].toFixed(1) + " " + p[1].toFixed(1) + ")");
      ell.setAttribute("data-rx", e[0]); ell.setAttribute("data-ry", e[1]); ell.setAttribute("data-angle", e[2]);
      show(ell, true);
    } else { show(ell, false); }
  }

  function drawHand(view, k, t) {
    var hand = $(view + "-hand"), trail = $(view + "-hand-trail");
    if (k < 0) { show(hand, false); trail.setAttribute("points", ""); return; }
    var q = P[view][k], p = px(view, q[0], q[1]);
    hand.setAttribute("cx", p[0].toFixed(1)); hand.setAttribute("cy", p[1].toFixed(1));
    hand.setAttribute("data-x", q[0]); hand.setAttribute("data-y", q[1]);
    hand.setAttribute("class", t - P.t[k] >= D.stale_s ? "hand stale" : "hand");
    show(hand, true);
    var pts = [];
    for (var j = k; j >= 0 && P.t[j] > t - D.trail_s; j--) {
      var r = px(view, P[view][j][0], P[view][j][1]);
      pts.push(r[0].toFixed(1) + "," + r[1].toFixed(1));
    }
    trail.setAttribute("points", pts.reverse().join(" "));
  }

  function render() {
    var t = state.t, f = at(F.t, t), k = at(P.t, t), b = at(D.beliefs.t, t), s = at(D.status.t, t);
    VIEWS.forEach(function (view) {
      D.arms.forEach(function (arm) { drawArm(view, arm, f); });
      drawHand(view, k, t);
    });
    root.setAttribute("data-t", t.toFixed(4));
    root.setAttribute("data-frame", String(f));
    var mode = f < 0 ? "" : modeName(F.mode[f]);
    root.setAttribute("data-mode", mode);
    root.setAttribute("data-task", f < 0 ? "" : String(F.task[f]));
    var badge = $("st-mode");
    badge.textContent = f < 0 ? "no target yet" : mode;
    badge.style.background = f < 0 ? "#bbb" : (D.mode_colours[String(F.mode[f])] || "#000");
    $("st-task").textContent = f < 0 ? "-" : taskLabel(F.task[f]);
    var dec = "-";
    if (b >= 0) {
      dec = D.beliefs.decision[b];
      if (D.beliefs.p[b] !== null) { dec += " (p " + D.beliefs.p[b].toFixed(2) + ")"; }
      if (D.beliefs.observed[b] !== null) { dec += ", window " + Math.round(100 * D.beliefs.observed[b]) + " % seen"; }
    }
    $("st-decision").textContent = dec;
    var ds = s >= 0 ? D.status.state[s] : "";
    root.setAttribute("data-daemon-state", ds);
    $("st-daemon").textContent = ds || "-";
    var ee = "-";
    if (f >= 0) {
      ee = D.arms.map(function (arm) {
        var e = F.arms["top." + arm].ell[f], g = F.arms["side." + arm].ell[f];
        return arm + " " + (1000 * Math.max(e[0], g[0])).toFixed(0) + " mm";
      }).join(", ");
    }
    $("st-ee").textContent = ee + (f >= 0 ? " (largest semi-axis in the two views)" : "");
    for (var j = 0; j < 14; j++) {
      var bar = $("sigma-bar-" + j), v = f < 0 ? 0 : F.sigma2_deg[f][j];
      var base = parseFloat(bar.getAttribute("data-base"));
      var h = Math.min(1, v / D.bars_max_deg) * parseFloat(bar.getAttribute("data-full"));
      bar.setAttribute("y", (base - h).toFixed(1)); bar.setAttribute("height", h.toFixed(1));
      bar.setAttribute("data-value", v);
    }
    var label = "t = " + t.toFixed(3) + " s / " + D.t_end.toFixed(2) + " s";
    $("time").textContent = label;
    $("st-time").textContent = t.toFixed(3) + " s";
    $("slider").value = t;
    var c = $("cursor"), x = (t / D.t_end * D.strip_w).toFixed(1);
    c.setAttribute("x1", x); c.setAttribute("x2", x);
    $("play").innerHTML = state.playing ? "&#10074;&#10074; pause" : "&#9654; play";
  }

  function seek(t) {
    state.t = Math.max(0, Math.min(D.t_end, Number(t) || 0));
    render();
  }
  // A timer, not requestAnimationFrame: 50 frames/s are smooth enough for 25 Hz poses, and a
  // timer also runs in a headless browser's virtual time, so a test can check the speed.
  function later() { window.setTimeout(function () { tick(window.performance.now()); }, 20); }
  function tick(now) {
    if (!state.playing) { return; }
    if (state.last !== null) { state.t = Math.min(D.t_end, state.t + (now - state.last) / 1000 * state.speed); }
    state.last = now;
    if (state.t >= D.t_end) { state.playing = false; }
    render();
    if (state.playing) { later(); }
  }
  function play() {
    if (state.playing) { return; }
    if (state.t >= D.t_end) { state.t = 0; }
    state.playing = true; state.last = window.performance.now();
    render();
    later();
  }
  function pause() { state.playing = false; render(); }
  function fromLocation() {
    var text = (window.location.hash || "") + "&" + (window.location.search || "");
    var m = /(?:^|[#?&])t=([-+0-9.eE]+)/.exec(text), v = /(?:^|[#?&])speed=([0-9.eE+]+)/.exec(text);
    if (v && parseFloat(v[1]) > 0) { state.speed = parseFloat(v[1]); $("speed").value = v[1]; }
    if (m) { pause(); seek(parseFloat(m[1])); }
    if (/(?:^|[#?&])play(?:&|$)/.test(text)) { play(); }
  }

  $("play").addEventListener("click", function () { if (state.playing) { pause(); } else { play(); } });
  $("slider").addEventListener("input", function () { pause(); seek(this.value); });
  $("speed").addEventListener("change", function () { state.speed = parseFloat(this.value) || 1; });
  $("mode-strip").addEventListener("click", function (ev) {
    var r = this.getBoundingClientRect();
    pause(); seek((ev.clientX - r.left) / r.width * D.t_end);
  });
  document.addEventListener("keydown", function (ev) {
    if (ev.key === " " && ev.target.tagName !== "BUTTON") {
      ev.preventDefault();
      if (state.playing) { pause(); } else { play(); }
    }
  });
  window.addEventListener("hashchange", fromLocation);
  window.tandemReplay = { seek: function (t) { pause(); seek(t); }, play: play, pause: pause, state: state, data: D };
  render();
  fromLocation();
})();
"""

#!/usr/bin/env python3
"""Writes docs/images/layers.svg, the layer figure of docs/architecture.md.

Standard library only. The layers, their folders and main files are the table below; keep it
equal to docs/architecture.md's table and to scripts/check-layers.py when a layer changes.
Usage: python3 scripts/make-layers-svg.py [OUT.svg]   (default docs/images/layers.svg)
"""
import pathlib
import sys
from xml.sax.saxutils import escape

# Fill colours by group (legend at the bottom).
MATHS, MODEL, REALTIME, OUTSIDE, RESEARCH = "#dbe8f6", "#dcefd6", "#fbe4c9", "#e7def3", "#eeeeee"

# Library layers, highest first (drawn top to bottom). A row is a list of (name, folder, colour,
# lines of main files); a row with two entries is drawn as two boxes side by side.
ROWS = [
    [("c_api", "include/tandem/tandem.h, src/c_api/", OUTSIDE,
      ["tandem_c_api (GP, filter, model), tandem_tracker_api (tracker, recognizer): opaque handles,",
       "integer codes, last-error text, no exception crosses"])],
    [("transport", "transport/", OUTSIDE,
      ["daemon (LCM: I/O thread, loop thread), daemon_config (the settings table), pose_replay"])],
    [("runtime", "runtime/", REALTIME,
      ["control_loop, task_switch, loop_driver, publish_clock, tracking_state,",
       "spsc_ring, latest_box, loop_stats, latency_histogram   (no I/O, time is an argument)"])],
    [("validate", "validate/", REALTIME,
      ["urdf_chain, validator (position / velocity / acceleration limits, TCP box, clamp or hold)"])],
    [("recognise", "recognise/", MODEL,
      ["laplace_gpc, features, task_recognizer, recognizer_json, bundle_recognizer"])],
    [("model", "model/", MODEL,
      ["state_layout, bundle, training, point_selection, step_cost, sequence_filter"])],
    [("filter", "filter/", MATHS,
      ["tracker, correction_smoother, gp_adf, moment_matching, worker_thread, vexp"])],
    [("io", "io/", MATHS, ["demonstration, lcm_log, manifest,", "message_decode, pose_check"]),
     ("learn", "learn/", MATHS, ["gpmp (includes io's Demonstration)"])],
    [("gp", "gp/", MATHS, ["se_ard_kernel, gp_model, gp_training, hyper_optimizer, jitter_cholesky"])],
    [("core", "core/", MATHS, ["error, json_reader, student_t"])],
]

EVAL_FILES = ["online_harness", "evaluation", "filter_predictor", "filter_bank_predictor",
              "command_smoother", "promp, promp_predictor", "synthetic_handover"]

W = 960
FRAME_X0, FRAME_X1 = 20, 620      # libtandem.so
ROW_X0, ROW_X1 = 66, 604          # layer boxes
EVAL_X0, EVAL_X1 = 660, 930
LINE = 15                         # height of a file line
GAP = 8

out = []


def text(x, y, s, size=12, weight="normal", fill="#222", family="sans-serif", anchor="start", extra=""):
    out.append(f'<text x="{x}" y="{y}" font-family="{family}" font-size="{size}" font-weight="{weight}" '
               f'fill="{fill}" text-anchor="{anchor}"{extra}>{escape(s)}</text>')


def box(x0, y0, x1, y1, fill, stroke="#555", rx=6, width=1.2, dash=None):
    d = f' stroke-dasharray="{dash}"' if dash else ""
    out.append(f'<rect x="{x0}" y="{y0}" width="{x1 - x0}" height="{y1 - y0}" rx="{rx}" fill="{fill}" '
               f'stroke="{stroke}" stroke-width="{width}"{d}/>')


def arrow(points, colour="#444", width=1.6, dash=None):
    d = f' stroke-dasharray="{dash}"' if dash else ""
    pts = " ".join(f"{x},{y}" for x, y in points)
    out.append(f'<polyline points="{pts}" fill="none" stroke="{colour}" stroke-width="{width}"'
               f' marker-end="url(#head)"{d}/>')


def layer_box(x0, y0, x1, y1, name, folder, colour, lines):
    box(x0, y0, x1, y1, colour)
    text(x0 + 10, y0 + 19, name, size=14, weight="bold")
    text(x1 - 10, y0 + 19, folder, size=11, fill="#555", family="monospace", anchor="end")
    for i, line in enumerate(lines):
        text(x0 + 10, y0 + 36 + LINE * i, line, size=11, fill="#333")


# ---- apps and tests (top row) ---------------------------------------------------------------
APPS_Y0, APPS_Y1 = 52, 104
box(40, APPS_Y0, 306, APPS_Y1, "#ffffff", width=1.4)
text(52, APPS_Y0 + 21, "tandemd", size=14, weight="bold")
text(52, APPS_Y0 + 39, "apps/tandemd/main.cpp: settings → Daemon", size=11, fill="#333")
box(326, APPS_Y0, 600, APPS_Y1, "#ffffff", width=1.4)
text(338, APPS_Y0 + 21, "tandem", size=14, weight="bold")
text(338, APPS_Y0 + 39, "apps/tandem/cmd_*.cpp, one per command", size=11, fill="#333")
box(EVAL_X0, APPS_Y0, EVAL_X1, APPS_Y1, "#ffffff", width=1.4)
text(EVAL_X0 + 12, APPS_Y0 + 21, "tests and benchmarks", size=14, weight="bold")
text(EVAL_X0 + 12, APPS_Y0 + 39, "test/, test/bench/ (link both libraries)", size=11, fill="#333")

# ---- libtandem.so ---------------------------------------------------------------------------
FRAME_Y0 = 140
y = FRAME_Y0 + 30
row_top = {}
for row in ROWS:
    n_lines = max(len(e[3]) for e in row)
    h = 26 + LINE * n_lines
    if len(row) == 1:
        name, folder, colour, lines = row[0]
        layer_box(ROW_X0, y, ROW_X1, y + h, name, folder, colour, lines)
        row_top[name] = (y, y + h)
    else:
        mid = (ROW_X0 + ROW_X1) / 2
        spans = [(ROW_X0, mid - 6), (mid + 6, ROW_X1)]
        for (x0, x1), (name, folder, colour, lines) in zip(spans, row):
            layer_box(x0, y, x1, y + h, name, folder, colour, lines)
            row_top[name] = (y, y + h)
        # learn -> io, the one edge inside a row (gpmp.hpp includes io/demonstration.hpp)
        arrow([(mid + 6, y + h / 2 + 4), (mid - 5, y + h / 2 + 4)], width=1.3)
    y += h + GAP
FRAME_Y1 = y + 4
out.insert(0, "")  # placeholder for the frame, drawn beneath the rows
frame = []
frame.append(f'<rect x="{FRAME_X0}" y="{FRAME_Y0}" width="{FRAME_X1 - FRAME_X0}" height="{FRAME_Y1 - FRAME_Y0}" '
             f'rx="10" fill="#fbfbfb" stroke="#333" stroke-width="1.8"/>')
frame.append(f'<text x="{FRAME_X0 + 14}" y="{FRAME_Y0 + 20}" font-family="sans-serif" font-size="14" '
             f'font-weight="bold" fill="#222">libtandem.so</text>')
frame.append(f'<text x="{FRAME_X0 + 128}" y="{FRAME_Y0 + 20}" font-family="sans-serif" font-size="11" '
             f'fill="#555">the shipped library; include/tandem/&lt;layer&gt;/, src/ and test/ mirror it</text>')
out[0] = "\n".join(frame)

# The include rule, down the left margin of the frame.
ax = FRAME_X0 + 22
arrow([(ax, FRAME_Y0 + 36), (ax, FRAME_Y1 - 14)], colour="#b03030", width=2.2)
cy = (FRAME_Y0 + FRAME_Y1) / 2
text(ax - 7, cy, "#include only downward (own layer or lower): scripts/check-layers.py, a ctest test",
     size=11, fill="#b03030", anchor="middle", extra=f' transform="rotate(-90 {ax - 7} {cy})"')

# ---- tandem_eval ----------------------------------------------------------------------------
EVAL_Y0 = row_top["recognise"][0]
EVAL_Y1 = EVAL_Y0 + 62 + LINE * len(EVAL_FILES)
box(EVAL_X0, EVAL_Y0, EVAL_X1, EVAL_Y1, RESEARCH, dash="6 3", width=1.4)
text(EVAL_X0 + 12, EVAL_Y0 + 20, "tandem_eval", size=14, weight="bold")
text(EVAL_X1 - 10, EVAL_Y0 + 20, "eval/", size=11, fill="#555", family="monospace", anchor="end")
text(EVAL_X0 + 12, EVAL_Y0 + 37, "static, not installed, not in the .so", size=11, fill="#333")
for i, f in enumerate(EVAL_FILES):
    text(EVAL_X0 + 20, EVAL_Y0 + 58 + LINE * i, f, size=11, fill="#333")
text(EVAL_X0 + 12, EVAL_Y1 + 16, "the evaluation protocol, the ProMP", size=11, fill="#555")
text(EVAL_X0 + 12, EVAL_Y1 + 30, "baseline, the synthetic hand-overs", size=11, fill="#555")

# ---- uses (arrows) --------------------------------------------------------------------------
arrow([(165, APPS_Y1), (165, FRAME_Y0 - 1)])
arrow([(465, APPS_Y1), (465, FRAME_Y0 - 1)])
arrow([(600, 92), (640, 92), (640, EVAL_Y0 - 34), (700, EVAL_Y0 - 34), (700, EVAL_Y0 - 1)])
arrow([(850, APPS_Y1), (850, EVAL_Y0 - 1)])
arrow([(EVAL_X0, (EVAL_Y0 + EVAL_Y1) / 2), (FRAME_X1 + 1, (EVAL_Y0 + EVAL_Y1) / 2)])
text(648, FRAME_Y0 - 18, "links", size=11, fill="#555")
text(178, FRAME_Y0 - 14, "links", size=11, fill="#555")

# ---- legend ---------------------------------------------------------------------------------
LY = FRAME_Y1 + 30
legend = [(MATHS, "maths and inputs"), (MODEL, "model and recognition"), (REALTIME, "real-time core"),
          (OUTSIDE, "I/O and the C facade"), (RESEARCH, "research, outside the .so")]
x = FRAME_X0
for colour, label in legend:
    box(x, LY - 11, x + 14, LY + 3, colour, rx=2, width=1)
    text(x + 20, LY, label, size=12, fill="#333")
    x += 34 + 7.0 * len(label)
H = LY + 22

svg = [
    f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{int(H)}" viewBox="0 0 {W} {int(H)}">',
    '<defs><marker id="head" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" '
    'orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="#444"/></marker></defs>',
    f'<rect width="{W}" height="{int(H)}" fill="#ffffff"/>',
    '<text x="20" y="30" font-family="sans-serif" font-size="17" font-weight="bold" fill="#222">'
    "tandem: layers, lowest at the bottom; an arrow means &#8220;uses&#8221;</text>",
] + out + ["</svg>", ""]

path = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parent.parent / "docs/images/layers.svg"
path.write_text("\n".join(svg), encoding="utf-8")
print(f"wrote {path}")

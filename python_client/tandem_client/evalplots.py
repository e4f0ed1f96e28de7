"""Figures of ``tandem evaluate`` (docs/evaluation.md), drawn from its ``evaluation.json`` with
:mod:`tandem_client.svg`."""

import json
import os

from .errors import InputError
from .svg import Figure

TANDEM = "#d62728"
PROMP = "#1f77b4"
KNOWN = "#2ca02c"
WIDE = "#9467bd"
TANDEM_RANGE = "#ff7f0e"
TANDEM_LIMIT = "#8c564b"
TANDEM_BANK = "#e377c2"


def _color(method):
    if method.startswith("tandem"):
        if "speed range" in method:
            return TANDEM_RANGE
        if "step limit" in method:
            return TANDEM_LIMIT
        if "speed bank" in method:
            return TANDEM_BANK
        return TANDEM
    if "known" in method:
        return KNOWN
    if "grid" in method:
        return WIDE
    return PROMP


def _load(path):
    try:
        with open(path, encoding="utf-8") as f:
            r = json.load(f)
    except OSError as e:
        raise InputError("%s: cannot read (%s)" % (path, e.strerror)) from None
    except ValueError as e:
        raise InputError("%s: not JSON (%s)" % (path, e)) from None
    for key in ("rows", "figures", "recognition"):
        if key not in r:
            raise InputError("%s: missing '%s': not a tandem evaluate result" % (path, key))
    return r


def _every(stride):
    return "every sample" if stride == 1 else "every %dth sample" % stride


def _trace_figure(tr, out, title, methods=None):
    """Fig. 3 style: each robot DoF over time, the truth and each method's mean with its 95 %
    band, and the observed human samples' times marked below."""
    t = tr["time"]
    names = [m for m in tr["methods"] if methods is None or m in methods]
    q = len(tr["truth"])
    fig = Figure(width=480 * q, height=400, title=title)
    axes = fig.grid(1, q, titles=["robot DoF %d, %s" % (i + 1, tr["episode"]) for i in range(q)],
                    xlabels=["time [samples]" if t[-1] > 20 else "time [s]"] * q, ylabels=[""] * q)
    for i, ax in enumerate(axes):
        for m in names:
            mean, sd = tr["methods"][m]["mean"][i], tr["methods"][m]["sd"][i]
            ax.band(t, [a - 1.96 * s for a, s in zip(mean, sd)], [a + 1.96 * s for a, s in zip(mean, sd)],
                    color=_color(m), opacity=0.18, label="95 % band, " + m if i == 0 else None)
        ax.line(t, tr["truth"][i], color="#000000", width=1.2, dash="4,3",
                label="ground truth" if i == 0 else None)
        for m in names:
            ax.line(t, tr["methods"][m]["mean"][i], color=_color(m), width=1.8, label=m if i == 0 else None)
    fig.save(out)
    return out


def _warp_figure(rows, out, part="warp", title="Time warp: RMSE against speed (every 5th sample)"):
    """RMSE against the constant speed, one line per method, of the rows of ``part`` that have
    a ``speed``."""
    rows = [r for r in rows if r["part"] == part and "speed" in r]
    methods = []
    for r in rows:
        if r["method"] not in methods:
            methods.append(r["method"])
    fig = Figure(width=640, height=420, title=title)
    ax = fig.grid(1, 1, xlabels=["speed (× the recording)"], ylabels=["RMSE"])[0]
    for m in methods:
        pts = sorted((r["speed"], r["metrics"]["rmse"]) for r in rows if r["method"] == m)
        ax.line([p[0] for p in pts], [p[1] for p in pts], color=_color(m), width=2.0, label=m)
    fig.save(out)
    return out


def _recognition_figure(rec, out):
    f = [100 * x["fraction"] for x in rec]
    n = [x["demonstrations"] for x in rec]
    fig = Figure(width=640, height=420, title="Maeda task recognition (leave-one-out)")
    ax = fig.grid(1, 1, xlabels=["motion observed [%]"], ylabels=["share recognised"])[0]
    ax.line(f, [x["tandem"]["argmax"] / k for x, k in zip(rec, n)], color=TANDEM, width=2.0,
            label="tandem recognizer (argmax)")
    ax.line(f, [x["tandem"]["decided_right"] / k for x, k in zip(rec, n)], color=TANDEM, width=1.2, dash="5,3",
            label="tandem decision rule (right)")
    ax.line(f, [x["iProMP"]["argmax"] / k for x, k in zip(rec, n)], color=PROMP, width=2.0,
            label="iProMP likelihood")
    fig.save(out)
    return out


def _observed_fraction_figure(rows, out):
    f = [100 * x["fraction"] for x in rows]
    fig = Figure(width=640, height=420, title="Maeda: human seen over the first part only (leave-one-out)")
    ax = fig.grid(1, 1, xlabels=["motion observed [%]"], ylabels=["joint RMSE [rad]"])[0]
    for name, color in (("tandem", TANDEM), ("iProMP", PROMP)):
        ax.line(f, [x[name]["rmse_whole"] for x in rows], color=color, width=2.0, label=name + ", whole motion")
        ax.line(f, [x[name]["rmse_rest"] for x in rows], color=color, width=1.2, dash="5,3",
                label=name + ", unobserved rest")
    fig.save(out)
    return out


def plot_evaluation(json_path, out_dir):
    """Draw every figure the result holds into ``out_dir``; returns the files written."""
    r = _load(json_path)
    os.makedirs(out_dir, exist_ok=True)
    written = []
    for key, tr in sorted(r["figures"].items()):
        title = tr.get("title") or {"maeda_fold0": "Maeda hand-over, first leave-one-out fold (joints, rad)"}.get(
            key, "%s: human seen at %s" % (key, _every(tr.get("stride", 1))))
        written.append(_trace_figure(tr, os.path.join(out_dir, key + ".svg"), title))
    if any(x["part"] == "warp" for x in r["rows"]):
        written.append(_warp_figure(r["rows"], os.path.join(out_dir, "warp_rmse.svg")))
    speed = [x for x in r["rows"] if x["part"] == "speed" and "speed" in x]
    for data_set in sorted({x.get("set", "letters") for x in speed}):
        for stride in sorted({x["stride"] for x in speed if x.get("set", "letters") == data_set}):
            rows = [x for x in speed if x.get("set", "letters") == data_set and x["stride"] == stride]
            written.append(_warp_figure(
                rows, os.path.join(out_dir, "speed_rmse_%s_stride%d.svg" % (data_set, stride)), part="speed",
                title="Speed, %s: RMSE against a constant speed (human seen at %s)" % (data_set, _every(stride))))
    if r["recognition"]:
        written.append(_recognition_figure(r["recognition"], os.path.join(out_dir, "maeda_recognition.svg")))
    if r.get("maeda_observed_fraction"):
        written.append(_observed_fraction_figure(r["maeda_observed_fraction"],
                                                 os.path.join(out_dir, "maeda_observed_fraction.svg")))
    return written

"""Plots of tandem's CSV outputs, drawn with :mod:`tandem_client.svg`."""

import csv

from .errors import InputError
from .svg import Figure


def read_csv_columns(path):
    """Read a CSV with a header line into ``{column: [float, ...]}``.

    Raises :class:`InputError` naming the file and line for a missing file, an empty file, a
    ragged row or a value that is not a number.
    """
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise InputError("%s: cannot read (%s)" % (path, e.strerror)) from None
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise InputError("%s: empty file (no header line)" % path)
    header = [h.strip() for h in rows[0]]
    cols = {h: [] for h in header}
    for lineno, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError("%s:%d: %d fields, header has %d" % (path, lineno, len(row), len(header)))
        for h, cell in zip(header, row):
            try:
                cols[h].append(float(cell))
            except ValueError:
                raise InputError("%s:%d: column '%s': not a number '%s'" % (path, lineno, h, cell)) from None
    return cols


def _need(cols, name, path):
    if name not in cols:
        raise InputError("%s: missing column '%s'" % (path, name))
    return cols[name]


def plot_gpmp(gpmp_csv, out_svg, demo_csvs=(), time_column="t_s", title=""):
    """Plot a ``tandem gpmp`` result: per degree of freedom the mean and 95 % band over phase
    with the demonstrations (each on its own normalised phase), and, for two degrees of
    freedom, the mean path in the plane. Returns the number of panels drawn."""
    g = read_csv_columns(gpmp_csv)
    phase = _need(g, "phase", gpmp_csv)
    dofs = [h[: -len("_mean")] for h in g if h.endswith("_mean") and not h.endswith("_vel_mean")]
    if not dofs:
        raise InputError("%s: no '<dof>_mean' columns: not a tandem gpmp output" % gpmp_csv)
    demos = []
    for p in demo_csvs:
        d = read_csv_columns(p)
        t = _need(d, time_column, p)
        if len(t) < 2 or t[-1] <= t[0]:
            raise InputError("%s: time column '%s' does not increase" % (p, time_column))
        demos.append(([(v - t[0]) / (t[-1] - t[0]) for v in t], {n: _need(d, n, p) for n in dofs}))

    planar = len(dofs) == 2
    n_panels = len(dofs) + (1 if planar else 0)
    fig = Figure(width=420 * n_panels, height=380, title=title)
    titles = ["%s over phase" % n for n in dofs] + (["path in the plane"] if planar else [])
    xlabels = ["phase"] * len(dofs) + ([dofs[0]] if planar else [])
    ylabels = list(dofs) + ([dofs[1]] if planar else [])
    axes = fig.grid(1, n_panels, titles=titles, xlabels=xlabels, ylabels=ylabels,
                    equal=[False] * len(dofs) + ([True] if planar else []))
    for ax, n in zip(axes, dofs):
        ax.band(phase, _need(g, n + "_lo95", gpmp_csv), _need(g, n + "_hi95", gpmp_csv),
                color="#1f77b4", label="95 % band of a new demonstration")
        for i, (ph, vals) in enumerate(demos):
            ax.line(ph, vals[n], color="#888888", width=0.8, opacity=0.8,
                    label="demonstrations" if i == 0 else None)
        ax.line(phase, g[n + "_mean"], color="#d62728", width=2.0, label="GPMP mean")
    if planar:
        ax = axes[-1]
        for i, (_, vals) in enumerate(demos):
            ax.line(vals[dofs[0]], vals[dofs[1]], color="#888888", width=0.8,
                    label="demonstrations" if i == 0 else None)
        ax.line(g[dofs[0] + "_mean"], g[dofs[1] + "_mean"], color="#d62728", width=2.0, label="GPMP mean")
    fig.save(out_svg)
    return n_panels


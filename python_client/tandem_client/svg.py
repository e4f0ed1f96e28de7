"""Minimal SVG plotting with the standard library only.

A :class:`Figure` holds one or more :class:`Axes` panels; each panel draws lines, shaded
bands, bars and histograms in data coordinates, with automatic "nice" ticks. Every series is
one ``<path>`` (lines, band outlines) or one ``<rect>`` per bar, so tests can count them.
"""

import math
from xml.sax.saxutils import escape

PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"]


def nice_ticks(lo, hi, target=5):
    """Return about ``target`` round tick values covering [lo, hi]."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return [0.0]
    if hi <= lo:
        hi = lo + 1.0
    raw = (hi - lo) / max(1, target)
    mag = 10 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw)
    first = math.ceil(lo / step) * step
    ticks = []
    v = first
    while v <= hi + 1e-9 * step:
        ticks.append(round(v, 12))
        v += step
    return ticks


def _fmt(v):
    v = v + 0.0          # -0.0 + 0.0 is +0.0: no "-0" tick label
    return ("%.4g" % v).replace("e+0", "e").replace("e-0", "e-")


class Axes:
    """One panel of a figure, in data coordinates."""

    def __init__(self, x, y, width, height, title="", xlabel="", ylabel="", equal=False):
        self.box = (x, y, width, height)
        self.title, self.xlabel, self.ylabel, self.equal = title, xlabel, ylabel, equal
        self.items = []
        self.legend = []

    def _extend(self, xs, ys):
        pts = [(a, b) for a, b in zip(xs, ys) if math.isfinite(a) and math.isfinite(b)]
        return pts

    def line(self, xs, ys, color=None, width=1.5, label=None, dash=None, opacity=1.0):
        """A polyline through (xs[i], ys[i]); non-finite points are skipped."""
        color = color or PALETTE[len(self.items) % len(PALETTE)]
        self.items.append(("line", list(xs), list(ys), color, width, dash, opacity))
        if label:
            self.legend.append((label, color, "line"))

    def band(self, xs, lo, hi, color=None, opacity=0.25, label=None):
        """A shaded region between lo[i] and hi[i]."""
        color = color or PALETTE[len(self.items) % len(PALETTE)]
        self.items.append(("band", list(xs), (list(lo), list(hi)), color, 0, None, opacity))
        if label:
            self.legend.append((label, color, "band"))

    def bars(self, labels, values, color=None, label=None):
        """Vertical bars at x = 0, 1, …, labelled below."""
        color = color or PALETTE[0]
        self.items.append(("bars", list(labels), list(values), color, 0, None, 1.0))
        if label:
            self.legend.append((label, color, "band"))

    def histogram(self, values, bins=30, color=None, label=None):
        """Histogram of ``values`` drawn as adjacent bars."""
        vals = [v for v in values if math.isfinite(v)]
        if not vals:
            return
        lo, hi = min(vals), max(vals)
        if hi <= lo:
            hi = lo + 1.0
        w = (hi - lo) / bins
        counts = [0] * bins
        for v in vals:
            counts[min(bins - 1, int((v - lo) / w))] += 1
        edges = [lo + i * w for i in range(bins + 1)]
        self.items.append(("hist", edges, counts, color or PALETTE[0], 0, None, 1.0))
        if label:
            self.legend.append((label, color or PALETTE[0], "band"))

    def _limits(self):
        xs, ys = [], []
        for kind, a, b, *_ in self.items:
            if kind == "line":
                for u, v in zip(a, b):
                    if math.isfinite(u) and math.isfinite(v):
                        xs.append(u)
                        ys.append(v)
            elif kind == "band":
                for u, l, h in zip(a, b[0], b[1]):
                    if math.isfinite(u) and math.isfinite(l) and math.isfinite(h):
                        xs.append(u)
                        ys += [l, h]
            elif kind == "bars":
                xs += [-0.5, len(a) - 0.5]
                ys += [0.0] + [v for v in b if math.isfinite(v)]
            elif kind == "hist":
                xs += [a[0], a[-1]]
                ys += [0.0] + b
        if not xs:
            return 0.0, 1.0, 0.0, 1.0
        x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
        if x1 <= x0:
            x1 = x0 + 1.0
        if y1 <= y0:
            y1 = y0 + 1.0
        pad = 0.04 * (y1 - y0)
        return x0, x1, y0 - pad, y1 + pad

    def render(self):
        bx, by, bw, bh = self.box
        ml, mr, mt, mb = 58, 12, 24, 40
        pw, ph = bw - ml - mr, bh - mt - mb
        x0, x1, y0, y1 = self._limits()
        if self.equal:
            sx, sy = pw / (x1 - x0), ph / (y1 - y0)
            s = min(sx, sy)
            cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
            x0, x1 = cx - pw / s / 2, cx + pw / s / 2
            y0, y1 = cy - ph / s / 2, cy + ph / s / 2

        def X(v):
            return bx + ml + (v - x0) / (x1 - x0) * pw

        def Y(v):
            return by + mt + ph - (v - y0) / (y1 - y0) * ph

        out = ['<g class="axes">']
        out.append('<rect x="%.1f" y="%.1f" width="%.1f" height="%.1f" fill="white" stroke="#444"/>'
                   % (bx + ml, by + mt, pw, ph))
        for t in nice_ticks(x0, x1):
            out.append('<line x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" stroke="#ddd"/>'
                       % (X(t), by + mt, X(t), by + mt + ph))
            out.append('<text x="%.1f" y="%.1f" font-size="10" text-anchor="middle">%s</text>'
                       % (X(t), by + mt + ph + 13, _fmt(t)))
        for t in nice_ticks(y0, y1):
            out.append('<line x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" stroke="#ddd"/>'
                       % (bx + ml, Y(t), bx + ml + pw, Y(t)))
            out.append('<text x="%.1f" y="%.1f" font-size="10" text-anchor="end">%s</text>'
                       % (bx + ml - 4, Y(t) + 3, _fmt(t)))
        clip = "clip%d_%d" % (int(bx), int(by))
        out.append('<clipPath id="%s"><rect x="%.1f" y="%.1f" width="%.1f" height="%.1f"/></clipPath>'
                   % (clip, bx + ml, by + mt, pw, ph))
        out.append('<g clip-path="url(#%s)">' % clip)
        for kind, a, b, color, width, dash, opacity in self.items:
            if kind == "line":
                pts = [(X(u), Y(v)) for u, v in zip(a, b) if math.isfinite(u) and math.isfinite(v)]
                if pts:
                    d = "M" + " L".join("%.2f,%.2f" % p for p in pts)
                    extra = ' stroke-dasharray="%s"' % dash if dash else ""
                    out.append('<path class="series" d="%s" fill="none" stroke="%s" stroke-width="%g" '
                               'stroke-opacity="%g"%s/>' % (d, color, width, opacity, extra))
            elif kind == "band":
                up = [(X(u), Y(h)) for u, h in zip(a, b[1]) if math.isfinite(u) and math.isfinite(h)]
                dn = [(X(u), Y(l)) for u, l in zip(a, b[0]) if math.isfinite(u) and math.isfinite(l)]
                if up and dn:
                    d = "M" + " L".join("%.2f,%.2f" % p for p in up + dn[::-1]) + " Z"
                    out.append('<path class="band" d="%s" fill="%s" fill-opacity="%g" stroke="none"/>'
                               % (d, color, opacity))
            elif kind == "bars":
                for i, v in enumerate(b):
                    if math.isfinite(v):
                        top, base = Y(max(v, 0.0)), Y(min(v, 0.0))
                        out.append('<rect class="bar" x="%.2f" y="%.2f" width="%.2f" height="%.2f" fill="%s"/>'
                                   % (X(i - 0.4), top, X(i + 0.4) - X(i - 0.4), base - top, color))
            elif kind == "hist":
                for i, c in enumerate(b):
                    out.append('<rect class="bar" x="%.2f" y="%.2f" width="%.2f" height="%.2f" fill="%s"/>'
                               % (X(a[i]), Y(c), X(a[i + 1]) - X(a[i]), Y(0) - Y(c), color))
        out.append("</g>")
        for kind, a, b, *_ in self.items:
            if kind == "bars":
                for i, lab in enumerate(a):
                    out.append('<text x="%.1f" y="%.1f" font-size="10" text-anchor="middle">%s</text>'
                               % (X(i), by + mt + ph + 26, escape(str(lab))))
        if self.title:
            out.append('<text x="%.1f" y="%.1f" font-size="12" font-weight="bold" text-anchor="middle">%s</text>'
                       % (bx + ml + pw / 2, by + mt - 8, escape(self.title)))
        if self.xlabel:
            out.append('<text x="%.1f" y="%.1f" font-size="11" text-anchor="middle">%s</text>'
                       % (bx + ml + pw / 2, by + bh - 6, escape(self.xlabel)))
        if self.ylabel:
            out.append('<text x="%.1f" y="%.1f" font-size="11" text-anchor="middle" '
                       'transform="rotate(-90 %.1f %.1f)">%s</text>'
                       % (bx + 12, by + mt + ph / 2, bx + 12, by + mt + ph / 2, escape(self.ylabel)))
        for i, (lab, color, kind) in enumerate(self.legend):
            lx, ly = bx + ml + 8, by + mt + 12 + 14 * i
            if kind == "line":
                out.append('<line x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" stroke="%s" stroke-width="2"/>'
                           % (lx, ly - 4, lx + 16, ly - 4, color))
            else:
                out.append('<rect x="%.1f" y="%.1f" width="16" height="8" fill="%s" fill-opacity="0.4"/>'
                           % (lx, ly - 8, color))
            out.append('<text x="%.1f" y="%.1f" font-size="10">%s</text>' % (lx + 20, ly, escape(lab)))
        out.append("</g>")
        return "\n".join(out)


class Figure:
    """An SVG document of ``width`` × ``height`` pixels holding a grid of panels."""

    def __init__(self, width=900, height=600, title=""):
        self.width, self.height, self.title = width, height, title
        self.axes = []

    def grid(self, rows, cols, titles=None, xlabels=None, ylabels=None, equal=None):
        """Create rows × cols panels (row-major) and return them as a list."""
        top = 28 if self.title else 0
        w, h = self.width / cols, (self.height - top) / rows
        made = []
        for r in range(rows):
            for c in range(cols):
                i = r * cols + c
                ax = Axes(c * w, top + r * h, w, h,
                          title=(titles or [""] * (rows * cols))[i],
                          xlabel=(xlabels or [""] * (rows * cols))[i],
                          ylabel=(ylabels or [""] * (rows * cols))[i],
                          equal=bool((equal or [False] * (rows * cols))[i]))
                self.axes.append(ax)
                made.append(ax)
        return made

    def to_svg(self):
        parts = ['<?xml version="1.0" encoding="UTF-8"?>',
                 '<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" viewBox="0 0 %d %d" '
                 'font-family="sans-serif">' % (self.width, self.height, self.width, self.height),
                 '<rect width="100%" height="100%" fill="white"/>']
        if self.title:
            parts.append('<text x="%.1f" y="19" font-size="14" font-weight="bold" text-anchor="middle">%s</text>'
                         % (self.width / 2, escape(self.title)))
        parts += [a.render() for a in self.axes]
        parts.append("</svg>")
        return "\n".join(parts) + "\n"

    def save(self, path):
        with open(path, "w", encoding="utf-8") as f:
            f.write(self.to_svg())

"""SVG output parses as XML and holds the series drawn (paths and points counted)."""

import os
import tempfile
import unittest
import xml.etree.ElementTree as ET

from tandem_client import Figure, plot_gpmp
from tandem_client.errors import InputError
from tandem_client.svg import nice_ticks

NS = "{http://www.w3.org/2000/svg}"


def _points(d):
    return d.count("L") + 1


class SvgFigure(unittest.TestCase):
    def test_lines_bands_and_bars_are_counted(self):
        fig = Figure(600, 400, title="t & <test>")
        a, b = fig.grid(1, 2, titles=["lines", "bars"])
        a.line([0, 1, 2, 3], [0, 1, 4, 9], label="square")
        a.line([0, 1, float("nan"), 3], [1, 1, 1, 1])
        a.band([0, 1, 2], [0, 0, 0], [1, 2, 3])
        b.bars(["x", "y", "z"], [0.2, 0.5, 0.3])
        root = ET.fromstring(fig.to_svg())
        series = [p for p in root.iter(NS + "path") if p.get("class") == "series"]
        bands = [p for p in root.iter(NS + "path") if p.get("class") == "band"]
        bars = [r for r in root.iter(NS + "rect") if r.get("class") == "bar"]
        self.assertEqual(len(series), 2)
        self.assertEqual([_points(p.get("d")) for p in series], [4, 3])  # the NaN point is skipped
        self.assertEqual(len(bands), 1)
        self.assertEqual(_points(bands[0].get("d")), 6)
        self.assertEqual(len(bars), 3)

    def test_nice_ticks_cover_the_range(self):
        t = nice_ticks(0.13, 0.92)
        self.assertLessEqual(t[0], 0.2)
        self.assertGreaterEqual(t[-1], 0.8)
        self.assertTrue(all(b > a for a, b in zip(t, t[1:])))


class PlotGpmp(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.gpmp = os.path.join(self.dir.name, "g.csv")
        with open(self.gpmp, "w") as f:
            f.write("phase,time_s,x_mean,x_lo95,x_hi95,x_sd_latent,x_vel_mean,x_vel_sd,"
                    "y_mean,y_lo95,y_hi95,y_sd_latent,y_vel_mean,y_vel_sd\n")
            for k in range(11):
                s = k / 10
                f.write("%g,%g,%g,%g,%g,0.1,1,0.1,%g,%g,%g,0.1,1,0.1\n" % (s, s, s, s - 1, s + 1, -s, -s - 1, -s + 1))
        self.demo = os.path.join(self.dir.name, "d.csv")
        with open(self.demo, "w") as f:
            f.write("t_s,x,y\n0,0,0\n0.5,0.4,-0.6\n1,1,-1\n")

    def tearDown(self):
        self.dir.cleanup()

    def test_plot_has_band_demos_and_mean_per_panel(self):
        out = os.path.join(self.dir.name, "g.svg")
        self.assertEqual(plot_gpmp(self.gpmp, out, [self.demo, self.demo]), 3)
        root = ET.parse(out).getroot()
        series = [p for p in root.iter(NS + "path") if p.get("class") == "series"]
        bands = [p for p in root.iter(NS + "path") if p.get("class") == "band"]
        self.assertEqual(len(bands), 2)                 # one per degree of freedom
        self.assertEqual(len(series), 3 * 3)            # 2 demos + mean, in 3 panels
        means = [p for p in series if p.get("stroke") == "#d62728"]
        self.assertEqual([_points(p.get("d")) for p in means], [11, 11, 11])

    def test_bad_inputs_raise_input_error(self):
        with self.assertRaises(InputError):
            plot_gpmp(os.path.join(self.dir.name, "missing.csv"), os.devnull)
        with self.assertRaises(InputError):
            plot_gpmp(self.demo, os.devnull)  # no <dof>_mean columns
        bad = os.path.join(self.dir.name, "bad.csv")
        with open(bad, "w") as f:
            f.write("phase,x_mean\n0,abc\n")
        with self.assertRaisesRegex(InputError, "bad.csv:2: column 'x_mean'"):
            plot_gpmp(bad, os.devnull)


if __name__ == "__main__":
    unittest.main()

"""Figures of a 'tandem evaluate' result: every trace, the warp curve and the recognition curve
are drawn from the JSON (series counted), and a file that is not such a result is refused."""

import json
import os
import tempfile
import unittest
import xml.etree.ElementTree as ET

from tandem_client.errors import InputError
from tandem_client.evalplots import plot_evaluation

NS = "{http://www.w3.org/2000/svg}"


def _metrics(rmse):
    return {"rmse": rmse, "max_jump": 0.1, "truth_max_jump": 0.07, "mean_sq_jerk": 1e-4,
            "truth_mean_sq_jerk": 1e-6, "coverage": 0.9, "nll": -3.0, "us_per_update_mean": 10.0}


def _result():
    t = [0.0, 1.0, 2.0, 3.0]
    trace = {"episode": "pair_41.csv", "stride": 5, "time": t, "truth": [[0, 1, 2, 3], [0, 0, 1, 1]],
             "human": [[0, 1, 2, 3]],
             "methods": {name: {"mean": [[0, 1, 2, 3], [0, 0, 1, 1]], "sd": [[0.1] * 4, [0.1] * 4]}
                         for name in ("tandem GP-ADF (phase estimated)", "iProMP (phase estimated)")}}
    rows = [{"part": "warp", "condition": "%gx" % v, "method": m, "speed": v, "metrics": _metrics(0.03 * v)}
            for v in (0.5, 1.0, 2.0) for m in ("tandem GP-ADF (phase estimated)", "iProMP (phase estimated)")]
    rec = [{"fraction": f, "demonstrations": 45,
            "tandem": {"argmax": 40, "decided_right": 38, "unknown": 7, "decided_wrong": 0},
            "iProMP": {"argmax": 35, "decided_right": 35, "unknown": 0, "decided_wrong": 10}} for f in (0.3, 1.0)]
    cut = [{"fraction": f, "tandem": {"rmse_whole": 0.1, "rmse_rest": 0.12},
            "iProMP": {"rmse_whole": 0.14, "rmse_rest": 0.16}} for f in (0.3, 0.5)]
    return {"rows": rows, "figures": {"letters_stride5": trace}, "recognition": rec, "maeda_observed_fraction": cut}


class EvaluationFigures(unittest.TestCase):
    def test_every_figure_is_drawn_with_its_series(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "evaluation.json")
            with open(path, "w", encoding="utf-8") as f:
                json.dump(_result(), f)
            written = plot_evaluation(path, os.path.join(d, "fig"))
            self.assertEqual(sorted(os.path.basename(p) for p in written),
                             ["letters_stride5.svg", "maeda_observed_fraction.svg", "maeda_recognition.svg",
                              "warp_rmse.svg"])
            root = ET.parse(os.path.join(d, "fig", "letters_stride5.svg")).getroot()
            series = [p for p in root.iter(NS + "path") if p.get("class") == "series"]
            bands = [p for p in root.iter(NS + "path") if p.get("class") == "band"]
            self.assertEqual(len(series), 2 * 3)  # per DoF: truth + 2 methods
            self.assertEqual(len(bands), 2 * 2)   # per DoF: one band per method
            root = ET.parse(os.path.join(d, "fig", "warp_rmse.svg")).getroot()
            self.assertEqual(len([p for p in root.iter(NS + "path") if p.get("class") == "series"]), 2)
            root = ET.parse(os.path.join(d, "fig", "maeda_recognition.svg")).getroot()
            self.assertEqual(len([p for p in root.iter(NS + "path") if p.get("class") == "series"]), 3)
            root = ET.parse(os.path.join(d, "fig", "maeda_observed_fraction.svg")).getroot()
            self.assertEqual(len([p for p in root.iter(NS + "path") if p.get("class") == "series"]), 4)

    def test_a_file_that_is_not_a_result_is_refused(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "x.json")
            with open(path, "w", encoding="utf-8") as f:
                json.dump({"rows": []}, f)
            with self.assertRaises(InputError):
                plot_evaluation(path, d)
            with self.assertRaises(InputError):
                plot_evaluation(os.path.join(d, "missing.json"), d)


if __name__ == "__main__":
    unittest.main()

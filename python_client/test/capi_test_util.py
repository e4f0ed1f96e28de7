"""Shared by the C API tests that need a trained model: the library next to the tandem binary,
and a small model trained once per test process by the CLI, with the settings of
test/CMakeLists.txt's c_api.model_fixture (plus --step-cost fixed: the same N on every machine)."""

import atexit
import csv
import math
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from test_daemon_interop import find_binary  # noqa: E402
from tandem_client import capi  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[2]
HANDOVER = REPO / "data" / "synthetic_handover"
MANIFEST = HANDOVER / "manifest.json"
TRAIN_ARGS = ["--max-points", "30", "--gpmp-grid", "30", "--restarts", "1", "--recognizer-window", "0.6",
              "--recognizer-relative", "--recognizer-min-progress", "0.8", "--recognizer-min-step", "0.01",
              "--step-cost", "fixed", "--no-progress"]

_tmp = []
_models = {}


def tandem_or_skip(test):
    tandem = find_binary("tandem")
    if not tandem:
        test.skipTest("tandem not built (build with colcon or set TANDEM_BIN)")
    return tandem


def library_or_skip(test):
    """libtandem: $TANDEM_LIB, else the one beside the tandem binary (so that the CLI and ctypes
    run the same build), else capi.load_library()'s search."""
    path = None
    tandem = find_binary("tandem")
    if not os.environ.get("TANDEM_LIB") and tandem:
        d = pathlib.Path(tandem).resolve().parent
        for c in (d / "libtandem.so", d.parent / "lib" / "libtandem.so"):
            if c.exists():
                path = str(c)
                break
    try:
        return capi.load_library(path)
    except capi.CApiError as e:
        test.skipTest("libtandem not built here: %s" % e)


def workdir():
    if not _tmp:
        _tmp.append(tempfile.mkdtemp(prefix="tandem_capi_test_"))
        atexit.register(shutil.rmtree, _tmp[0], True)
    return _tmp[0]


def trained_model(test, recognizer=True):
    """The path of the small hand-over model (trained on first use), or skip."""
    key = "model" if recognizer else "model_norec"
    if key not in _models:
        tandem = tandem_or_skip(test)
        if not MANIFEST.is_file():
            test.skipTest("%s is missing" % MANIFEST)
        out = os.path.join(workdir(), key + ".json")
        args = [tandem, "train", str(MANIFEST), "-o", out] + TRAIN_ARGS + ([] if recognizer else ["--no-recognizer"])
        r = subprocess.run(args, capture_output=True, text=True)
        if r.returncode != 0:
            raise AssertionError("tandem train failed (%d): %s" % (r.returncode, r.stderr[-2000:]))
        _models[key] = out
    return _models[key]


def read_csv(path):
    """(header, rows as lists of strings)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def resample(times, rows, period):
    """model::resample (src/model/sequence_filter.cpp) operation for operation: linear
    interpolation onto t_k = k·period, k = 0 … ⌊duration/period⌋ (times start at 0)."""
    n = len(times)
    duration = times[-1]
    K = int(math.floor(duration / period + 1e-9)) + 1
    out, j = [], 0
    for k in range(K):
        t = min(float(k) * period, duration)
        while j + 1 < n - 1 and times[j + 1] < t:
            j += 1
        if n == 1:
            out.append(list(rows[0]))
            continue
        a = min(j, n - 2)
        w = (t - times[a]) / (times[a + 1] - times[a])
        out.append([(1 - w) * x + w * y for x, y in zip(rows[a], rows[a + 1])])
    return out

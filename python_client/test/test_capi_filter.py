"""tandem_filter_* through ctypes gives the numbers of an independent pure-Python GP-ADF
(test/gpadf_reference.py, from math-spec §3, §5 in the (MM4) form, and §6), for delta and
absolute dynamics targets and, through tandem_filter_create_ex, for mixed per-output targets
with the phase advance and advanced inputs; bad arguments raise and keep the belief."""

import math
import random
import unittest

from gpadf_reference import ABSOLUTE, ADVANCE, DELTA, RefGp, gpadf_step, gpadf_step_targets
from tandem_client.capi import (TANDEM_TARGET_ABSOLUTE, TANDEM_TARGET_ADVANCE, TANDEM_TARGET_DELTA, CApiError,
                                CApiValueError, Filter, Gp, load_library)


def _lib_or_skip(test):
    try:
        return load_library()
    except CApiError as e:
        test.skipTest("libtandem not built here: %s" % e)


def _model(rng, n, d, e, ell, sf, sn):
    X = [[rng.gauss(0, 1) for _ in range(d)] for _ in range(n)]
    Y = [[0.5 * rng.gauss(0, 1) for _ in range(e)] for _ in range(n)]
    return X, Y, [list(ell)] * e, [sf] * e, [sn] * e


def _gp(lib, model):
    """The C API's GP of a _model() (which gives the hyper-parameters themselves, the C API their logs)."""
    X, Y, ell, sf, sn = model
    return Gp(lib, X, Y, [[math.log(v) for v in r] for r in ell], [math.log(v) for v in sf],
              [math.log(v) for v in sn])


class FilterMatchesReference(unittest.TestCase):
    def run_case(self, delta_targets):
        lib = _lib_or_skip(self)
        rng = random.Random(5)
        fm = _model(rng, 8, 2, 2, (1.1, 0.9), 0.8, 0.1)
        hm = _model(rng, 7, 2, 1, (1.3, 0.7), 1.0, 0.05)
        f, h = _gp(lib, fm), _gp(lib, hm)
        flt = Filter(lib, f, h, delta_targets=delta_targets)
        f.close()
        h.close()                                  # the filter holds copies
        rf, rh = RefGp(*fm), RefGp(*hm)
        m, P = [0.1, -0.2], [[0.2, 0.05], [0.05, 0.1]]
        flt.reset(m, P)
        worst = 0.0
        for k in range(6):
            pi, Sp = [0.3 * math.sin(k)], [[0.01 + 0.002 * k]]
            mc, Pc = flt.step(pi, Sp)
            m, P = gpadf_step(rf, rh, m, P, pi, Sp, delta_targets)
            for a, b in zip(mc + sum(Pc, []), m + sum(P, [])):
                self.assertAlmostEqual(a, b, delta=1e-10 * max(1.0, abs(b)))
                worst = max(worst, abs(a - b))
        print("filter (%s targets): 6 steps, max |C API - reference| = %.2e; m = %s"
              % ("delta" if delta_targets else "absolute", worst, ["%.6f" % v for v in m]))
        flt.close()

    def test_delta_targets(self):
        self.run_case(True)

    def test_absolute_targets(self):
        self.run_case(False)

    def test_gp_moments_match_the_reference(self):
        lib = _lib_or_skip(self)
        rng = random.Random(9)
        model = _model(rng, 6, 2, 2, (0.8, 1.4), 0.9, 0.1)
        gp, ref = _gp(lib, model), RefGp(*model)
        mu, S = [0.2, -0.1], [[0.3, 0.1], [0.1, 0.2]]
        for noise in (True, False):
            M, V, C = gp.moments(mu, S, noise)
            Mr, Vr, Cr = ref.moments(mu, S, noise)
            for a, b in zip(M + sum(V, []) + sum(C, []), Mr + sum(Vr, []) + sum(Cr, [])):
                self.assertAlmostEqual(a, b, delta=1e-10)
        mean, var = gp.predict(mu)
        mr, vr = ref.predict(mu)
        for a, b in zip(mean + var, mr + vr):
            self.assertAlmostEqual(a, b, delta=1e-11)

    def test_bad_arguments_raise_and_keep_the_belief(self):
        lib = _lib_or_skip(self)
        rng = random.Random(1)
        f = _gp(lib, _model(rng, 5, 2, 2, (1.0, 1.0), 1.0, 0.1))
        h = _gp(lib, _model(rng, 5, 2, 1, (1.0, 1.0), 1.0, 0.1))
        with self.assertRaises(CApiError):
            Filter(lib, h, f)                      # h (2 -> 1) cannot be the dynamics
        flt = Filter(lib, f, h, delta_targets=True)
        flt.reset([0.0, 0.0], [[0.1, 0.0], [0.0, 0.1]])
        with self.assertRaisesRegex(CApiError, "PSD|positive|symmetric"):
            flt.reset([0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]])
        with self.assertRaises(CApiError):
            flt.step([float("nan")], [[0.01]])
        a = flt.step([0.1], [[0.01]])
        flt2 = Filter(lib, f, h, delta_targets=True)
        flt2.reset([0.0, 0.0], [[0.1, 0.0], [0.0, 0.1]])
        self.assertEqual(flt2.step([0.1], [[0.01]]), a)   # the failed calls changed nothing


class FilterTargets(unittest.TestCase):
    """tandem_filter_create_ex: one target convention per output of f."""

    def run_case(self, lib, D, targets, advanced_inputs=False, seed=5, steps=5):
        rng = random.Random(seed)
        fm = _model(rng, 8, D, D, [1.1 + 0.1 * i for i in range(D)], 0.8, 0.1)
        hm = _model(rng, 7, D, 1, [1.3 - 0.2 * i for i in range(D)], 1.0, 0.05)
        f, h = _gp(lib, fm), _gp(lib, hm)
        flt = Filter(lib, f, h, targets=targets, advanced_inputs=advanced_inputs)
        rf, rh = RefGp(*fm), RefGp(*hm)
        m = [0.1 * (i + 1) * (-1) ** i for i in range(D)]
        P = [[(0.2 if i == j else 0.03) for j in range(D)] for i in range(D)]
        flt.reset(m, P)
        worst, out = 0.0, []
        for k in range(steps):
            pi, Sp = [0.3 * math.sin(k)], [[0.01 + 0.002 * k]]
            mc, Pc = flt.step(pi, Sp)
            out.append((mc, Pc))
            m, P = gpadf_step_targets(rf, rh, m, P, pi, Sp, targets, advanced_inputs)
            for a, b in zip(mc + sum(Pc, []), m + sum(P, [])):
                self.assertAlmostEqual(a, b, delta=1e-10 * max(1.0, abs(b)), msg="%s %s" % (targets, advanced_inputs))
                worst = max(worst, abs(a - b))
        print("filter_create_ex %s%s: %d steps, max |C API - reference| = %.2e"
              % (targets, " advanced inputs" if advanced_inputs else "", steps, worst))
        return out

    def test_mixed_targets_match_the_reference(self):
        lib = _lib_or_skip(self)
        for targets, adv in (([ABSOLUTE, DELTA], False), ([DELTA, ABSOLUTE], False), ([ADVANCE, DELTA], False),
                             ([ADVANCE, DELTA], True), ([ADVANCE, DELTA, ABSOLUTE], True),
                             ([DELTA, ADVANCE, DELTA], False)):
            with self.subTest(targets=targets, advanced_inputs=adv):
                self.run_case(lib, len(targets), targets, adv)

    def test_uniform_targets_are_create(self):
        lib = _lib_or_skip(self)
        for delta, code in ((True, TANDEM_TARGET_DELTA), (False, TANDEM_TARGET_ABSOLUTE)):
            rng = random.Random(3)
            f = _gp(lib, _model(rng, 6, 2, 2, (1.0, 0.9), 0.8, 0.1))
            h = _gp(lib, _model(rng, 6, 2, 1, (1.2, 0.8), 1.0, 0.05))
            a = Filter(lib, f, h, delta_targets=delta)
            b = Filter(lib, f, h, targets=[code, code])
            c = Filter(lib, f, h, targets=["delta" if delta else "absolute"] * 2)
            for flt in (a, b, c):
                flt.reset([0.1, -0.1], [[0.1, 0.01], [0.01, 0.2]])
            for k in range(4):
                ma, Pa = a.step([0.2 * k], [[0.01]])
                for flt in (b, c):
                    mb, Pb = flt.step([0.2 * k], [[0.01]])
                    for x, y in zip(ma + sum(Pa, []), mb + sum(Pb, [])):
                        self.assertAlmostEqual(x, y, delta=1e-13 * max(1.0, abs(x)))

    def test_bad_targets_raise(self):
        lib = _lib_or_skip(self)
        rng = random.Random(2)
        f = _gp(lib, _model(rng, 5, 2, 2, (1.0, 1.0), 1.0, 0.1))
        h = _gp(lib, _model(rng, 5, 2, 1, (1.0, 1.0), 1.0, 0.1))
        for targets, adv in (([DELTA, ADVANCE], False),       # not for the last component
                             ([DELTA, DELTA], True),          # advanced inputs need an advance output
                             ([DELTA, 7], False), ([DELTA, -1], False)):
            with self.subTest(targets=targets, advanced_inputs=adv):
                with self.assertRaises(CApiError) as e:
                    Filter(lib, f, h, targets=targets, advanced_inputs=adv)
                self.assertEqual(e.exception.status, -1)
                self.assertNotIsInstance(e.exception, CApiValueError)   # the library's answer
        with self.assertRaises(CApiError):
            Filter(lib, f, h, advanced_inputs=True)                    # every output delta: no advance
        for bad in ([DELTA], [DELTA] * 3, ["delta", "sideways"]):
            with self.assertRaises(ValueError):                        # before the call
                Filter(lib, f, h, targets=bad)
        with self.assertRaises(CApiValueError):
            Filter(lib, f, h, delta_targets=True, targets=[DELTA, DELTA])
        self.assertEqual((TANDEM_TARGET_DELTA, TANDEM_TARGET_ABSOLUTE, TANDEM_TARGET_ADVANCE), (DELTA, ABSOLUTE, ADVANCE))


if __name__ == "__main__":
    unittest.main()


class PredictCommand(unittest.TestCase):
    def test_predict_prints_the_closed_form_two_point_gp(self):
        import os
        import subprocess
        import sys
        import tempfile
        lib = _lib_or_skip(self)
        del lib
        with tempfile.TemporaryDirectory() as d:
            csv = os.path.join(d, "train.csv")
            with open(csv, "w") as f:
                f.write("t,y\n0,1\n1,-1\n")
            r = subprocess.run([sys.executable, "-m", "tandem_client", "predict", csv, "--inputs", "t", "--outputs", "y",
                                "--ell", "1", "--sf", "1", "--sn", "0.1", "--at", "0.5", "--at", "0"],
                               capture_output=True, text=True, cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
            self.assertEqual(r.returncode, 0, r.stderr)
            lines = r.stdout.splitlines()
            self.assertEqual(lines[0], "t,y_mean,y_sd")
            k, a, ks = math.exp(-0.5), 1.01, math.exp(-0.125)
            det = a * a - k * k
            beta = ((a + k) / det, (-a - k) / det)
            mean = ks * sum(beta)
            var = 1.0 - ks * ks * (2 * a - 2 * k) / det
            t, m, sd = [float(v) for v in lines[1].split(",")]
            self.assertEqual(t, 0.5)
            self.assertAlmostEqual(m, mean, places=9)
            self.assertAlmostEqual(sd, math.sqrt(var + 0.01), places=9)
            t, m, sd = [float(v) for v in lines[2].split(",")]
            self.assertAlmostEqual(m, beta[0] * 1.0 + beta[1] * k, places=9)

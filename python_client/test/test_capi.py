"""The C API through ctypes gives the numbers of the closed-form GP (the same case as the C99
test and the C++ API)."""

import math
import unittest

from tandem_client.capi import CApiError, Gp, load_library


def _lib_or_skip(test):
    try:
        return load_library()
    except CApiError as e:
        test.skipTest("libtandem not built here: %s" % e)


class CApi(unittest.TestCase):
    def test_two_point_gp_matches_closed_form(self):
        lib = _lib_or_skip(self)
        gp = Gp(lib, [[0.0], [1.0]], [[1.0], [-1.0]], [[0.0]], [0.0], [math.log(0.1)])
        k, a, ks = math.exp(-0.5), 1.01, math.exp(-0.125)
        det = a * a - k * k
        beta = ((a * 1 - k * -1) / det, (a * -1 - k * 1) / det)
        mean, var = gp.predict([0.5])
        self.assertAlmostEqual(mean[0], ks * sum(beta), places=12)
        self.assertAlmostEqual(var[0], 1.0 - ks * ks * (2 * a - 2 * k) / det, places=12)
        M, V, C = gp.moments([0.5], [[0.0]])
        self.assertAlmostEqual(M[0], mean[0], places=12)
        self.assertAlmostEqual(V[0][0], var[0] + 0.01, places=12)
        self.assertAlmostEqual(C[0][0], 0.0, places=14)
        gp.close()

    def test_bad_arguments_raise_with_the_library_message(self):
        lib = _lib_or_skip(self)
        with self.assertRaisesRegex(CApiError, "NaN or Inf"):
            Gp(lib, [[0.0], [1.0]], [[1.0], [float("nan")]], [[0.0]], [0.0], [-2.0])
        gp = Gp(lib, [[0.0], [1.0]], [[1.0], [-1.0]], [[0.0]], [0.0], [-2.0])
        with self.assertRaisesRegex(CApiError, "NaN"):
            gp.predict([float("nan")])


if __name__ == "__main__":
    unittest.main()

"""tandem's C API (include/tandem/tandem.h) through ctypes, standard library only.

>>> lib = load_library()                      # libtandem.so: $TANDEM_LIB, the colcon install, or the loader path
>>> gp = Gp(lib, X, Y, log_ell, log_sf, log_sn)   # row-major nested lists
>>> mean, var = gp.predict([0.5])
>>> flt = Filter(lib, f_gp, h_gp, delta_targets=True)   # GP-ADF (math-spec §6), copies f and h
>>> flt.reset(m0, P0)
>>> m, P = flt.step(pi, Sigma_pi)
"""

import ctypes
import ctypes.util
import os
import pathlib

from .errors import TandemClientError

TANDEM_GATED = 1  # tandem_filter_step: the observation was gated as a glitch (include/tandem/tandem.h)


class CApiError(TandemClientError):
    """A tandem C API call returned a non-zero status; ``status`` holds it."""

    def __init__(self, status, message):
        super().__init__("status %d: %s" % (status, message))
        self.status = status


def _candidates():
    env = os.environ.get("TANDEM_LIB")
    if env:
        yield pathlib.Path(env)
    here = pathlib.Path(__file__).resolve()
    for parent in here.parents:
        for rel in ("install/tandem/lib/libtandem.so", "build/tandem/libtandem.so"):
            yield parent / rel
    found = ctypes.util.find_library("tandem")
    if found:
        yield pathlib.Path(found)


def load_library(path=None):
    """Load libtandem and declare the C API's signatures. Raises CApiError when not found."""
    paths = [pathlib.Path(path)] if path else list(_candidates())
    for p in paths:
        if p.name.startswith("libtandem") and (p.exists() or not p.is_absolute()):
            try:
                lib = ctypes.CDLL(str(p))
            except OSError:
                continue
            _declare(lib)
            return lib
    raise CApiError(-3, "libtandem.so not found (set TANDEM_LIB or build with scripts/build.sh)")


def _declare(lib):
    d, i, p = ctypes.POINTER(ctypes.c_double), ctypes.c_int, ctypes.c_void_p
    lib.tandem_last_error.restype = ctypes.c_char_p
    lib.tandem_version.restype = ctypes.c_char_p
    lib.tandem_gp_create.argtypes = [i, i, i, d, d, d, d, d, d, ctypes.POINTER(p)]
    lib.tandem_gp_create.restype = i
    lib.tandem_gp_destroy.argtypes = [p]
    lib.tandem_gp_destroy.restype = None
    lib.tandem_gp_predict.argtypes = [p, d, d, d]
    lib.tandem_gp_predict.restype = i
    lib.tandem_gp_moments.argtypes = [p, d, d, i, d, d, d]
    lib.tandem_gp_moments.restype = i
    lib.tandem_gp_dims.argtypes = [p, ctypes.POINTER(i), ctypes.POINTER(i), ctypes.POINTER(i)]
    lib.tandem_gp_dims.restype = i
    lib.tandem_filter_create.argtypes = [p, p, i, ctypes.POINTER(p)]
    lib.tandem_filter_create.restype = i
    lib.tandem_filter_reset.argtypes = [p, d, d]
    lib.tandem_filter_reset.restype = i
    lib.tandem_filter_step.argtypes = [p, d, d, d, d]
    lib.tandem_filter_step.restype = i
    lib.tandem_filter_set_gate.argtypes = [p, ctypes.c_double, ctypes.c_long]
    lib.tandem_filter_set_gate.restype = i
    lib.tandem_filter_gate_counts.argtypes = [p, ctypes.POINTER(ctypes.c_long), ctypes.POINTER(ctypes.c_long)]
    lib.tandem_filter_gate_counts.restype = i
    lib.tandem_filter_destroy.argtypes = [p]
    lib.tandem_filter_destroy.restype = None


def _flat(rows, n_rows, n_cols, name):
    vals = [float(v) for r in rows for v in (r if isinstance(r, (list, tuple)) else [r])]
    if len(vals) != n_rows * n_cols:
        raise TandemClientError("%s: expected %d×%d values, got %d" % (name, n_rows, n_cols, len(vals)))
    return (ctypes.c_double * len(vals))(*vals)


class Gp:
    """A tandem GP regression model (tandem_gp) owned by Python."""

    def __init__(self, lib, X, Y, log_ell, log_sf, log_sn, mean=None):
        self._lib = lib
        n, dim = len(X), len(X[0]) if isinstance(X[0], (list, tuple)) else 1
        e = len(Y[0]) if isinstance(Y[0], (list, tuple)) else 1
        self.n, self.d, self.e = n, dim, e
        handle = ctypes.c_void_p()
        st = lib.tandem_gp_create(n, dim, e, _flat(X, n, dim, "X"), _flat(Y, n, e, "Y"),
                                  _flat(mean, e, 1, "mean") if mean is not None else None,
                                  _flat(log_ell, e, dim, "log_ell"), _flat(log_sf, e, 1, "log_sf"),
                                  _flat(log_sn, e, 1, "log_sn"), ctypes.byref(handle))
        if st != 0:
            raise CApiError(st, lib.tandem_last_error().decode())
        self._h = handle

    def predict(self, x):
        """Posterior mean and latent variance (lists of length e) at input x (length d)."""
        m, v = (ctypes.c_double * self.e)(), (ctypes.c_double * self.e)()
        st = self._lib.tandem_gp_predict(self._h, _flat(x, self.d, 1, "x"), m, v)
        if st != 0:
            raise CApiError(st, self._lib.tandem_last_error().decode())
        return list(m), list(v)

    def moments(self, mu, Sigma, with_noise=True):
        """Exact moments at x ~ N(mu, Sigma): mean (e), covariance (e×e) and Cov[x, g(x)]
        (d×e), as nested lists."""
        e, d = self.e, self.d
        M, V, C = (ctypes.c_double * e)(), (ctypes.c_double * (e * e))(), (ctypes.c_double * (d * e))()
        st = self._lib.tandem_gp_moments(self._h, _flat(mu, d, 1, "mu"), _flat(Sigma, d, d, "Sigma"),
                                         1 if with_noise else 0, M, V, C)
        if st != 0:
            raise CApiError(st, self._lib.tandem_last_error().decode())
        return list(M), [list(V[r * e:(r + 1) * e]) for r in range(e)], [list(C[r * e:(r + 1) * e]) for r in range(d)]

    def close(self):
        if getattr(self, "_h", None):
            self._lib.tandem_gp_destroy(self._h)
            self._h = None

    def __del__(self):
        self.close()



def _matrix(buf, rows, cols):
    return [list(buf[r * cols:(r + 1) * cols]) for r in range(rows)]


class Filter:
    """A tandem GP-ADF filter (tandem_filter) owned by Python: dynamics GP ``f`` (D → D) and
    measurement GP ``h`` (D → F); both are copied, so they may be closed afterwards.

    ``delta_targets``: f predicts the increment ξ_k − ξ_{k−1} (math-spec P2) instead of the next
    state (P1). The belief starts at m = 0, P = I."""

    def __init__(self, lib, f, h, delta_targets=False):
        self._lib = lib
        handle = ctypes.c_void_p()
        st = lib.tandem_filter_create(f._h, h._h, 1 if delta_targets else 0, ctypes.byref(handle))
        if st != 0:
            raise CApiError(st, lib.tandem_last_error().decode())
        self._h = handle
        self.D, self.F = f.d, h.e

    def reset(self, m0, P0):
        """Set the belief to m0 (length D) and P0 (D×D, symmetric PSD)."""
        st = self._lib.tandem_filter_reset(self._h, _flat(m0, self.D, 1, "m0"), _flat(P0, self.D, self.D, "P0"))
        if st != 0:
            raise CApiError(st, self._lib.tandem_last_error().decode())

    def step(self, pi, Sigma_pi):
        """One predict + update on observation ``pi`` (length F) with its covariance
        ``Sigma_pi`` (F×F). Returns the new belief ``(m, P)`` as lists; on a numerical failure
        raises :class:`CApiError` and the filter keeps its belief. An observation the innovation
        gate turned away (TANDEM_GATED) is not an error: the belief returned is the prediction,
        and :attr:`gated` counts it."""
        D = self.D
        m, P = (ctypes.c_double * D)(), (ctypes.c_double * (D * D))()
        st = self._lib.tandem_filter_step(self._h, _flat(pi, self.F, 1, "pi"),
                                          _flat(Sigma_pi, self.F, self.F, "Sigma_pi"), m, P)
        if st not in (0, TANDEM_GATED):
            raise CApiError(st, self._lib.tandem_last_error().decode())
        return list(m), _matrix(P, D, D)

    def set_gate(self, false_alarm, reacquire_steps):
        """The innovation gate: false-alarm rate in [0, 0.5] (0: off) and the steps without an
        accepted observation after which it opens (0: never)."""
        st = self._lib.tandem_filter_set_gate(self._h, float(false_alarm), int(reacquire_steps))
        if st != 0:
            raise CApiError(st, self._lib.tandem_last_error().decode())

    @property
    def gated(self):
        """Observations the gate turned away, and re-acquisitions, as a pair."""
        g, r = ctypes.c_long(), ctypes.c_long()
        self._lib.tandem_filter_gate_counts(self._h, ctypes.byref(g), ctypes.byref(r))
        return g.value, r.value

    def close(self):
        if getattr(self, "_h", None):
            self._lib.tandem_filter_destroy(self._h)
            self._h = None

    def __del__(self):
        self.close()

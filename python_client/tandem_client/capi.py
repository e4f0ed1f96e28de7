"""tandem's C API (include/tandem/tandem.h) through ctypes, standard library only.

Every function of the header is declared here (``_SIGNATURES``, checked against the header by
test/test_capi_header.py) and called by one of the classes below.

>>> lib = load_library()                      # libtandem.so: $TANDEM_LIB, the colcon install/build, or the loader path
>>> gp = Gp(lib, X, Y, log_ell, log_sf, log_sn)   # row-major nested lists
>>> mean, var = gp.predict([0.5])
>>> flt = Filter(lib, f_gp, h_gp, delta_targets=True)   # GP-ADF (math-spec §6), copies f and h
>>> flt = Filter(lib, f_gp, h_gp, targets=["advance", "delta"], advanced_inputs=True)  # per output
>>> flt.reset(m0, P0)
>>> m, P = flt.step(pi, Sigma_pi)
>>> with Model.load("model.json", lib) as model:  # a `tandem train` file
...     model.dims, model.joints, model.period, model.task_labels, model.state_names
...     probs, normalised, progress, decision = model.recognize(window)   # n×F rows
...     tr = model.tracker("handover_low")       # tandemd's filter on the model's clock
...     rec = model.recognizer()                 # the online task recognizer
>>> info = tr.observe(t, pi, Sigma_pi)          # StepInfo; info.status OK, GATED or STALE
>>> mean, sd = tr.command(t)                     # the J driven joints at time t
>>> means, sds = tr.preview(10)                  # the next 10 steps, k×J, belief unchanged
>>> step, t_b, predicted, m, P = tr.belief()
>>> probs, progress, decision = rec.observe(pi)

A negative status raises :class:`CApiError` with ``tandem_last_error()``'s text; an argument of
the wrong length raises :class:`CApiValueError` (a ``CApiError`` and a ``ValueError``) before
any call. Handles are not thread-safe (one per thread), as in C.
"""

import collections
import ctypes
import ctypes.util
import os
import pathlib

from .errors import TandemClientError

# enum tandem_status
TANDEM_OK = 0
TANDEM_GATED = 1   # a step whose observation was gated as a glitch (no update)
TANDEM_STALE = 2   # tandem_tracker_observe: that step can no longer be observed; nothing changed
TANDEM_E_INVALID_ARGUMENT = -1
TANDEM_E_NUMERICAL = -2
TANDEM_E_IO = -3
TANDEM_E_INTERNAL = -4
# enum tandem_target
TANDEM_TARGET_DELTA = 0
TANDEM_TARGET_ABSOLUTE = 1
TANDEM_TARGET_ADVANCE = 2
# #defines
TANDEM_PREVIEW_MAX = 256
TANDEM_MAX_GAP_STEPS = 256  # the longest gap (steps after the belief) observe/predict/command cross
TANDEM_ABI_VERSION = 5
ABI_VERSION = TANDEM_ABI_VERSION   # the interface this module is written for (checked at load)

STATUS_NAMES = {TANDEM_OK: "ok", TANDEM_GATED: "gated", TANDEM_STALE: "stale",
                TANDEM_E_INVALID_ARGUMENT: "invalid argument", TANDEM_E_NUMERICAL: "numerical",
                TANDEM_E_IO: "io", TANDEM_E_INTERNAL: "internal"}
TARGET_CODES = {"delta": TANDEM_TARGET_DELTA, "absolute": TANDEM_TARGET_ABSOLUTE,
                "advance": TANDEM_TARGET_ADVANCE}


class CApiError(TandemClientError):
    """A tandem C API call returned a negative status; ``status`` holds it (``TANDEM_E_*``).
    For a failed tracker step, ``info`` holds the :class:`StepInfo` the library wrote (else None)."""

    def __init__(self, status, message, info=None):
        super().__init__("status %d: %s" % (status, message))
        self.status = status
        self.message = message
        self.info = info


class CApiValueError(CApiError, ValueError):
    """An argument that cannot be turned into the C call's buffers (a wrong length, a bad target
    name): raised before the call, with status TANDEM_E_INVALID_ARGUMENT."""

    def __init__(self, message):
        super().__init__(TANDEM_E_INVALID_ARGUMENT, message)


class StepInfoStruct(ctypes.Structure):
    """struct tandem_step_info, field for field."""
    _fields_ = [("status", ctypes.c_int), ("code", ctypes.c_int), ("step", ctypes.c_long),
                ("predicted", ctypes.c_int), ("started", ctypes.c_int), ("out_of_support", ctypes.c_int),
                ("log_likelihood", ctypes.c_double), ("nis", ctypes.c_double),
                ("gate_threshold", ctypes.c_double), ("inflation", ctypes.c_double),
                ("jitter", ctypes.c_double)]


class TrackerCountsStruct(ctypes.Structure):
    """struct tandem_tracker_counts, field for field."""
    _fields_ = [("updates", ctypes.c_long), ("predictions", ctypes.c_long), ("gated", ctypes.c_long),
                ("reacquisitions", ctypes.c_long), ("stale", ctypes.c_long), ("failures", ctypes.c_long)]


_StepInfoBase = collections.namedtuple("_StepInfoBase", [name for name, _ in StepInfoStruct._fields_])


class StepInfo(_StepInfoBase):
    """What one tracker step did (struct tandem_step_info): ``status`` (TANDEM_OK, TANDEM_GATED
    or TANDEM_STALE), ``code`` (the filter's step code: 0 ok … 6 stale, 7 gated), ``step``,
    ``predicted``, ``started``, ``out_of_support`` (bools), ``log_likelihood``, ``nis``,
    ``gate_threshold``, ``inflation``, ``jitter``."""
    __slots__ = ()

    @classmethod
    def from_struct(cls, s):
        return cls(s.status, s.code, s.step, bool(s.predicted), bool(s.started), bool(s.out_of_support),
                   s.log_likelihood, s.nis, s.gate_threshold, s.inflation, s.jitter)

    @property
    def ok(self):
        return self.status == TANDEM_OK

    @property
    def gated(self):
        return self.status == TANDEM_GATED

    @property
    def stale(self):
        return self.status == TANDEM_STALE


_D = ctypes.POINTER(ctypes.c_double)
_I, _IP = ctypes.c_int, ctypes.POINTER(ctypes.c_int)
_L, _LP = ctypes.c_long, ctypes.POINTER(ctypes.c_long)
_F = ctypes.c_double
_H, _HP = ctypes.c_void_p, ctypes.POINTER(ctypes.c_void_p)   # opaque handles, handle outputs
_S = ctypes.c_char_p
_INFO = ctypes.POINTER(StepInfoStruct)
_COUNTS = ctypes.POINTER(TrackerCountsStruct)

# name: (restype, argtypes), in the header's order; every function of tandem.h.
_SIGNATURES = {
    "tandem_last_error": (_S, []),
    "tandem_version": (_S, []),
    "tandem_abi_version": (_I, []),
    "tandem_gp_create": (_I, [_I, _I, _I, _D, _D, _D, _D, _D, _D, _HP]),
    "tandem_gp_destroy": (None, [_H]),
    "tandem_gp_dims": (_I, [_H, _IP, _IP, _IP]),
    "tandem_gp_predict": (_I, [_H, _D, _D, _D]),
    "tandem_gp_moments": (_I, [_H, _D, _D, _I, _D, _D, _D]),
    "tandem_filter_create": (_I, [_H, _H, _I, _HP]),
    "tandem_filter_create_ex": (_I, [_H, _H, _IP, _I, _HP]),
    "tandem_filter_reset": (_I, [_H, _D, _D]),
    "tandem_filter_step": (_I, [_H, _D, _D, _D, _D]),
    "tandem_filter_set_gate": (_I, [_H, _F, _L]),
    "tandem_filter_gate_counts": (_I, [_H, _LP, _LP]),
    "tandem_filter_destroy": (None, [_H]),
    "tandem_model_load": (_I, [_S, _HP]),
    "tandem_model_dims": (_I, [_H, _IP, _IP, _IP]),
    "tandem_model_task_label": (_S, [_H, _I]),
    "tandem_model_joints": (_I, [_H, _IP, _D]),
    "tandem_model_state_name": (_S, [_H, _I]),
    "tandem_model_obs_name": (_S, [_H, _I]),
    "tandem_model_joint_name": (_S, [_H, _I]),
    "tandem_model_filter": (_I, [_H, _S, _HP]),
    "tandem_model_destroy": (None, [_H]),
    "tandem_model_has_recognizer": (_I, [_H, _IP]),
    "tandem_model_recognize": (_I, [_H, _D, _I, _D, _IP]),
    "tandem_model_recognize_ex": (_I, [_H, _D, _I, _D, _D, _D, _IP]),
    "tandem_model_recognize_novelty": (_I, [_H, _D, _I, ctypes.c_double, _IP, _D]),
    "tandem_tracker_create": (_I, [_H, _S, _HP]),
    "tandem_tracker_destroy": (None, [_H]),
    "tandem_tracker_dims": (_I, [_H, _IP, _IP, _IP, _D]),
    "tandem_tracker_task": (_S, [_H]),
    "tandem_tracker_restart": (_I, [_H]),
    "tandem_tracker_observe": (_I, [_H, _F, _D, _D, _INFO]),
    "tandem_tracker_predict": (_I, [_H, _F, _INFO]),
    "tandem_tracker_prepare": (_I, [_H]),
    "tandem_tracker_update": (_I, [_H, _D, _D, _INFO]),
    "tandem_tracker_command": (_I, [_H, _F, _D, _D]),
    "tandem_tracker_preview": (_I, [_H, _I, _D, _D]),
    "tandem_tracker_belief": (_I, [_H, _LP, _D, _IP, _D, _D]),
    "tandem_tracker_set_gate": (_I, [_H, _F, _F]),
    "tandem_tracker_counts_get": (_I, [_H, _COUNTS]),
    "tandem_tracker_gate_counts": (_I, [_H, _LP, _LP]),
    "tandem_tracker_modes": (_I, [_H, _IP, _D, _I]),
    "tandem_recognizer_create": (_I, [_H, _HP]),
    "tandem_recognizer_destroy": (None, [_H]),
    "tandem_recognizer_reset": (_I, [_H]),
    "tandem_recognizer_observe": (_I, [_H, _D, _D, _D, _IP]),
}


def _candidates():
    """(path, explicit): $TANDEM_LIB (explicit), then the colcon install and build trees above
    this file, then the loader's search path."""
    env = os.environ.get("TANDEM_LIB")
    if env:
        yield pathlib.Path(env), True
    here = pathlib.Path(__file__).resolve()
    for parent in here.parents:
        for rel in ("install/tandem/lib/libtandem.so", "build/tandem/libtandem.so"):
            yield parent / rel, False
    found = ctypes.util.find_library("tandem")
    if found:
        yield pathlib.Path(found), False


def _abi_problem(lib, where):
    """None when ``lib`` implements ABI_VERSION, else why not."""
    fn = getattr(lib, "tandem_abi_version", None)
    if fn is None:
        return ("%s has no tandem_abi_version (C API ABI 1, older than this client's ABI %d): "
                "rebuild libtandem or point TANDEM_LIB at a current build" % (where, ABI_VERSION))
    fn.argtypes, fn.restype = [], ctypes.c_int
    abi = fn()
    if abi != ABI_VERSION:
        return ("%s implements C API ABI %d, this client (tandem_client.capi) is written for ABI %d: "
                "use the matching libtandem or tandem_client" % (where, abi, ABI_VERSION))
    return None


_LOADED = {}


def load_library(path=None):
    """Load libtandem, check ``tandem_abi_version() == ABI_VERSION`` and declare every function
    of the C API. ``path`` (or $TANDEM_LIB) is taken as given; otherwise the colcon install and
    build trees above this package and the loader path are tried, skipping libraries of another
    ABI. Raises CApiError when none fits (the message says why)."""
    cands = [(pathlib.Path(path), True)] if path else list(_candidates())
    problems = []
    for p, explicit in cands:
        if not (p.name.startswith("libtandem") and (p.exists() or not p.is_absolute())):
            continue
        key = str(p.resolve()) if p.exists() else str(p)
        if key in _LOADED:
            return _LOADED[key]
        try:
            lib = ctypes.CDLL(str(p))
        except OSError as e:
            problems.append("%s: %s" % (p, e))
            continue
        bad = _abi_problem(lib, str(p))
        if bad:
            if explicit:
                raise CApiError(TANDEM_E_IO, bad)
            problems.append(bad)
            continue
        _declare(lib, str(p))
        _LOADED[key] = lib
        return lib
    raise CApiError(TANDEM_E_IO, "; ".join(problems) if problems else
                    "libtandem.so not found (set TANDEM_LIB or build with scripts/build.sh)")


def _declare(lib, where="libtandem"):
    for name, (restype, argtypes) in _SIGNATURES.items():
        fn = getattr(lib, name, None)
        if fn is None:
            raise CApiError(TANDEM_E_IO, "%s reports ABI %d but lacks %s" % (where, ABI_VERSION, name))
        fn.argtypes, fn.restype = argtypes, restype


def version(lib):
    """tandem_version(): the library's "MAJOR.MINOR.PATCH"."""
    return lib.tandem_version().decode()


def abi_version(lib):
    """tandem_abi_version(): the interface version of the loaded library."""
    return lib.tandem_abi_version()


def last_error(lib):
    """tandem_last_error(): the message of the last failed call on this thread ("" if none)."""
    return (lib.tandem_last_error() or b"").decode("utf-8", "replace")


def _check(lib, st, info=None):
    """``st`` when it is not negative; else CApiError with the library's message."""
    if st < 0:
        raise CApiError(st, last_error(lib), info)
    return st


def _string(lib, s):
    """A char* result; NULL raises CApiError with the library's message."""
    if s is None:
        raise CApiError(TANDEM_E_INVALID_ARGUMENT, last_error(lib) or "NULL result")
    return s.decode("utf-8", "replace")


def _values(x):
    """Numbers of a scalar, a sequence or a sequence of rows, flattened row by row."""
    if isinstance(x, (str, bytes)):
        raise CApiValueError("expected numbers, got %r" % (x,))
    if not hasattr(x, "__iter__"):
        return [float(x)]
    out = []
    for r in x:
        if hasattr(r, "__iter__") and not isinstance(r, (str, bytes)):
            out.extend(float(v) for v in r)
        else:
            out.append(float(r))
    return out


def _flat(rows, n_rows, n_cols, name):
    vals = _values(rows)
    if len(vals) != n_rows * n_cols:
        raise CApiValueError("%s: expected %d×%d values, got %d" % (name, n_rows, n_cols, len(vals)))
    return (ctypes.c_double * len(vals))(*vals)


def _zeros(n):
    return (ctypes.c_double * max(int(n), 1))()


def _matrix(buf, rows, cols):
    return [list(buf[r * cols:(r + 1) * cols]) for r in range(rows)]


def _task_arg(task):
    return None if task is None else str(task).encode("utf-8")


class _Handle:
    """An owned C handle: close() frees it (idempotent), also at garbage collection and at the
    end of a ``with`` block."""
    _destroy = None  # name of the C destructor
    _h = None

    def close(self):
        if getattr(self, "_h", None):
            getattr(self._lib, self._destroy)(self._h)
            self._h = None

    def _handle(self):
        if not self._h:
            raise CApiError(TANDEM_E_INVALID_ARGUMENT, "%s is closed" % type(self).__name__)
        return self._h

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


class Gp(_Handle):
    """A tandem GP regression model (tandem_gp) owned by Python."""
    _destroy = "tandem_gp_destroy"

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
            raise CApiError(st, last_error(lib))
        self._h = handle

    def dims(self):
        """(n, d, e) as the library reports them (tandem_gp_dims)."""
        n, d, e = ctypes.c_int(), ctypes.c_int(), ctypes.c_int()
        _check(self._lib, self._lib.tandem_gp_dims(self._handle(), ctypes.byref(n), ctypes.byref(d), ctypes.byref(e)))
        return n.value, d.value, e.value

    def predict(self, x):
        """Posterior mean and latent variance (lists of length e) at input x (length d)."""
        m, v = (ctypes.c_double * self.e)(), (ctypes.c_double * self.e)()
        st = self._lib.tandem_gp_predict(self._handle(), _flat(x, self.d, 1, "x"), m, v)
        if st != 0:
            raise CApiError(st, last_error(self._lib))
        return list(m), list(v)

    def moments(self, mu, Sigma, with_noise=True):
        """Exact moments at x ~ N(mu, Sigma): mean (e), covariance (e×e) and Cov[x, g(x)]
        (d×e), as nested lists."""
        e, d = self.e, self.d
        M, V, C = (ctypes.c_double * e)(), (ctypes.c_double * (e * e))(), (ctypes.c_double * (d * e))()
        st = self._lib.tandem_gp_moments(self._handle(), _flat(mu, d, 1, "mu"), _flat(Sigma, d, d, "Sigma"),
                                         1 if with_noise else 0, M, V, C)
        if st != 0:
            raise CApiError(st, last_error(self._lib))
        return list(M), _matrix(V, e, e), _matrix(C, d, e)


def _target_code(t):
    if isinstance(t, str):
        if t.lower() not in TARGET_CODES:
            raise CApiValueError("unknown target %r (delta, absolute or advance)" % t)
        return TARGET_CODES[t.lower()]
    return int(t)


class Filter(_Handle):
    """A tandem GP-ADF filter (tandem_filter) owned by Python: dynamics GP ``f`` (D → D) and
    measurement GP ``h`` (D → F); both are copied, so they may be closed afterwards.

    ``delta_targets``: f predicts the increment ξ_k − ξ_{k−1} (math-spec P2) instead of the next
    state (P1) (tandem_filter_create). ``targets``: one convention per output of f instead
    (tandem_filter_create_ex), each ``TANDEM_TARGET_DELTA``/``ABSOLUTE``/``ADVANCE`` or
    ``"delta"``/``"absolute"``/``"advance"``; ``advanced_inputs``: f reads the advanced state
    (needs an advance output; without ``targets`` every output is ``delta_targets``'s). The
    belief starts at m = 0, P = I. :meth:`Model.filter` makes one of a model file's tasks."""
    _destroy = "tandem_filter_destroy"

    def __init__(self, lib, f, h, delta_targets=False, targets=None, advanced_inputs=False):
        self._lib = lib
        handle = ctypes.c_void_p()
        if targets is None and not advanced_inputs:
            st = lib.tandem_filter_create(f._handle(), h._handle(), 1 if delta_targets else 0, ctypes.byref(handle))
        else:
            if targets is not None and delta_targets:
                raise CApiValueError("give delta_targets or targets, not both")
            if targets is None:
                targets = [TANDEM_TARGET_DELTA if delta_targets else TANDEM_TARGET_ABSOLUTE] * f.d
            codes = [_target_code(t) for t in targets]
            if len(codes) != f.d:
                raise CApiValueError("targets: expected %d entries (one per output of f), got %d" % (f.d, len(codes)))
            st = lib.tandem_filter_create_ex(f._handle(), h._handle(), (ctypes.c_int * len(codes))(*codes),
                                             1 if advanced_inputs else 0, ctypes.byref(handle))
        if st != 0:
            raise CApiError(st, last_error(lib))
        self._h = handle
        self.D, self.F = f.d, h.e

    @classmethod
    def _adopt(cls, lib, handle, D, F):
        flt = cls.__new__(cls)
        flt._lib, flt._h, flt.D, flt.F = lib, handle, D, F
        return flt

    def reset(self, m0, P0):
        """Set the belief to m0 (length D) and P0 (D×D, symmetric PSD)."""
        st = self._lib.tandem_filter_reset(self._handle(), _flat(m0, self.D, 1, "m0"), _flat(P0, self.D, self.D, "P0"))
        if st != 0:
            raise CApiError(st, last_error(self._lib))

    def step(self, pi, Sigma_pi):
        """One predict + update on observation ``pi`` (length F) with its covariance
        ``Sigma_pi`` (F×F). Returns the new belief ``(m, P)`` as lists; on a numerical failure
        raises :class:`CApiError` and the filter keeps its belief. An observation the innovation
        gate turned away (TANDEM_GATED) is not an error: the belief returned is the prediction,
        and :attr:`gated` counts it."""
        D = self.D
        m, P = (ctypes.c_double * D)(), (ctypes.c_double * (D * D))()
        st = self._lib.tandem_filter_step(self._handle(), _flat(pi, self.F, 1, "pi"),
                                          _flat(Sigma_pi, self.F, self.F, "Sigma_pi"), m, P)
        if st not in (0, TANDEM_GATED):
            raise CApiError(st, last_error(self._lib))
        return list(m), _matrix(P, D, D)

    def set_gate(self, false_alarm, reacquire_steps):
        """The innovation gate: false-alarm rate in [0, 0.5] (0: off) and the steps without an
        accepted observation after which it opens (0: never)."""
        st = self._lib.tandem_filter_set_gate(self._handle(), float(false_alarm), int(reacquire_steps))
        if st != 0:
            raise CApiError(st, last_error(self._lib))

    @property
    def gated(self):
        """Observations the gate turned away, and re-acquisitions, as a pair."""
        g, r = ctypes.c_long(), ctypes.c_long()
        _check(self._lib, self._lib.tandem_filter_gate_counts(self._handle(), ctypes.byref(g), ctypes.byref(r)))
        return g.value, r.value


class Model(_Handle):
    """A trained model file (tandem_model, `tandem train`), loaded and checked. Immutable; the
    filters, trackers and recognizers made from it stay valid after it is closed.

    Attributes (read once at load): ``state_dim``, ``obs_dim``, ``n_tasks`` (``dims`` is the
    three), ``joints`` (J, the leading state components are their positions), ``period`` [s],
    ``task_labels``, ``state_names``, ``obs_names`` (the human DoFs), ``joint_names`` (URDF
    joints), ``has_recognizer``."""
    _destroy = "tandem_model_destroy"

    def __init__(self, lib, path):
        self._lib = lib
        handle = ctypes.c_void_p()
        _check(lib, lib.tandem_model_load(os.fsencode(os.fspath(path)), ctypes.byref(handle)))
        self._h = handle
        self.path = os.fspath(path)
        D, F, T, J = ctypes.c_int(), ctypes.c_int(), ctypes.c_int(), ctypes.c_int()
        period, has = ctypes.c_double(), ctypes.c_int()
        _check(lib, lib.tandem_model_dims(handle, ctypes.byref(D), ctypes.byref(F), ctypes.byref(T)))
        _check(lib, lib.tandem_model_joints(handle, ctypes.byref(J), ctypes.byref(period)))
        _check(lib, lib.tandem_model_has_recognizer(handle, ctypes.byref(has)))
        self.state_dim, self.obs_dim, self.n_tasks = D.value, F.value, T.value
        self.joints, self.period, self.has_recognizer = J.value, period.value, bool(has.value)
        self.task_labels = [_string(lib, lib.tandem_model_task_label(handle, i)) for i in range(T.value)]
        self.state_names = [_string(lib, lib.tandem_model_state_name(handle, i)) for i in range(D.value)]
        self.obs_names = [_string(lib, lib.tandem_model_obs_name(handle, i)) for i in range(F.value)]
        self.joint_names = [_string(lib, lib.tandem_model_joint_name(handle, i)) for i in range(J.value)]

    @classmethod
    def load(cls, path, lib=None):
        """Loads ``path`` through ``lib`` (default: :func:`load_library`)."""
        return cls(lib if lib is not None else load_library(), path)

    @property
    def dims(self):
        """(state_dim D, obs_dim F, number of tasks)."""
        return self.state_dim, self.obs_dim, self.n_tasks

    def _window(self, window):
        vals = _values(window)
        F = self.obs_dim
        if len(vals) % F:
            raise CApiValueError("window: %d values are not rows of %d" % (len(vals), F))
        return (ctypes.c_double * max(len(vals), 1))(*vals), len(vals) // F

    def recognize(self, window):
        """Task recognition from the start of one person's motion (tandem_model_recognize_ex):
        ``window`` n×F observations, oldest first. Returns ``(probs, normalised, progress,
        decision)``: η per task (independent one-vs-rest, not summing to 1; the decision uses
        these), their normalisation (for display), the window's fill in [0, 1], and the decided
        task index or -1 (unknown)."""
        buf, n = self._window(window)
        C = self.n_tasks
        probs, norm = (ctypes.c_double * C)(), (ctypes.c_double * C)()
        progress, decision = ctypes.c_double(), ctypes.c_int()
        _check(self._lib, self._lib.tandem_model_recognize_ex(self._handle(), buf, n, probs, norm,
                                                              ctypes.byref(progress), ctypes.byref(decision)))
        return list(probs), list(norm), progress.value, decision.value

    def recognize_plain(self, window):
        """``(probs, decision)`` of :meth:`recognize` through the plain tandem_model_recognize."""
        buf, n = self._window(window)
        probs, decision = (ctypes.c_double * self.n_tasks)(), ctypes.c_int()
        _check(self._lib, self._lib.tandem_model_recognize(self._handle(), buf, n, probs, ctypes.byref(decision)))
        return list(probs), decision.value

    def recognize_novelty(self, window, period_s=None):
        """The decision tandemd and ``tandem recognize`` take (tandem_model_recognize_novelty):
        the classifiers' with the novelty test (each task's filter must explain the motion, and
        none better than the decided one's). ``window`` n×F observations ``period_s`` apart
        (default: the model's period). Returns ``(decision, novelty)``: the task index or -1
        (unknown), and per task its filter's moving average of NIS / scale."""
        buf, n = self._window(window)
        nov, decision = (ctypes.c_double * self.n_tasks)(), ctypes.c_int()
        period = self.period if period_s is None else float(period_s)
        _check(self._lib, self._lib.tandem_model_recognize_novelty(self._handle(), buf, n, period,
                                                                   ctypes.byref(decision), nov))
        return decision.value, list(nov)

    def filter(self, task=None):
        """A :class:`Filter` for one task (its label, or None for the first) at the task's initial
        belief, with tandemd's innovation gate (tandem_model_filter)."""
        handle = ctypes.c_void_p()
        _check(self._lib, self._lib.tandem_model_filter(self._handle(), _task_arg(task), ctypes.byref(handle)))
        return Filter._adopt(self._lib, handle, self.state_dim, self.obs_dim)

    def tracker(self, task=None):
        """A :class:`Tracker` for one task (its label, or None for the first)."""
        return Tracker(self, task)

    def recognizer(self):
        """The online task :class:`Recognizer` (CApiError when the model has none)."""
        return Recognizer(self)


class Tracker(_Handle):
    """tandemd's filter for one task of a model (tandem_tracker), on the model's clock: the first
    observation after creation or :meth:`restart` starts the belief at the task's N(m_0, P_0) at
    step 0, t_0 = its time; from there time t [s] is step round((t − t_0)/period). The model may
    be closed before the tracker.

    Attributes: ``task`` (label), ``state_dim``, ``obs_dim``, ``joints``, ``period`` (``dims`` is
    the four). ``observe``/``predict``/``update`` return a :class:`StepInfo` (status TANDEM_OK,
    TANDEM_GATED or TANDEM_STALE); a negative status raises :class:`CApiError` (its ``info``
    holds the StepInfo when the library wrote one) and keeps the belief."""
    _destroy = "tandem_tracker_destroy"

    def __init__(self, model, task=None):
        lib = self._lib = model._lib
        handle = ctypes.c_void_p()
        _check(lib, lib.tandem_tracker_create(model._handle(), _task_arg(task), ctypes.byref(handle)))
        self._h = handle
        D, F, J, period = ctypes.c_int(), ctypes.c_int(), ctypes.c_int(), ctypes.c_double()
        _check(lib, lib.tandem_tracker_dims(handle, ctypes.byref(D), ctypes.byref(F), ctypes.byref(J),
                                            ctypes.byref(period)))
        self.state_dim, self.obs_dim, self.joints, self.period = D.value, F.value, J.value, period.value
        self._task = _string(lib, lib.tandem_tracker_task(handle))

    @property
    def task(self):
        """The task's label (tandem_tracker_task)."""
        return self._task

    @property
    def dims(self):
        """(state_dim D, obs_dim F, joints J, period [s])."""
        return self.state_dim, self.obs_dim, self.joints, self.period

    def _obs(self, pi, Sigma_pi):
        F = self.obs_dim
        S = _flat(Sigma_pi, F, F, "Sigma_pi") if Sigma_pi is not None else (ctypes.c_double * (F * F))()
        return _flat(pi, F, 1, "pi"), S

    def _step(self, st, info):
        out = StepInfo.from_struct(info)
        if st < 0:
            raise CApiError(st, last_error(self._lib), None if st == TANDEM_E_INVALID_ARGUMENT else out)
        return out

    def observe(self, t, pi, Sigma_pi=None):
        """The observation ``pi`` (length F) with its covariance ``Sigma_pi`` (F×F, PSD; None:
        zero) at time ``t`` (tandem_tracker_observe). STALE (an earlier step, or the belief's own
        one already observed) changes nothing."""
        p, S = self._obs(pi, Sigma_pi)
        info = StepInfoStruct()
        st = self._lib.tandem_tracker_observe(self._handle(), float(t), p, S, ctypes.byref(info))
        return self._step(st, info)

    def predict(self, t):
        """Predict only (a dropout) up to the step of time ``t`` (tandem_tracker_predict)."""
        info = StepInfoStruct()
        st = self._lib.tandem_tracker_predict(self._handle(), float(t), ctypes.byref(info))
        return self._step(st, info)

    def prepare(self):
        """The one-step prediction of the current belief, off the pose → target path
        (tandem_tracker_prepare)."""
        _check(self._lib, self._lib.tandem_tracker_prepare(self._handle()))

    def update(self, pi, Sigma_pi=None):
        """The observation of the next step, whatever the time (tandem_tracker_update)."""
        p, S = self._obs(pi, Sigma_pi)
        info = StepInfoStruct()
        st = self._lib.tandem_tracker_update(self._handle(), p, S, ctypes.byref(info))
        return self._step(st, info)

    def command(self, t):
        """The driven joints' ``(mean, sd)`` at time ``t`` (lists of length J;
        tandem_tracker_command: the first-order hold between steps)."""
        J = self.joints
        mean, sd = _zeros(J), _zeros(J)
        _check(self._lib, self._lib.tandem_tracker_command(self._handle(), float(t), mean, sd))
        return list(mean[:J]), list(sd[:J])

    def preview(self, k):
        """The joints' ``(means, sds)`` at the next ``k`` steps (1 ≤ k ≤ TANDEM_PREVIEW_MAX),
        k×J nested lists, row j = step + 1 + j; the belief is unchanged (tandem_tracker_preview)."""
        k, J = int(k), self.joints
        mean, sd = _zeros(max(k, 0) * J), _zeros(max(k, 0) * J)
        _check(self._lib, self._lib.tandem_tracker_preview(self._handle(), k, mean, sd))
        return _matrix(mean, k, J), _matrix(sd, k, J)

    def belief(self):
        """``(step, t, predicted, m, P)``: the belief's step, its time t_0 + step·period, whether
        it is a prediction, its mean (D) and covariance (D×D) (tandem_tracker_belief; CApiError
        before the first observation)."""
        D = self.state_dim
        step, t, predicted = ctypes.c_long(), ctypes.c_double(), ctypes.c_int()
        m, P = (ctypes.c_double * D)(), (ctypes.c_double * (D * D))()
        _check(self._lib, self._lib.tandem_tracker_belief(self._handle(), ctypes.byref(step), ctypes.byref(t),
                                                          ctypes.byref(predicted), m, P))
        return step.value, t.value, bool(predicted.value), list(m), _matrix(P, D, D)

    def modes(self):
        """The rate modes' probabilities of the current belief, a list of M (``[1.0]`` for the
        single filter; tandem_tracker_modes)."""
        count = ctypes.c_int()
        p = _zeros(4)
        _check(self._lib, self._lib.tandem_tracker_modes(self._handle(), ctypes.byref(count), p, 4))
        return list(p[:count.value])

    def set_gate(self, false_alarm, reacquire_s):
        """The innovation gate: false-alarm rate in [0, 0.5] (0: off) and the time [s] without an
        accepted observation after which it opens (0: never)."""
        _check(self._lib, self._lib.tandem_tracker_set_gate(self._handle(), float(false_alarm), float(reacquire_s)))

    def counts(self):
        """Counts since creation: dict of updates, predictions, gated, reacquisitions, stale,
        failures (tandem_tracker_counts_get)."""
        c = TrackerCountsStruct()
        _check(self._lib, self._lib.tandem_tracker_counts_get(self._handle(), ctypes.byref(c)))
        return {name: getattr(c, name) for name, _ in TrackerCountsStruct._fields_}

    def gate_counts(self):
        """The gate's two tests since creation: dict of jumps (of the gated observations, those the
        jump test turned away) and slips (observations above the gate taken as phase slips;
        tandem_tracker_gate_counts)."""
        jumps, slips = ctypes.c_long(), ctypes.c_long()
        _check(self._lib, self._lib.tandem_tracker_gate_counts(self._handle(), ctypes.byref(jumps), ctypes.byref(slips)))
        return {"jumps": jumps.value, "slips": slips.value}

    def restart(self):
        """Forget the person: the next observation starts the belief again (counts kept)."""
        _check(self._lib, self._lib.tandem_tracker_restart(self._handle()))


class Recognizer(_Handle):
    """The online task recognizer of a model (tandem_recognizer): one person's stream, one
    observation at a time. Fed a whole stream it ends where :meth:`Model.recognize` does.
    The model may be closed before it."""
    _destroy = "tandem_recognizer_destroy"

    def __init__(self, model):
        lib = self._lib = model._lib
        handle = ctypes.c_void_p()
        _check(lib, lib.tandem_recognizer_create(model._handle(), ctypes.byref(handle)))
        self._h = handle
        self.n_tasks, self.obs_dim = model.n_tasks, model.obs_dim
        self.task_labels = list(model.task_labels)

    def observe(self, pi):
        """Adds one observation (length F); returns ``(probs, progress, decision)``: η per task
        (one-vs-rest, not summing to 1), the window's fill in [0, 1], the task index or -1."""
        C = self.n_tasks
        probs, progress, decision = (ctypes.c_double * C)(), ctypes.c_double(), ctypes.c_int()
        _check(self._lib, self._lib.tandem_recognizer_observe(self._handle(), _flat(pi, self.obs_dim, 1, "pi"),
                                                              probs, ctypes.byref(progress), ctypes.byref(decision)))
        return list(probs), progress.value, decision.value

    def reset(self):
        """A new stream: no samples, probabilities 0.5, decision unknown."""
        _check(self._lib, self._lib.tandem_recognizer_reset(self._handle()))

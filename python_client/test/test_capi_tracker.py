"""The model, tracker and online recognizer of the C API (tandem_model_*, tandem_tracker_*,
tandem_recognizer_*) through tandem_client.capi, on a small hand-over model trained by the CLI
(capi_test_util.trained_model):

- the tracker fed `tandem predict`'s resampled observations one model period apart commands
  exactly `tandem predict --digits 17`'s means and sds (bit for bit, float(text) == value), and
  its whole belief and step diagnostics are predict's rows; update() (with or without prepare())
  is the same step; a model filter steps the same;
- preview(k) is k predict-only steps of a second tracker and changes nothing; a command between
  steps is the first-order hold, one looking ahead leaves a prediction the next observation
  updates to the same belief;
- a stale observation returns TANDEM_STALE and changes nothing; gaps, the gate, re-acquisition
  and restart are counted;
- invalid arguments return TANDEM_E_INVALID_ARGUMENT and leave the outputs, the belief and the
  counts as they were;
- the recognizer fed a stream ends where tandem_model_recognize does, exactly;
- the names are the CSV column stems.
Skips with a message when libtandem or the tandem binary is not built."""

import ctypes
import math
import os
import subprocess
import unittest

import capi_test_util as util
from tandem_client import capi
from tandem_client.capi import (TANDEM_E_INVALID_ARGUMENT, TANDEM_GATED, TANDEM_OK, TANDEM_PREVIEW_MAX,
                                TANDEM_STALE, CApiError, CApiValueError, Model, StepInfoStruct)

TASK = "handover_low"
HUMAN = util.HANDOVER / "handover_low_08.csv"
OBS_SD = 0.01
NAN, INF = float("nan"), float("inf")

_fx = {}


class Fixture:
    """The model, the human stream of handover_low_08.csv and one plain tracker run over it."""

    def __init__(self, test):
        self.lib = util.library_or_skip(test)
        self.path = util.trained_model(test)
        self.model = Model(self.lib, self.path)
        if not HUMAN.is_file():
            test.skipTest("%s is missing" % HUMAN)
        header, rows = util.read_csv(str(HUMAN))
        cols = [header.index(c) for c in self.model.obs_names]
        self.human_header = header
        self.raw = [[float(r[c]) for c in cols] for r in rows]            # as the file has them
        self.t_s = [float(r[header.index("t_s")]) for r in rows]
        self.period = self.model.period
        # `tandem predict` without --time-column: rows one model period apart
        self.obs = util.resample([self.period * float(i) for i in range(len(rows))], self.raw, self.period)
        F = self.model.obs_dim
        self.Sigma = [[OBS_SD * OBS_SD if i == j else 0.0 for j in range(F)] for i in range(F)]
        self.beliefs, self.infos = self.run(self.obs)

    def t(self, k):
        return float(k) * self.period

    def tracker(self):
        return self.model.tracker(TASK)

    def run(self, obs, tr=None):
        """(belief after each observation, StepInfo of each) of observe(k·period, obs[k])."""
        tr = tr or self.tracker()
        beliefs, infos = [], []
        for k, pi in enumerate(obs):
            infos.append(tr.observe(self.t(k), pi, self.Sigma))
            beliefs.append(tr.belief())
        return beliefs, infos

    def fed(self, n):
        """A tracker that took the first n observations."""
        tr = self.tracker()
        for k in range(n):
            tr.observe(self.t(k), self.obs[k], self.Sigma)
        return tr


def fixture(test):
    if "fx" not in _fx:
        _fx["fx"] = Fixture(test)
    return _fx["fx"]


def same(a, b):
    """Exactly equal numbers (NaN equal to NaN), recursively through lists and tuples."""
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def state(tr):
    return tr.belief(), tr.counts()


def arr(vals):
    return (ctypes.c_double * len(vals))(*vals)


def flat(m):
    return [v for r in m for v in r]


SENT = -777.0


def sentinel_info():
    s = StepInfoStruct()
    for name, t in StepInfoStruct._fields_:
        setattr(s, name, -77 if t in (ctypes.c_int, ctypes.c_long) else SENT)
    return s


def untouched(s):
    return all(getattr(s, n) == (-77 if t in (ctypes.c_int, ctypes.c_long) else SENT) for n, t in StepInfoStruct._fields_)


class CApiCase(unittest.TestCase):
    def assert_invalid(self, lib, st, what):
        self.assertEqual(st, TANDEM_E_INVALID_ARGUMENT, what)
        self.assertNotEqual(capi.last_error(lib), "", what)


class TrackerMatchesPredict(CApiCase):
    def predict_csv(self, fx, extra, name):
        tandem = util.tandem_or_skip(self)
        h = subprocess.run([tandem, "predict", "--help"], capture_output=True, text=True)
        if "--digits" not in h.stdout:
            self.skipTest("this tandem predict has no --digits (needed to compare bit for bit)")
        out = os.path.join(util.workdir(), name)
        r = subprocess.run([tandem, "predict", fx.path, str(HUMAN), "-o", out, "--task", TASK, "--digits", "17",
                            "--obs-sd", repr(OBS_SD)] + extra, capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        return util.read_csv(out)

    def test_commands_equal_tandem_predict_bit_for_bit(self):
        fx = fixture(self)
        J, D = fx.model.joints, fx.model.state_dim
        for variant, extra, times in (("rows one period apart", [], None),
                                      ("--time-column t_s", ["--time-column", "t_s"], fx.t_s)):
            with self.subTest(variant):
                header, rows = self.predict_csv(fx, extra, "predict_%d.csv" % len(extra))
                col = {c: i for i, c in enumerate(header)}
                obs = fx.obs if times is None else util.resample(times, fx.raw, fx.period)
                self.assertEqual(len(rows), len(obs))
                tr = fx.tracker()
                bad, statuses = [], set()
                for k, (row, pi) in enumerate(zip(rows, obs)):
                    t = fx.t(k)
                    info = tr.observe(t, pi, fx.Sigma)
                    statuses.add(info.status)
                    mean, sd = tr.command(t)
                    step, tb, predicted, m, P = tr.belief()
                    if (step, predicted, info.step) != (k, False, k):
                        bad.append("k=%d: belief step %d (predicted %s), info.step %d" % (k, step, predicted, info.step))
                    for j, name in enumerate(fx.model.joint_names):
                        for what, have in (("mean", mean[j]), ("sd", sd[j])):
                            want = float(row[col["%s_%s" % (name, what)]])
                            if have != want:
                                bad.append("k=%d %s_%s: command %r, predict %r" % (k, name, what, have, want))
                    for i, name in enumerate(fx.model.state_names):
                        for what, have in (("mean", m[i]), ("sd", math.sqrt(max(P[i][i], 0.0)))):
                            want = float(row[col["%s_%s" % (name, what)]])
                            if have != want:
                                bad.append("k=%d belief %s_%s: %r, predict %r" % (k, name, what, have, want))
                    if k >= 1:   # row 0 is the prior; its diagnostics are predict's own
                        for what, have in (("status", info.code), ("out_of_support", int(info.out_of_support)),
                                           ("jitter", info.jitter), ("nis", info.nis), ("log_lik", info.log_likelihood)):
                            want = float(row[col[what]])
                            if not same(float(have), want):
                                bad.append("k=%d %s: tracker %r, predict %r" % (k, what, have, want))
                self.assertEqual(bad[:12], [], "%d differences" % len(bad))
                self.assertEqual(statuses, {TANDEM_OK})
                print("tracker = tandem predict (%s): %d steps × %d joints, means and sds bit for bit, "
                      "belief (D = %d) and diagnostics too" % (variant, len(rows), J, D))

    def test_update_and_prepare_update_are_the_observe_step(self):
        fx = fixture(self)
        for prepare in (False, True):
            with self.subTest(prepare=prepare):
                tr = fx.tracker()
                for k, pi in enumerate(fx.obs):
                    if prepare and k:
                        tr.prepare()
                        tr.prepare()                          # once per belief
                    info = tr.update(pi, fx.Sigma)
                    self.assertTrue(same(tr.belief(), fx.beliefs[k]), "step %d" % k)
                    self.assertTrue(same(info, fx.infos[k]), "step %d: %s vs %s" % (k, info, fx.infos[k]))

    def test_model_filter_steps_as_the_tracker(self):
        fx = fixture(self)
        flt = fx.model.filter(TASK)
        for k in range(1, 12):
            m, P = flt.step(fx.obs[k], fx.Sigma)
            self.assertTrue(same((m, P), fx.beliefs[k][3:]), "step %d" % k)
        self.assertEqual(flt.gated, (0, 0))
        with self.assertRaisesRegex(CApiError, "juggling"):
            fx.model.filter("juggling")


class PreviewAndCommands(CApiCase):
    def test_preview_is_predict_only_steps_and_changes_nothing(self):
        fx = fixture(self)
        n, K, J = 20, 6, fx.model.joints
        a = fx.fed(n)
        before = state(a)
        means, sds = a.preview(K)
        self.assertEqual((len(means), len(means[0]), len(sds), len(sds[0])), (K, J, K, J))
        self.assertTrue(same(state(a), before), "preview changed the belief or the counts")
        self.assertTrue(same(a.preview(K), (means, sds)))
        b = fx.fed(n)
        phase = fx.model.state_names.index("phase")
        phase_sd = [math.sqrt(b.belief()[4][phase][phase])]
        for j in range(K):
            info = b.predict(fx.t(n + j))
            self.assertEqual((info.status, info.step, info.predicted), (TANDEM_OK, n + j, True))
            step, _, predicted, m, P = b.belief()
            self.assertEqual((step, predicted), (n + j, True))
            self.assertTrue(same(means[j], m[:J]), "preview row %d: %s vs %s" % (j, means[j], m[:J]))
            self.assertTrue(same(sds[j], [math.sqrt(max(P[i][i], 0.0)) for i in range(J)]), "preview sd row %d" % j)
            self.assertTrue(same(b.command(fx.t(n + j)), (means[j], sds[j])))
            phase_sd.append(math.sqrt(P[phase][phase]))
        self.assertEqual(b.counts()["predictions"], K)
        # without observations the phase's sd grows (a joint's need not: it follows the phase
        # along the demonstrations, wider at some phases than at others)
        self.assertEqual(phase_sd, sorted(set(phase_sd)))
        # the tracker that previewed goes on exactly as the plain run
        for k in range(n, len(fx.obs)):
            info = a.observe(fx.t(k), fx.obs[k], fx.Sigma)
            self.assertTrue(same(a.belief(), fx.beliefs[k]) and same(info, fx.infos[k]), "step %d" % k)
        self.assertEqual(len(a.preview(TANDEM_PREVIEW_MAX)[0]), TANDEM_PREVIEW_MAX)
        for bad in (0, -1, TANDEM_PREVIEW_MAX + 1):
            with self.assertRaises(CApiError):
                a.preview(bad)

    def test_hold_between_steps_and_look_ahead(self):
        fx = fixture(self)
        J = fx.model.joints
        tr = fx.tracker()
        for k, pi in enumerate(fx.obs[:30]):
            info = tr.observe(fx.t(k), pi, fx.Sigma)
            self.assertTrue(same(tr.belief(), fx.beliefs[k]), "step %d after commands in between" % k)
            self.assertTrue(same(info, fx.infos[k]), "step %d: %s vs %s" % (k, info, fx.infos[k]))
            m = fx.beliefs[k][3][:J]
            self.assertTrue(same(tr.command(fx.t(k))[0], m))          # α = 0: the belief's own mean
            nxt = tr.preview(1)[0][0]
            t = (k + 0.25) * fx.period
            alpha = t / fx.period - k
            mean, sd = tr.command(t)                                   # the first-order hold
            for j in range(J):
                self.assertAlmostEqual(mean[j], m[j] + alpha * (nxt[j] - m[j]), delta=1e-12 * (1 + abs(m[j])))
            self.assertTrue(same(sd, tr.command(fx.t(k))[1]))          # sd: the belief's at step k
            self.assertTrue(same(tr.belief(), fx.beliefs[k]), "a hold moved the belief")
            if k >= 3:                                                 # earlier times: the belief's mean
                self.assertTrue(same(tr.command(fx.t(k - 3))[0], m))
            if k % 2 and k + 1 < 30:                                   # look ahead to the next step
                mean, sd = tr.command(fx.t(k + 1) + 1e-6 * fx.period)
                step, _, predicted, mp, _ = tr.belief()
                self.assertEqual((step, predicted), (k + 1, True))
                self.assertAlmostEqual(mean[0], mp[0] + 1e-6 * (tr.preview(1)[0][0][0] - mp[0]), delta=1e-12)


class StaleGapsGateRestart(CApiCase):
    def test_stale_observation_returns_stale_and_changes_nothing(self):
        fx = fixture(self)
        tr = fx.fed(10)
        before_b, before_c = state(tr)
        for k in (9, 5, 0):
            info = tr.observe(fx.t(k), fx.obs[k], fx.Sigma)
            self.assertEqual((info.status, info.code, info.step), (TANDEM_STALE, 6, 9), info)
            self.assertTrue(info.stale)
            self.assertTrue(same(tr.belief(), before_b))
        self.assertEqual(tr.modes(), [1.0])  # the single filter: one rate mode (tandem_tracker_modes)
        c = tr.counts()
        self.assertEqual(c["stale"], before_c["stale"] + 3)
        self.assertEqual({n: v for n, v in c.items() if n != "stale"},
                         {n: v for n, v in before_c.items() if n != "stale"})
        # a look-ahead leaves step 10 a prediction: it can still be observed, once
        tr.command(fx.t(10) + 1e-6 * fx.period)
        step, _, predicted, _, _ = tr.belief()
        self.assertEqual((step, predicted), (10, True))
        info = tr.observe(fx.t(10), fx.obs[10], fx.Sigma)
        self.assertEqual((info.status, info.step, info.predicted), (TANDEM_OK, 10, False))
        self.assertTrue(same(tr.belief(), fx.beliefs[10]))
        again = tr.observe(fx.t(10), fx.obs[10], fx.Sigma)
        self.assertEqual(again.status, TANDEM_STALE)
        self.assertTrue(same(tr.belief(), fx.beliefs[10]))
        # update() takes the belief's step + 1 whatever the time: after a look-ahead to step 11,
        # that is step 12 (step 11 stays a prediction)
        tr.command(fx.t(11) + 1e-6 * fx.period)
        info = tr.update(fx.obs[12], fx.Sigma)
        self.assertEqual((info.status, info.step, info.predicted), (TANDEM_OK, 12, False))
        self.assertEqual(tr.belief()[1], fx.t(12))

    def test_gap_gate_reacquisition_and_restart(self):
        fx = fixture(self)
        tr = fx.fed(10)
        c0 = tr.counts()
        info = tr.observe(fx.t(13), fx.obs[13], fx.Sigma)            # steps 10 … 12 missing
        self.assertEqual((info.status, info.step), (TANDEM_OK, 13))
        c1 = tr.counts()
        self.assertEqual((c1["predictions"] - c0["predictions"], c1["updates"] - c0["updates"]), (3, 1))
        # a glitch 1 km off is gated: the belief is that step's prediction
        ref = fx.fed(10)
        ref.observe(fx.t(13), fx.obs[13], fx.Sigma)
        ref.predict(fx.t(14))
        glitch = [fx.obs[14][0] + 1000.0] + fx.obs[14][1:]
        info = tr.observe(fx.t(14), glitch, fx.Sigma)
        self.assertEqual((info.status, info.code, info.step, info.predicted), (TANDEM_GATED, 7, 14, True), info)
        self.assertTrue(info.gated and info.nis > info.gate_threshold)
        self.assertTrue(same(tr.belief(), ref.belief()))
        self.assertEqual(tr.counts()["gated"], c1["gated"] + 1)
        # 1 km from the previous observation: far beyond the jump test's bound (5 × the
        # demonstrations' largest step), so the jump test gated it; no slip was taken
        self.assertEqual(tr.gate_counts(), {"jumps": 1, "slips": 0})
        # the same glitch, again and again: after 0.3 s without an accepted observation the gate
        # opens and takes it (re-acquisition), with S inflated
        taken = None
        for k in range(15, 30):
            info = tr.observe(fx.t(k), glitch, fx.Sigma)
            if info.status == TANDEM_OK:
                taken = (k, info)
                break
        self.assertIsNotNone(taken, "the gate never re-acquired")
        self.assertLessEqual((taken[0] - 13) * fx.period, 0.3 + 2 * fx.period + 1e-9)
        self.assertGreaterEqual(taken[1].inflation, 1.0)
        self.assertEqual(tr.counts()["reacquisitions"], 1)
        tr.set_gate(0.0, 0.0)                                         # off: every finite observation taken
        info = tr.observe(fx.t(taken[0] + 1), [v - 500.0 for v in glitch], fx.Sigma)
        self.assertEqual(info.status, TANDEM_OK)
        self.assertEqual(info.gate_threshold, INF)
        # restart: the next observation starts again at the task's initial belief, at its time
        counts = tr.counts()
        tr.restart()
        self.assertEqual(tr.counts(), counts)
        info = tr.observe(100.0, fx.obs[0], fx.Sigma)
        self.assertEqual((info.status, info.step, info.started, info.predicted), (TANDEM_OK, 0, True, False))
        step, t, predicted, m, P = tr.belief()
        self.assertEqual((step, t, predicted), (0, 100.0, False))
        self.assertTrue(same((m, P), fx.beliefs[0][3:]))
        info = tr.observe(100.0 + fx.period, fx.obs[1], [[0.0] * 3] * 3)
        self.assertEqual(info.step, 1)
        self.assertTrue(fx.infos[0].started and not fx.infos[1].started)


class InvalidArguments(CApiCase):
    def test_invalid_arguments_leave_outputs_belief_and_counts_unchanged(self):
        fx = fixture(self)
        lib, D, F, J = fx.lib, fx.model.state_dim, fx.model.obs_dim, fx.model.joints
        fresh = fx.tracker()
        h0 = fresh._h
        info = sentinel_info()
        self.assert_invalid(lib, lib.tandem_tracker_predict(h0, 1.0, ctypes.byref(info)), "predict before start")
        self.assertTrue(untouched(info))
        step, t, pred = ctypes.c_long(-5), ctypes.c_double(SENT), ctypes.c_int(-5)
        m, P = arr([SENT] * D), arr([SENT] * D * D)
        self.assert_invalid(lib, lib.tandem_tracker_belief(h0, ctypes.byref(step), ctypes.byref(t),
                                                           ctypes.byref(pred), m, P), "belief before start")
        self.assertEqual((step.value, t.value, pred.value, list(m), list(P)), (-5, SENT, -5, [SENT] * D, [SENT] * D * D))
        with self.assertRaises(CApiError):
            fresh.belief()

        tr = fx.fed(10)
        h = tr._h
        before = state(tr)
        pi, S = list(fx.obs[10]), flat(fx.Sigma)
        t10 = fx.t(10)
        observe_cases = [
            ("NaN time", NAN, pi, S), ("Inf time", INF, pi, S), ("time out of range", 1e300, pi, S),
            ("time before t_0", -1.0, pi, S), ("NaN in pi", t10, [pi[0], NAN, pi[2]], S),
            ("Inf in Sigma_pi", t10, pi, S[:4] + [INF] + S[5:]),
            ("non-PSD Sigma_pi", t10, pi, [-v for v in flat([[1.0 if i == j else 0.0 for j in range(F)] for i in range(F)])]),
            ("NULL pi", t10, None, S), ("NULL Sigma_pi", t10, pi, None)]
        for what, t_, p, s in observe_cases:
            info = sentinel_info()
            st = lib.tandem_tracker_observe(h, t_, arr(p) if p else None, arr(s) if s else None, ctypes.byref(info))
            self.assert_invalid(lib, st, "observe: " + what)
            self.assertTrue(untouched(info), "observe: %s wrote info" % what)
            self.assertTrue(same(state(tr), before), "observe: %s changed the tracker" % what)
        self.assert_invalid(lib, lib.tandem_tracker_observe(None, t10, arr(pi), arr(S), None), "observe NULL tracker")
        for what, p, s in (("NaN in pi", [NAN] * F, S), ("non-PSD", pi, [-1.0] * (F * F)), ("NULL pi", None, S)):
            info = sentinel_info()
            st = lib.tandem_tracker_update(h, arr(p) if p else None, arr(s), ctypes.byref(info))
            self.assert_invalid(lib, st, "update: " + what)
            self.assertTrue(untouched(info))
            self.assertTrue(same(state(tr), before), "update: %s changed the tracker" % what)
        info = sentinel_info()
        self.assert_invalid(lib, lib.tandem_tracker_predict(h, NAN, ctypes.byref(info)), "predict NaN")
        self.assertTrue(untouched(info))
        for what, t_, null in (("NaN time", NAN, False), ("Inf time", -INF, False), ("NULL mean", t10, True)):
            mean, sd = arr([SENT] * J), arr([SENT] * J)
            st = lib.tandem_tracker_command(h, t_, None if null else mean, sd)
            self.assert_invalid(lib, st, "command: " + what)
            self.assertEqual((list(mean), list(sd)), ([SENT] * J, [SENT] * J))
        self.assert_invalid(lib, lib.tandem_tracker_command(None, t10, arr([0.0] * J), arr([0.0] * J)), "command NULL")
        for k in (0, -3, TANDEM_PREVIEW_MAX + 1):
            mean, sd = arr([SENT] * J * 4), arr([SENT] * J * 4)
            self.assert_invalid(lib, lib.tandem_tracker_preview(h, k, mean, sd), "preview %d" % k)
            self.assertEqual((list(mean), list(sd)), ([SENT] * J * 4, [SENT] * J * 4))
        self.assert_invalid(lib, lib.tandem_tracker_preview(h, 2, None, arr([0.0] * J * 2)), "preview NULL")
        for fa, re_s in ((0.7, 0.3), (-0.1, 0.3), (NAN, 0.3), (1e-4, -1.0), (1e-4, NAN)):
            self.assert_invalid(lib, lib.tandem_tracker_set_gate(h, fa, re_s), "set_gate(%r, %r)" % (fa, re_s))
        self.assert_invalid(lib, lib.tandem_tracker_counts_get(h, None), "counts NULL")
        self.assert_invalid(lib, lib.tandem_tracker_counts_get(None, ctypes.byref(capi.TrackerCountsStruct())), "counts")
        self.assert_invalid(lib, lib.tandem_tracker_gate_counts(None, None, None), "gate counts")
        self.assert_invalid(lib, lib.tandem_tracker_dims(None, None, None, None, None), "dims NULL")
        self.assert_invalid(lib, lib.tandem_tracker_restart(None), "restart NULL")
        self.assert_invalid(lib, lib.tandem_tracker_prepare(None), "prepare NULL")
        self.assert_invalid(lib, lib.tandem_tracker_belief(None, None, None, None, None, None), "belief NULL")
        self.assertIsNone(lib.tandem_tracker_task(None))
        out = ctypes.c_void_p()
        self.assert_invalid(lib, lib.tandem_tracker_create(None, None, ctypes.byref(out)), "create NULL model")
        self.assert_invalid(lib, lib.tandem_tracker_create(fx.model._h, b"juggling", ctypes.byref(out)), "unknown task")
        self.assert_invalid(lib, lib.tandem_tracker_create(fx.model._h, None, None), "create NULL out")
        lib.tandem_tracker_destroy(None)
        self.assertTrue(same(state(tr), before))
        # Python-side checks, before any call
        with self.assertRaises(CApiValueError):
            tr.observe(t10, pi[:2], fx.Sigma)
        with self.assertRaises(ValueError):
            tr.update(pi, [[1.0]])
        with self.assertRaisesRegex(CApiError, "."):
            tr.set_gate(0.9, 0.3)
        # and the tracker goes on exactly as the plain run (gate and belief as they were)
        self.assertTrue(same(state(tr), before))
        for k in range(10, len(fx.obs)):
            info = tr.observe(fx.t(k), fx.obs[k], fx.Sigma)
            self.assertTrue(same(tr.belief(), fx.beliefs[k]) and same(info, fx.infos[k]), "step %d" % k)
        self.assertEqual(tr.counts(), dict(fx.fed(len(fx.obs)).counts()))

    def test_model_names_and_errors(self):
        fx = fixture(self)
        lib, h = fx.lib, fx.model._h
        D, F, T = fx.model.dims
        for fn, n in ((lib.tandem_model_state_name, D), (lib.tandem_model_obs_name, F),
                      (lib.tandem_model_joint_name, fx.model.joints), (lib.tandem_model_task_label, T)):
            for i in (n, -1):
                self.assertIsNone(fn(h, i), "%s(%d)" % (fn.__name__, i))
                self.assertNotEqual(capi.last_error(lib), "")
            self.assertIsNone(fn(None, 0))
        J, period = ctypes.c_int(-5), ctypes.c_double(SENT)
        self.assert_invalid(lib, lib.tandem_model_joints(None, ctypes.byref(J), ctypes.byref(period)), "joints NULL")
        self.assertEqual((J.value, period.value), (-5, SENT))
        self.assertEqual(lib.tandem_model_joints(h, None, None), TANDEM_OK)
        with self.assertRaisesRegex(CApiError, "cannot open") as e:
            Model(lib, "/nonexistent/model.json")
        self.assertEqual(e.exception.status, capi.TANDEM_E_IO)


class NamesAndDims(CApiCase):
    def test_names_are_the_csv_column_stems(self):
        fx = fixture(self)
        import json
        manifest = json.loads(util.MANIFEST.read_text())
        m = fx.model
        self.assertEqual(m.dims, (10, 3, 2))
        self.assertEqual((m.joints, m.period), (len(manifest["robot"]["columns"]), manifest["sampling_period"]))
        self.assertEqual(m.task_labels, [t["label"] for t in manifest["tasks"]])
        self.assertEqual(m.obs_names, manifest["human"]["columns"])
        self.assertEqual(m.joint_names, manifest["robot"]["columns"])
        self.assertTrue(set(m.joint_names + m.obs_names) <= set(fx.human_header))
        self.assertEqual(m.state_names[:m.joints], m.joint_names)
        self.assertTrue(m.has_recognizer)
        tandem = util.tandem_or_skip(self)
        out = os.path.join(util.workdir(), "names.csv")
        subprocess.run([tandem, "predict", fx.path, str(HUMAN), "-o", out, "--task", TASK], check=True,
                       stdout=subprocess.DEVNULL)
        header, _ = util.read_csv(out)
        self.assertEqual(m.state_names, [c[:-len("_mean")] for c in header if c.endswith("_mean")])
        self.assertEqual(m.obs_names, [c[len("innovation_"):] for c in header if c.startswith("innovation_")])
        tr = m.tracker(TASK)
        self.assertEqual((tr.task, tr.dims), (TASK, (m.state_dim, m.obs_dim, m.joints, m.period)))
        self.assertEqual(m.tracker().task, m.task_labels[0])
        with self.assertRaisesRegex(CApiError, "juggling"):
            m.tracker("juggling")

    def test_handles_outlive_the_model(self):
        fx = fixture(self)
        with Model.load(fx.path, fx.lib) as m:
            tr, rec, flt = m.tracker(TASK), m.recognizer(), m.filter(TASK)
        self.assertIsNone(m._h)
        with self.assertRaises(CApiError):
            m.tracker()
        beliefs, infos = fx.run(fx.obs[:8], tr)
        self.assertTrue(same(beliefs, fx.beliefs[:8]) and same(infos, fx.infos[:8]))
        self.assertEqual(len(rec.observe(fx.raw[0])[0]), 2)
        self.assertEqual(len(flt.step(fx.obs[1], fx.Sigma)[0]), fx.model.state_dim)
        for obj in (tr, rec, flt):
            obj.close()
            obj.close()


class OnlineRecognizer(CApiCase):
    def test_stream_ends_where_model_recognize_does(self):
        fx = fixture(self)
        m, stream = fx.model, fx.raw
        probs, norm, progress, decision = m.recognize(stream)
        self.assertEqual(decision, m.task_labels.index(TASK))
        self.assertEqual(progress, 1.0)
        self.assertAlmostEqual(sum(norm), 1.0, delta=1e-12)
        self.assertTrue(same(m.recognize_plain(stream), (probs, decision)))
        self.assertTrue(same(m.recognize([v for r in stream for v in r]), (probs, norm, progress, decision)))
        rec = m.recognizer()
        outs = [rec.observe(pi) for pi in stream]
        self.assertTrue(same(outs[-1], (probs, progress, decision)), "%s vs %s" % (outs[-1], (probs, progress, decision)))
        for n in (2, 10, len(stream) // 2):                           # every prefix, too
            p, _, g, d = m.recognize(stream[:n])
            self.assertTrue(same(outs[n - 1], (p, g, d)), "prefix %d" % n)
        self.assertEqual(outs[1][2], -1)
        self.assertLess(outs[1][1], 0.3)
        # reset: a new stream, the same answers
        rec.reset()
        self.assertTrue(same([rec.observe(pi) for pi in stream], outs))
        # invalid observations: outputs untouched, the stream unchanged
        lib = fx.lib
        rec.reset()
        for pi in stream[:5]:
            rec.observe(pi)
        probs_b, prog, dec = arr([SENT] * 2), ctypes.c_double(SENT), ctypes.c_int(-5)
        for bad in ([NAN, 0.0, 0.0], [0.0, INF, 0.0], None):
            st = lib.tandem_recognizer_observe(rec._h, arr(bad) if bad else None, probs_b, ctypes.byref(prog),
                                               ctypes.byref(dec))
            self.assert_invalid(lib, st, "recognizer observe %s" % bad)
            self.assertEqual((list(probs_b), prog.value, dec.value), ([SENT] * 2, SENT, -5))
        self.assertTrue(same([rec.observe(pi) for pi in stream[5:]], outs[5:]))
        self.assertEqual(lib.tandem_recognizer_observe(rec._h, arr(stream[0]), None, None, None), TANDEM_OK)
        self.assertEqual(lib.tandem_recognizer_reset(None), TANDEM_E_INVALID_ARGUMENT)
        lib.tandem_recognizer_destroy(None)
        with self.assertRaises(CApiValueError):
            rec.observe([1.0, 2.0])
        with self.assertRaises(CApiValueError):
            m.recognize(flat(stream)[:-1])                            # not rows of F
        with self.assertRaisesRegex(CApiError, "too short"):
            m.recognize(stream[:1])

    def test_recognize_with_the_novelty_test(self):
        fx = fixture(self)
        m, stream = fx.model, fx.raw
        decision, nov = m.recognize_novelty(stream)
        self.assertEqual(decision, m.task_labels.index(TASK))     # a hand-over of the task: decided
        self.assertEqual(len(nov), m.n_tasks)
        self.assertTrue(all(math.isfinite(v) and v >= 0.0 for v in nov), nov)
        self.assertEqual(m.recognize_novelty(stream, m.period), (decision, nov))
        for bad in (0.0, -1.0, NAN, 61.0):
            with self.assertRaisesRegex(CApiError, "period_s"):
                m.recognize_novelty(stream, bad)
        with self.assertRaisesRegex(CApiError, "too short"):
            m.recognize_novelty(stream[:1])

    def test_model_without_recognizer(self):
        fx = fixture(self)
        with Model.load(util.trained_model(self, recognizer=False), fx.lib) as m:
            self.assertFalse(m.has_recognizer)
            with self.assertRaisesRegex(CApiError, "recognizer") as e:
                m.recognize(fx.raw)
            self.assertEqual(e.exception.status, TANDEM_E_INVALID_ARGUMENT)
            with self.assertRaises(CApiError):
                m.recognizer()
            self.assertEqual(m.tracker(TASK).observe(0.0, fx.obs[0], fx.Sigma).status, TANDEM_OK)


if __name__ == "__main__":
    unittest.main()

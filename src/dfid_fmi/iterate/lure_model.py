"""Iteration on a Lur'e model of the plant while it predicts the tests, then on the secant-updated FRF.

The laws on a linear model take several tests on a plant whose nonlinear forces depend on its own
motion (end stops, an asymmetric damper, friction): the linear model's step is wrong along the
target's trajectory, and each test corrects only part of it. A :class:`~dfid_fmi.identify.lure.LureModel`
(linear dynamics with a static nonlinearity of the output fed back, fitted on the identification
record and refitted on every test) can predict those tests; then the drive that makes the *model*
follow the target, with the model's error on the last test added to the target (the residual
correction of model-based iteration, as in ``nonlinear-model``), is close to the drive the rig needs.

A model is only worth its predictions, so the law judges it on every record it has:

* **model stage**: the Lur'e model is used only while its free run predicts every record (the
  identification and every test) at least ``margin_db`` better than the linear model does, and only
  when the offline iteration on it reaches ``solve_db`` on the goal (a model that diverges on the goal
  gives no step). A model that fails the check (at set-up, or a refit, unless the previous model still
  passes) is refitted with each of the next ``retry_tests`` tests, which are at the target's level
  where the identification may not be, before the law hands over for good. There is no model stage
  when the linear model already predicts fresh data to ``linear_ok_db`` (−30 dB);
* **secant stage**: otherwise the test is the step of an :class:`~.adaptive_frf.AdaptiveInverseFRF`
  that has seen every test played (its multi-secant FRF and its Anderson step learn from the
  model stage's tests too). The law hands over for good when a model-based test gains less than
  ``gain_db`` on the best NEE so far (the model has stopped paying), when the model predicted that
  test (out of sample: it was fitted before the test was played) no better than the linear model
  did, or after a rollback. A refit that fails the check (its free run diverges on a record, or falls
  short of the margin) is not the end of the stage: the model that predicted the test is judged on
  every record again, the new test included, and kept if it passes (``describe()["kept_previous"]``
  counts those).

On a linear plant or one the Lur'e form does not describe, the model never beats the
linear one by the margin and the law *is* adaptive-frf, test for test. So it is wherever there is no
model stage: a model without its identification record (identified models keep it, also in their
``.npz`` file, so a resumed run has it), records longer than ``max_samples``, a linear model that
already predicts fresh data to ``linear_ok_db``, or, with several channels, a FIR bank of more than
:data:`MAX_MIMO_UNKNOWNS` (inputs x taps: beyond the sizes the Lur'e fit is measured at); ``describe()["model_stage"]``
says which. With several channels the model is a :class:`~dfid_fmi.identify.lure.MimoLureModel` (one-path).

Where the model pays (the zoo's asym-damper, Bouc-Wen, bump-stop, friction and pad quarter car) it
needs fewer tests than adaptive-frf; on every other plant it is adaptive-frf. The counts are in
``benchmarks/results/zoo.md`` (written by ``benchmarks/bench_zoo.py``). A model-stage test costs
computing time, not rig time: the free run is O(K·Q) (K rows, Q taps), and with several channels each of
the fit's alternations is a block Levinson FIR solve and a θ solve.
"""

from __future__ import annotations

import numpy as np

from ..errors import DfidConfigError
from ..metrics import nee_db
from .adaptive_frf import AdaptiveInverseFRF
from .base import UpdateLaw, check_step

__all__ = ["LureModelIteration"]

#: no model stage with several channels when the Lur'e fit's FIR bank has more unknowns (inputs x taps) than this.
#: The block Levinson FIR solve would allow more, but the model stage has been run only up to the zoo's
#: 2 x 3290 and the full car's 4 inputs, and the θ step grows as records x (inputs x outputs)², so the bound stays.
MAX_MIMO_UNKNOWNS = 8000


def _columns(x) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    return x.reshape(x.shape[0], -1)


def _nee_dyn_db(error, reference) -> float:
    """NEE [dB] of ``error`` with its mean removed, re ``reference`` with its mean removed."""
    return float(nee_db(error - error.mean(axis=0), reference - reference.mean(axis=0)))


class LureModelIteration(UpdateLaw):
    """Model-based steps on a refitted Lur'e model while it predicts the tests; adaptive-frf steps after.

    Parameters
    ----------
    step : float
        β of both stages: the model stage plays ``β`` times its drive change, the secant stage is adaptive-frf
        with this step (default 1).
    inner_iter : int
        Offline iterations on the model per test (adaptive-frf on the model; default 20).
    structure : {"auto", "one-path", "two-path"}
        The Lur'e structure (:func:`~dfid_fmi.identify.lure.fit_lure`).
    n_alt : int, optional
        Alternations of the Lur'e fit (default: :func:`~dfid_fmi.identify.lure.fit_lure`'s, 12 for one channel,
        8 for several).
    margin_db : float
        The model is used only while its free run predicts every record at least this much better than
        the linear model [dB] (default 10): where the model pays on the zoo it fits the identification
        record far better than that, and a model that fits only a little better (a static nonlinearity on a
        hysteretic plant) makes first tests worse than the secant stage's.
    gain_db : float
        Hand over to the secant stage for good when a model-based test gains less than this on the best
        dynamic NEE so far (the log's ``nee_dyn_db``) [dB] (default 6).
    solve_db : float
        A model-based step needs the offline iteration to reach this dynamic NEE on the goal [dB]
        (default −20); otherwise the test is the secant stage's.
    linear_ok_db : float
        No model stage when the linear model already predicts fresh data this well
        (``model.quality["fresh"]`` at or below it [dB], default −30): its first step then leaves about that
        error and the secant stage finishes in a test or two, while the Lur'e model, which fits the
        identification record better even on a linear plant (its feedback path lengthens the FIR's tail),
        can cost a test there (the zoo's lightly damped plant).
    predict_check : bool
        Hand over when the model predicted its last test no better than the linear model (default True).
    refit : bool
        Refit the Lur'e model on the identification record and every test before each step (default True).
    retry_tests : int
        A model that fails the check is refitted with each of the next this many tests before the hand-over
        (default 2; 0: a model that fails at set-up is never used).
    max_samples : int
        No model stage for records longer than this [rows] (default 200 000: 200 s at 1 kHz): the model's free
        run costs O(rows × taps) per offline iteration.
    lure : LureModel, optional
        A fitted model (default: fitted on ``id_data`` at set-up).
    id_data : list of (drive, response)
        The identification record(s) (``make_law`` takes the one the model keeps).
    """

    name = "lure-model"
    objects = ("lure", "id_data")
    scale_recovers = True

    def __init__(self, step: float = 1.0, inner_iter: int = 20, structure: str = "auto", n_alt: int | None = None,
                 margin_db: float = 10.0, gain_db: float = 6.0, solve_db: float = -20.0, linear_ok_db: float = -30.0,
                 predict_check: bool = True, refit: bool = True, max_samples: int = 200_000, retry_tests: int = 2,
                 lure=None, id_data=None):
        super().__init__()
        self.step = check_step(step, self.name)
        if isinstance(inner_iter, bool) or not isinstance(inner_iter, (int, np.integer)) or inner_iter < 1:
            raise DfidConfigError(f"lure-model: inner_iter must be an integer >= 1, got {inner_iter!r}",
                                  field="inner_iter")
        if structure not in ("auto", "one-path", "two-path"):
            raise DfidConfigError(f"lure-model: structure must be 'auto', 'one-path' or 'two-path', got {structure!r}",
                                  field="structure")
        if n_alt is not None and (isinstance(n_alt, bool) or not isinstance(n_alt, (int, np.integer)) or n_alt < 1):
            raise DfidConfigError(f"lure-model: n_alt must be an integer >= 1, got {n_alt!r}", field="n_alt")
        for name, value in (("margin_db", margin_db), ("gain_db", gain_db), ("solve_db", solve_db),
                            ("linear_ok_db", linear_ok_db)):
            if not np.isfinite(value):
                raise DfidConfigError(f"lure-model: {name} must be a finite number [dB], got {value!r}", field=name)
        self.inner_iter, self.structure, self.n_alt = int(inner_iter), structure, \
            None if n_alt is None else int(n_alt)
        self.margin_db, self.gain_db, self.solve_db = float(margin_db), float(gain_db), float(solve_db)
        self.linear_ok_db = float(linear_ok_db)
        self.predict_check = bool(predict_check)
        if isinstance(max_samples, bool) or not isinstance(max_samples, (int, np.integer)) or max_samples < 1:
            raise DfidConfigError(f"lure-model: max_samples must be an integer >= 1, got {max_samples!r}",
                                  field="max_samples")
        self.max_samples = int(max_samples)
        if isinstance(retry_tests, bool) or not isinstance(retry_tests, (int, np.integer)) or retry_tests < 0:
            raise DfidConfigError(f"lure-model: retry_tests must be an integer >= 0, got {retry_tests!r}",
                                  field="retry_tests")
        self.retry_tests = int(retry_tests)
        self.refit = bool(refit)
        self.lure = lure
        self.id_data = [(_columns(u), _columns(y)) for u, y in (id_data or [])]

    @classmethod
    def from_options(cls, options, *, rig=None, model=None):
        """Settings plus the identification record ``model`` keeps (``model.data``: identified models keep it, in
        memory and in their ``.npz`` file), and the white level pilot's when the identification used a drive-shaped
        excitation (``model.pilot_data``: the two records cover the target's regime and a broad one). A model
        without one gets no model stage: the record is not played again, which would cost a rig its
        identification time."""
        settings, objects = cls.split_objects(options)
        cls.check_options(settings)
        data = getattr(model, "data", None) if model is not None else None
        if "id_data" not in objects and "lure" not in objects and data is not None:
            pilot = getattr(model, "pilot_data", None)
            objects["id_data"] = [data] + ([pilot] if pilot is not None else [])
        return cls(**settings, **objects)

    def _no_model_stage(self, model, target):
        """Why there is no model stage (a sentence), or None."""
        unknowns = model.n_taps * model.taps.shape[2]
        if model.taps.shape[1:] != (1, 1) and self.lure is None and unknowns > MAX_MIMO_UNKNOWNS:
            return (f"the Lur'e model's FIR solve with {model.taps.shape[2]} inputs x {model.n_taps} taps = {unknowns} "
                    f"unknowns is more than the {MAX_MIMO_UNKNOWNS} the model stage is bounded to")
        if self.linear_good:
            return (f"the linear model predicts fresh data to {model.quality['fresh']:.1f} dB "
                    f"(linear_ok_db = {self.linear_ok_db:g})")
        if self.lure is None and not self.id_data:
            return "no identification record (the model keeps none: made by hand, or saved by an older version)"
        if self.lure is None and max(u.size for u, _ in self.id_data) > self.max_samples \
                or target.shape[0] > self.max_samples:
            return f"records longer than max_samples = {self.max_samples} rows (the free run costs O(rows x taps))"
        return None

    def _setup(self, model, target):
        from ..identify.lure import fit_lure

        self.target = target
        self.siso = model.taps.shape[1:] == (1, 1)
        y0 = np.zeros(model.taps.shape[1]) if model.operating_point is None else \
            np.asarray(model.operating_point, dtype=np.float64).reshape(-1)
        self.y0 = float(y0[0]) if self.siso else y0
        fresh = (model.quality or {}).get("fresh")
        self.linear_good = fresh is not None and bool(np.isfinite(fresh)) and fresh <= self.linear_ok_db
        self.no_model_reason = self._no_model_stage(model, target)
        if self.lure is None and self.no_model_reason is None:
            self.lure = self._fit(self.id_data)
        self.secant = AdaptiveInverseFRF(step=self.step)
        self.secant.setup(model, target, self.mask)
        self.tests: list = []            # (drive, response) of every test seen, the zero-drive test included
        self.stage = "model"
        self.best_db = np.inf
        self.last_was_model = False
        self.stages = ""                 # one letter per correction: M (model step), S (secant step)
        self.checks: list = []           # per correction: (model's free-run NEE, linear model's NEE) [dB], mean
        self.inner_db: list = []         # per model step: the offline iteration's NEE on the goal [dB]
        self.kept_previous = 0           # refits that failed their check, the previous model kept instead
        self.predicted_db: list = []     # per model-stage test: (Lur'e, linear) NEE of its prediction [dB]
        self.failed_left = self.retry_tests       # refits of a failed model left before the hand-over
        if self.no_model_reason is not None:      # nothing to fit, or a linear model good enough: none at all
            self.model_ok = False
            self.stage = "secant"
            return
        self.model_ok = self._judge()
        self._say_failed()

    def _say_failed(self):
        if not self.model_ok and self.no_model_reason is None and not self.stages.count("M"):
            self.no_model_reason = (f"the Lur'e model does not predict its records {self.margin_db:g} dB better than "
                                    "the linear model" if self.checks and self.checks[-1][0] is not None
                                    else "the Lur'e model's free run diverges on its records")
        elif self.model_ok:
            self.no_model_reason = None

    #: progress lines on stderr for a slow Lur'e fit or offline solve (``dfid run`` sets it)
    progress = False

    def _fit(self, records):
        from ..progress import slow_step
        from ..identify.lure import fit_lure

        model = self.model
        if self.siso:
            records = [(u[:, 0], y[:, 0]) for u, y in records]
        with slow_step(f"lure-model: fitting the Lur'e model to {len(records)} record(s)", enabled=self.progress):
            # a rational model's taps run as long as the longest record it predicts: the Lur'e fit's own FIR
            # is the least-squares length the identification fitted, and no longer than its shortest record
            q = min(model.n_taps, ((model.info or {}).get("auto") or {}).get("n_taps") or model.n_taps,
                    min(np.shape(u)[0] for u, _ in records))
            return fit_lure(records, q, model.step_size, self.y0,
                            g0=model.taps[:q, 0, 0] if self.siso else model.taps[:q],
                            structure=self.structure if self.siso else "one-path", n_alt=self.n_alt)

    def _judge(self) -> bool:
        """Does the Lur'e model predict every record at least ``margin_db`` better than the linear model?"""
        recs = self.id_data + [(u, y) for u, y in self.tests if np.any(u)]
        if not recs:
            return False
        pairs = []
        for u, y in recs:
            sim = self.lure.simulate(u)
            if not np.all(np.isfinite(sim)):
                self.checks.append((None, None))            # the free run diverged
                return False
            lin = self.model.predict(u)
            pairs.append((_nee_dyn_db(sim - y, y), _nee_dyn_db(lin - y, y)))
        own, linear = float(np.mean([a for a, _ in pairs])), float(np.mean([b for _, b in pairs]))
        self.checks.append((round(own, 1), round(linear, 1)))
        return all(a < b - self.margin_db for a, b in pairs)

    def rejected(self, drive, error):
        self.secant.rejected(drive, error)
        self.stage = "secant"

    def reset_memory(self):
        self.secant.reset_memory()

    def _solve(self, goal, u0):
        """Offline adaptive-frf iteration on the Lur'e model towards ``goal`` (K, P), from ``u0`` (K, M):
        (best drive, NEE)."""
        from ..progress import slow_step

        with slow_step(f"lure-model: solving for the next drive on the Lur'e model ({self.inner_iter} offline "
                       "iterations at most)", enabled=self.progress):
            return self._solve_offline(goal, u0)

    def _solve_offline(self, goal, u0):
        law = AdaptiveInverseFRF()
        law.setup(self.model, goal, self.mask)
        u = u0.copy()
        best_db, best_u = np.inf, u0.copy()
        for _ in range(self.inner_iter):
            sim = self.lure.simulate(u)
            if not np.all(np.isfinite(sim)):
                break
            e = goal - sim
            db = _nee_dyn_db(e, goal)
            if db < best_db:
                best_db, best_u = db, u.copy()
            if db < -70.0:
                break
            u = u + law.correction(u, e)
        return best_u, best_db

    def correction(self, drive, error):
        secant_step = self.secant.correction(drive, error)          # it learns from every test
        if self.stage == "secant":                                  # for good: nothing more to keep
            self.stages += "S"
            return secant_step
        db = float(nee_db(error, self.target - self.target.mean(axis=0)))   # the log's nee_dyn_db (one channel)
        gained, self.best_db = self.best_db - db, min(self.best_db, db)
        u = np.array(drive, dtype=np.float64)
        y = self.target - error
        self.tests.append((u, y.copy()))
        if self.stage == "model" and self.last_was_model:
            # the model's own test, predicted before it was played: out of sample, on the target's trajectory
            sim = self.lure.simulate(u)
            lin = self.model.predict(u)
            self.predicted_db.append((round(_nee_dyn_db(sim - y, y), 1) if np.all(np.isfinite(sim)) else None,
                                      round(_nee_dyn_db(lin - y, y), 1)))
            own, linear = self.predicted_db[-1]
            if gained < self.gain_db or own is None or (self.predict_check and own >= linear):
                self.stage = "secant"
        can_refit = self.refit and len(self.tests) > 1 and bool(np.any(u))
        if self.stage == "model" and not self.model_ok and (can_refit or not self.refit):
            if self.failed_left <= 0 or not self.refit:
                self.stage = "secant"                               # for good: no more refits
            else:
                self.failed_left -= 1                               # one more refit, with this test
        if self.stage == "model" and can_refit:
            was_ok = self.model_ok
            previous, self.lure = self.lure, self._fit(self.id_data + [(a, b) for a, b in self.tests if np.any(a)])
            self.model_ok = self._judge()
            if not self.model_ok and was_ok and previous is not None:
                # a refit whose free run diverges (or falls short of the margin) on a record: the model that
                # predicted this test is judged on every record again, the new test included
                self.lure = previous
                self.model_ok = self._judge()
                self.kept_previous += 1
            if self.model_ok:
                self.failed_left = self.retry_tests
            self._say_failed()
        self.last_was_model = False
        if self.stage == "model" and self.model_ok:
            sim = self.lure.simulate(u)
            goal = self.target - (y - sim)                       # the model's error on this test added
            new_u, inner_db = self._solve(goal, u)
            self.inner_db.append(round(inner_db, 1))
            if inner_db <= self.solve_db:
                self.last_was_model = True
                self.stages += "M"
                return self.step * (new_u - u)
        self.stages += "S"
        return secant_step

    def describe(self):
        lure = self.lure
        return {**super().describe(), "inner_iter": self.inner_iter, "structure": self.structure,
                "n_alt": self.n_alt, "margin_db": self.margin_db, "gain_db": self.gain_db, "solve_db": self.solve_db,
                "linear_ok_db": self.linear_ok_db, "predict_check": self.predict_check, "refit": self.refit,
                "max_samples": self.max_samples, "retry_tests": self.retry_tests, "stages": getattr(self, "stages", ""),
                "model_stage": "used" if getattr(self, "no_model_reason", None) is None
                else f"none: {self.no_model_reason}",
                "structure_used": None if lure is None else lure.structure,
                "model_fit_db": None if lure is None or not np.isfinite(lure.info.get("fit_db", np.inf))
                else float(lure.info["fit_db"]),
                "checks_db": [list(c) for c in getattr(self, "checks", [])],
                "inner_db": list(getattr(self, "inner_db", [])),
                "kept_previous": int(getattr(self, "kept_previous", 0)),
                "predicted_db": [list(c) for c in getattr(self, "predicted_db", [])]}

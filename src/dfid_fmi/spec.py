"""One run specification shared by ``dfid run``, campaign cases and ``dfid paper``.

A :class:`RunSpec` is made of a :class:`PlantSpec` (which FMU, which channels, start values,
step, drive limits), a :class:`TargetSpec` (a file or a preset), an :class:`IdentificationSpec`
(how to get the linear model when none is given), a :class:`LawSpec` (the update law and its
options), a :class:`~dfid_fmi.iterate.stopping.StopRule` and a
:class:`~dfid_fmi.iterate.stopping.Rollback`. Every spec is frozen and validated when it is
built: a bad field raises :class:`~dfid_fmi.errors.DfidConfigError` whose ``field`` names it
(a campaign loader turns that into the file, line and key). The allowed choices come from the
registries that define them: :data:`dfid_fmi.identify.METHODS`, :data:`dfid_fmi.iterate.LAWS`,
:data:`dfid_fmi.targets.PRESETS`, :data:`dfid_fmi.io.DRIVE_FORMATS`.

:func:`open_rig` opens a plant, :func:`resolve_fmu` finds an FMU file, and :func:`execute`
runs one spec and writes every output file.
"""

from __future__ import annotations

import dataclasses
import functools
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import DfidConfigError
from .identify.excitation import check_band
from .iterate import DEFAULT_LAW
from .iterate.log import PREDICTED_LIMIT, RESPONSE_LIMIT
from .iterate.stopping import Rollback, StopRule
from .rig.replay import ReplayRig

__all__ = ["PlantSpec", "TargetSpec", "IdentificationSpec", "LawSpec", "RunSpec", "resolve_fmu", "open_rig",
           "load_target", "identify_model", "with_noise", "execute", "check_target", "RunOutcome", "write_json"]


def _fail(field_: str, message: str):
    raise DfidConfigError(f"{field_}: {message}", field=field_)


def _positive(value, field_: str, *, integer: bool = False, allow_none: bool = False):
    if value is None and allow_none:
        return None
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    if not ok or not np.isfinite(value) or value <= 0 or (integer and int(value) != value):
        _fail(field_, f"must be a positive {'integer' if integer else 'number'}, got {value!r}")
    return int(value) if integer else float(value)


def _names(value, field_: str):
    if value is None:
        return None
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, (list, tuple)) or not value or not all(isinstance(v, str) and v for v in value):
        _fail(field_, f"must be a non-empty list of variable names, got {value!r}")
    if len(set(value)) != len(value):
        _fail(field_, f"names a channel twice: {list(value)}")
    return tuple(value)


# --------------------------------------------------------------------------- plant

def resolve_fmu(text, base_dir=None) -> Path:
    """An FMU path (relative to ``base_dir`` if given), or a bundled model name (built when missing).

    Raises
    ------
    DfidConfigError
        Neither a file nor a bundled model name (field ``fmu``).
    """
    from .bundled import BUNDLED_MODELS, bundled_fmu

    text = str(text)
    p = Path(text) if base_dir is None else Path(base_dir) / text
    if p.is_file():
        return p.resolve()
    if p.suffix == "" and text.lower() in BUNDLED_MODELS:
        return bundled_fmu(text.lower(), min(BUNDLED_MODELS[text.lower()]))     # FMI 2.0 where both exist
    where = f" ({p})" if str(p) != text else ""
    names = ", ".join(n for n in _PUBLIC_MODELS if n in BUNDLED_MODELS)
    _fail("fmu", f"{text!r}{where} is a folder, not an FMU file, nor a bundled model name ({names}, ...)" if p.is_dir()
          else f"{text!r} is neither an FMU file{where} nor a bundled model name ({names}, ...)")


#: bundled models named in the message of an unknown --fmu (the others are test plants)
_PUBLIC_MODELS = ("suspension", "halfcar", "fullcar")


def _description(path: Path):
    """The FMU's model description, read once per file version (path, size, mtime)."""
    st = path.stat()
    return _read_description(str(path), st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=32)
def _read_description(path: str, size: int, mtime_ns: int):
    from .rig.fmu import read_fmu_description

    return read_fmu_description(path)


def _variables(path: Path, start: dict):
    """The FMU's :class:`~dfid_fmi.rig.variables.VariableTable` (the rig's own channel rules)."""
    from .rig.variables import VariableTable

    return VariableTable(_description(path), f"FMU {path.name}", start)


@dataclass(frozen=True)
class PlantSpec:
    """A plant: an FMU and how to play it.

    Parameters
    ----------
    fmu : str
        FMU path (relative to ``base_dir``) or a bundled model name (``suspension``, ``halfcar``, ``fullcar``).
    inputs, outputs : sequence of str, optional
        Channels (default: every real input / output the FMU declares; for ``dfid run`` the
        outputs default to the target file's columns).
    step_size : float, optional
        Communication step [s] (default: the FMU's default experiment).
    start : dict, optional
        Start values of parameters, ``{name: value}``.
    limits : dict, optional
        Drive limits ``{"amplitude" | "rate" | "rms": number or {input: number}}``
        (:class:`~dfid_fmi.iterate.DriveLimits`).
    base_dir : str, optional
        Folder that a relative ``fmu`` path is relative to.
    """

    fmu: str
    inputs: tuple | None = None
    outputs: tuple | None = None
    step_size: float | None = None
    start: dict = field(default_factory=dict)
    limits: dict = field(default_factory=dict)
    base_dir: str | None = None
    path: Path = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        set_ = object.__setattr__
        if not isinstance(self.fmu, (str, Path)) or not str(self.fmu):
            _fail("fmu", f"must be a path or a bundled model name, got {self.fmu!r}")
        set_(self, "path", resolve_fmu(self.fmu, self.base_dir))
        set_(self, "inputs", _names(self.inputs, "inputs"))
        set_(self, "outputs", _names(self.outputs, "outputs"))
        set_(self, "step_size", _positive(self.step_size, "step_size", allow_none=True))
        if not isinstance(self.start, dict):
            _fail("start", f"must be a table of parameter = value, got {self.start!r}")
        set_(self, "start", dict(self.start))
        self._check_variables()
        set_(self, "limits", self._checked_limits())

    def _check_variables(self):
        from .errors import VariableError

        try:
            table = _variables(self.path, self.start)
        except VariableError as exc:          # a structural parameter that cannot size its arrays
            _fail("start", str(exc))
        for name, value in self.start.items():
            try:
                table.start_plan({name: value})
            except VariableError as exc:
                _fail(f"start.{name}", str(exc))
        for kind, names in (("input", self.inputs), ("output", self.outputs)):
            if names:
                try:
                    table.select(names, kind)
                except VariableError as exc:
                    _fail(f"{kind}s", str(exc))

    def _checked_limits(self) -> dict:
        from .iterate import DriveLimits

        if not isinstance(self.limits, dict):
            _fail("limits", f"must be a table {{amplitude | rate | rms = ...}}, got {self.limits!r}")
        for key, value in self.limits.items():
            if key not in ("amplitude", "rate", "rms"):
                _fail(f"limits.{key}", "unknown limit; limits: ['amplitude', 'rate', 'rms']")
            values = value.values() if isinstance(value, dict) else [value]
            for v in values:
                _positive(v, f"limits.{key}")
            if isinstance(value, dict):         # checked here, before any folder is made (default: the FMU's inputs)
                inputs = self.inputs if self.inputs is not None else tuple(
                    c.name for c in _variables(self.path, self.start).channels("input"))
                for name in value:
                    if name not in inputs:
                        _fail(f"limits.{key}.{name}", f"is not one of the inputs {list(inputs)}")
        DriveLimits(**self.limits)
        return dict(self.limits)

    def has_inputs(self) -> bool:
        """Whether the plant has an input channel (the given ones, or a real input of the FMU)."""
        if self.inputs:
            return True
        return bool(_variables(self.path, self.start).channels("input"))

    def drive_limits(self):
        """The :class:`~dfid_fmi.iterate.DriveLimits`, or None when no limit is set."""
        from .iterate import DriveLimits

        return DriveLimits(**self.limits) if self.limits else None

    def units(self) -> dict:
        """``{variable name: unit}`` as the FMU declares them ('' when none)."""
        return {v.name: (v.unit or "") for v in _description(self.path).modelVariables}


def open_rig(plant: PlantSpec):
    """An :class:`~dfid_fmi.rig.FmuRig` for a plant spec (a context manager; drive limits are the loop's)."""
    from .rig import FmuRig

    kwargs = {"step_size": plant.step_size} if plant.step_size is not None else {}
    return FmuRig(plant.path, inputs=plant.inputs, outputs=plant.outputs, start_values=plant.start or None, **kwargs)


# --------------------------------------------------------------------------- target

@dataclass(frozen=True)
class TargetSpec:
    """A target: a time-history file, or a synthetic preset.

    Parameters
    ----------
    file : str, optional
        CSV (``time`` + one column per output) or RPC III (.rsp/.tim) file.
    resample : bool
        Interpolate a file at another step onto the rig's.
    preset : str, optional
        A :data:`dfid_fmi.targets.PRESETS` name; a plant with P outputs gets P independent
        signals (seeds ``seed`` .. ``seed + P − 1``).
    seed, duration_s, options
        Preset seed, length [s] and extra keywords of :func:`~dfid_fmi.targets.suspension_target`.
    base_dir : str, optional
        Folder that a relative ``file`` is relative to.
    """

    file: str | None = None
    resample: bool = False
    preset: str | None = None
    seed: int = 0
    duration_s: float = 25.0
    options: dict = field(default_factory=dict)
    base_dir: str | None = None

    def __post_init__(self):
        from .targets import PRESETS

        if (self.file is None) == (self.preset is None):
            _fail("file", "give exactly one of a target file or a preset")
        if self.file is not None:
            p = Path(self.file) if self.base_dir is None else Path(self.base_dir) / self.file
            if not p.is_file():
                _fail("file", f"target file not found: {p}")
            object.__setattr__(self, "file", str(p.resolve()))
        elif not isinstance(self.preset, str) or self.preset not in PRESETS:
            _fail("preset", f"unknown preset {self.preset!r}; presets: {sorted(PRESETS)}")
        if not isinstance(self.resample, bool):
            _fail("resample", f"must be true or false, got {self.resample!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            _fail("seed", f"must be an integer, got {self.seed!r}")
        _positive(self.duration_s, "duration_s")
        if not isinstance(self.options, dict):
            _fail("options", f"must be a table, got {self.options!r}")

    def columns(self) -> list[str] | None:
        """The channel names a target file holds (None for a preset)."""
        if self.file is None:
            return None
        from .io import read_channel_names

        return list(read_channel_names(self.file))


def load_target(spec: TargetSpec, rig) -> np.ndarray:
    """The target (K, P) on the rig's time grid, one column per rig output."""
    from .targets import load_target_csv, preset_target

    if spec.file is not None:
        _, d = load_target_csv(spec.file, rig.outputs, rig.step_size, resample=spec.resample)
        return d
    return np.hstack([preset_target(spec.preset, spec.duration_s, rig.step_size, seed=spec.seed + j, **spec.options)
                      for j in range(len(rig.outputs))])


# --------------------------------------------------------------------------- identification

@dataclass(frozen=True)
class IdentificationSpec:
    """How the linear model is identified when none is given.

    Parameters
    ----------
    method : str
        One of :data:`dfid_fmi.identify.METHODS` (default ``"ls"``).
    rms : float or sequence of float, optional
        Excitation RMS per input (input units). None (default): band, level and FIR length are
        derived from the target (:func:`~dfid_fmi.identify.auto.model_for_target`), as
        ``dfid run`` does.
    band_hz : (float, float), optional
        Excitation band [Hz] with a given ``rms`` (default 0–40 Hz).
    duration_s : float, optional
        Excitation length [s] (default: 60 s with a given ``rms``; derived from the target,
        whatever fits ``budget_s`` of rig time).
    budget_s : float, optional
        Rig time [s] a target-derived identification may take (probe, pilot, excitation, validation);
        default :data:`~dfid_fmi.identify.auto.BUDGET_PER_INPUT_S` per input.
    excitation : {"auto", "white", "test-level"}
        A target-derived identification's excitation: white noise in the target's band at the level that
        gives the target's response RMS, noise with the spectrum and level of the drive the target needs,
        estimated through a low-level white pilot, or (``"auto"``, default) white unless its level would
        overdrive the rig (:func:`~dfid_fmi.identify.auto.model_for_target`).
    n_taps : int, optional
        FIR length (default: from the pulse response when derived, else 1000).
    epochs, mu_n, nperseg, seed
        LMS epochs and step, Welch segment of the FRF methods, excitation seed.
    """

    method: str = "ls"
    rms: object = None
    band_hz: tuple | None = None
    duration_s: float | None = None
    budget_s: float | None = None
    excitation: str = "auto"
    n_taps: int | None = None
    epochs: int = 100
    mu_n: float = 0.5
    nperseg: int = 8192
    seed: int = 0

    def __post_init__(self):
        from .identify import METHODS

        if self.method not in METHODS:
            _fail("method", f"unknown identification method {self.method!r}; methods: {list(METHODS)}")
        if self.rms is not None:
            for r in np.atleast_1d(self.rms) if not isinstance(self.rms, (int, float)) else [self.rms]:
                _positive(r, "rms")
        object.__setattr__(self, "band_hz", None if self.band_hz is None else check_band(self.band_hz))
        _positive(self.duration_s, "duration_s", allow_none=True)
        _positive(self.budget_s, "budget_s", allow_none=True)
        from .identify.auto import EXCITATIONS

        if self.excitation not in EXCITATIONS:
            _fail("excitation", f"unknown excitation {self.excitation!r}; excitations: {list(EXCITATIONS)}")
        _positive(self.n_taps, "n_taps", integer=True, allow_none=True)
        _positive(self.epochs, "epochs", integer=True)
        if not (isinstance(self.mu_n, (int, float)) and 0 < self.mu_n < 2):
            _fail("mu_n", f"must be in (0, 2), got {self.mu_n!r}")
        _positive(self.nperseg, "nperseg", integer=True)
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            _fail("seed", f"must be an integer, got {self.seed!r}")

    @property
    def from_target(self) -> bool:
        """Whether band, level and FIR length are derived from the target."""
        return self.rms is None and self.method != "linearize"


def identify_model(spec: IdentificationSpec, rig, target, *, progress: bool = True, limits=None):
    """The :class:`~dfid_fmi.identify.LinearModel` a spec asks for, on ``rig`` for ``target``.

    A target-derived identification plays nothing beyond ``limits`` (a :class:`~dfid_fmi.iterate.DriveLimits`)
    and the input ranges the rig declares."""
    from .identify import identify
    from .identify.auto import model_for_target

    if spec.from_target:
        return model_for_target(rig, target, method=spec.method, duration_s=spec.duration_s, seed=spec.seed,
                                n_taps=spec.n_taps, progress=progress, budget_s=spec.budget_s, limits=limits,
                                excitation=spec.excitation)
    return identify(rig, spec.method, rms=spec.rms, band_hz=spec.band_hz or (0.0, 40.0),
                    duration_s=60.0 if spec.duration_s is None else spec.duration_s,
                    n_taps=spec.n_taps or 1000, epochs=spec.epochs, mu_n=spec.mu_n, nperseg=spec.nperseg,
                    seed=spec.seed, progress=progress)


# --------------------------------------------------------------------------- law and run

@dataclass(frozen=True)
class LawSpec:
    """An update law by its registered name (:data:`dfid_fmi.iterate.LAWS`) and its options."""

    name: str = DEFAULT_LAW
    options: dict = field(default_factory=dict)

    def __post_init__(self):
        from .iterate import law_class

        cls = law_class(self.name)
        if not isinstance(self.options, dict):
            _fail("options", f"must be a table of law options, got {self.options!r}")
        cls.validate_options(self.options)

    def make(self, *, rig=None, model=None):
        """The law (see :func:`~dfid_fmi.iterate.make_law`)."""
        from .iterate import make_law

        return make_law(self.name, rig=rig, model=model, **self.options)


@dataclass(frozen=True)
class RunSpec:
    """Everything one DFID run needs.

    Parameters
    ----------
    plant, target : PlantSpec, TargetSpec
    law : LawSpec
    identification : IdentificationSpec
        Used when no ``model`` is given.
    model : str, optional
        A saved :class:`~dfid_fmi.identify.LinearModel` (.npz).
    stop, rollback : StopRule, Rollback
    slices : sequence of (t0, t1)
        Adapt only inside these intervals [s].
    noise_db : float, optional
        Seeded sensor noise at this SNR [dB re the target's dynamic RMS] (``noise_seed``).
    damage_exponent : float or None
        Basquin exponent of the logged pseudo-damage ratio.
    drive_format : str
        One of :data:`dfid_fmi.io.DRIVE_FORMATS`: also write ``drive.drv`` (float or int16).
    drive0 : str, optional
        Initial drive file (CSV with ``time`` first, or RPC III ``.drv``), one column per input
        (default: zeros, the rig at rest).
    srs_damping : float, optional
        Also log the shock-response-spectrum error at this damping ratio (shock-like targets).
    ramp : (float, float), optional
        Level ramp-up ``(start_db, step_db)`` (see :func:`~dfid_fmi.iterate.run_dfid`).
    abort_response : dict, optional
        ``{output: limit}`` (|y| <= limit) or ``{output: (low, high)}``: a test whose response
        leaves these ends the run, and a drive predicted to leave them is not played
        (:class:`~dfid_fmi.iterate.limits.ResponseLimits`).
    target_shift : int or dict, optional
        Shift the target by this many samples before the run, for every channel or ``{output: N}``:
        ``shifted[k] = target[k − N]``, so ``−1`` moves every sample one row earlier (the vacated rows
        repeat the edge sample); ``−1`` aligns a target made with ``fmpy.simulate_fmu`` on its
        feedthrough channels with this project's sample convention (:mod:`dfid_fmi.alignment`).
    """

    plant: PlantSpec
    target: TargetSpec
    law: LawSpec = field(default_factory=LawSpec)
    identification: IdentificationSpec = field(default_factory=IdentificationSpec)
    model: str | None = None
    stop: StopRule = field(default_factory=StopRule)
    rollback: Rollback = field(default_factory=Rollback)
    slices: tuple = ()
    noise_db: float | None = None
    noise_seed: int = 0
    damage_exponent: float | None = 5.0
    drive_format: str = "csv"
    drive0: str | None = None
    abort_response: dict = field(default_factory=dict)
    ramp: tuple | None = None
    srs_damping: float | None = None
    target_shift: object = 0

    def __post_init__(self):
        from .io import DRIVE_FORMATS
        from .iterate.limits import ResponseLimits

        set_ = object.__setattr__
        if not self.plant.has_inputs():
            _fail("inputs", f"{self.plant.path.name} has no Float64/Float32 input: a DFID run iterates a drive, so the "
                            "plant needs at least one input (FmuRig still plays it for its outputs)")
        if self.plant.outputs is None and self.target.file is not None:
            set_(self, "plant", dataclasses.replace(self.plant, outputs=tuple(self.target.columns())))
        if self.model is not None and not Path(self.model).is_file():
            _fail("model", f"model file not found: {self.model}")
        slices = []
        for s in self.slices or ():
            try:
                a, b = (float(v) for v in s)
            except (TypeError, ValueError):
                _fail("slices", f"must be [t0, t1] pairs in seconds, got {s!r}")
            if not (np.isfinite(a) and np.isfinite(b) and 0 <= a < b):
                _fail("slices", f"must be [t0, t1] pairs with 0 <= t0 < t1, got {s!r}")
            slices.append((a, b))
        set_(self, "slices", tuple(slices))
        if self.noise_db is not None and not (isinstance(self.noise_db, (int, float)) and np.isfinite(self.noise_db)):
            _fail("noise_db", f"must be a number (dB), got {self.noise_db!r}")
        _positive(self.damage_exponent, "damage_exponent", allow_none=True)
        if self.stop.damage_band is not None and self.damage_exponent is None:
            _fail("damage_band", "needs damage_exponent")
        if self.drive_format not in DRIVE_FORMATS:
            _fail("drive_format", f"must be one of {list(DRIVE_FORMATS)}, got {self.drive_format!r}")
        if self.drive0 is not None:
            if not Path(self.drive0).is_file():
                _fail("drive0", f"initial drive file not found: {self.drive0}")
            set_(self, "drive0", str(Path(self.drive0).resolve()))
        limits = ResponseLimits(self.abort_response or {})
        if self.plant.outputs is not None:
            limits.check_names(self.plant.outputs)
        set_(self, "abort_response", {k: list(v) for k, v in limits.bounds.items()})
        if self.srs_damping is not None and not (isinstance(self.srs_damping, (int, float))
                                                 and 0 < self.srs_damping < 1):
            _fail("srs_damping", f"must be a damping ratio in (0, 1), got {self.srs_damping!r}")
        if self.stop.accept and "srs_db" in self.stop.accept and self.srs_damping is None:
            _fail("accept", "the srs_db criterion needs srs_damping (--srs)")
        self._check_target_shift()
        if self.ramp is not None:
            from .iterate.loop import ramp_levels

            ramp_levels(self.ramp)
            set_(self, "ramp", tuple(float(v) for v in self.ramp))

    def _check_target_shift(self):
        """``target_shift`` as an int or ``{output: int}``, checked against the outputs and a target file's rows."""
        from .alignment import parse_shift

        value = self.target_shift
        if isinstance(value, dict):
            value = {str(k): v for k, v in value.items()}
        outputs = self.plant.outputs or (tuple(value) if isinstance(value, dict) else ())
        rows = None
        if self.target.file is not None and (value if not isinstance(value, dict) else any(value.values())):
            from .io import read_timeseries

            rows = len(read_timeseries(self.target.file)[0])
        parse_shift(value, outputs, rows)
        if isinstance(value, dict):
            value = {k: int(v) for k, v in value.items()}
        else:
            value = int(value)
        object.__setattr__(self, "target_shift", value)

    def target_shifts(self, outputs, n_rows: int) -> np.ndarray:
        """The per-output shifts (P,) for a target of ``n_rows`` rows (:func:`~dfid_fmi.alignment.parse_shift`)."""
        from .alignment import parse_shift

        return parse_shift(self.target_shift, outputs, n_rows)

    def response_limits(self):
        """The abort limits as :class:`~dfid_fmi.iterate.limits.ResponseLimits`, or None."""
        from .iterate.limits import ResponseLimits

        return ResponseLimits(self.abort_response) if self.abort_response else None

    @classmethod
    def from_dict(cls, d: dict) -> "RunSpec":
        """The spec :meth:`to_dict` described (validated again), e.g. from a run folder's ``run.json``."""
        try:
            d = dict(d)
            parts = {"plant": PlantSpec(**d.pop("plant")), "target": TargetSpec(**d.pop("target")),
                     "law": LawSpec(**d.pop("law")), "identification": IdentificationSpec(**d.pop("identification")),
                     "stop": StopRule(**d.pop("stop")), "rollback": Rollback(**d.pop("rollback"))}
            if d.get("slices"):
                d["slices"] = tuple(tuple(x) for x in d["slices"])
            return cls(**parts, **d)
        except (KeyError, TypeError) as exc:
            raise DfidConfigError(f"not a run specification written by this version: {exc}", field="spec") from None

    def to_dict(self) -> dict:
        """A JSON-serializable description (for summaries and content hashes)."""
        d = dataclasses.asdict(self)
        d["plant"]["fmu"] = str(d["plant"].pop("path"))
        d["plant"].pop("base_dir", None)
        d["target"].pop("base_dir", None)
        return d


@dataclass
class RunOutcome:
    """What :func:`execute` returns: the summary written to ``summary.json``, the result and the model."""

    summary: dict
    result: object
    model: object

    @property
    def status(self) -> str:
        return self.summary["status"]


def execute(spec: RunSpec, out_dir, *, rig=None, model=None, target=None, law=None, drive0=None,
            keep_responses: bool = False, progress: bool = True, resume: bool = False,
            overwrite: bool = False) -> RunOutcome:
    """Run one spec and write every output file into ``out_dir`` (a :class:`~dfid_fmi.runfolder.RunFolder`).

    Before anything is played the folder is checked (writable, room for the planned files, not
    holding another run) and so is the target (finite, plausible, long enough, with dynamic
    content). Every completed test is then on disk before the next is played: ``tests/``, the
    log, the best drive so far, ``state.json``. At the end: ``response.csv``, ``target.csv``,
    ``drive.drv`` (with the FMU's units, when ``drive_format`` asks) and ``summary.json``. A rig
    failure mid-run keeps everything played before it (status ``aborted``); Ctrl-C too (status
    ``interrupted``, then :class:`~dfid_fmi.errors.DfidInterrupted` is raised again).

    Parameters
    ----------
    spec : RunSpec
    out_dir : path
    rig, model, target, law : optional
        Ready objects to use instead of opening / identifying / loading / building them from the
        spec (a campaign shares models between cases; ``dfid paper`` shares rigs, models and
        inverse designs between runs).
    drive0 : ndarray (K, M), optional
        Initial drive (default: ``spec.drive0``'s file, else zeros).
    keep_responses : bool
        Keep every test's drive and response in ``outcome.result``.
    progress : bool
        Progress lines on stderr.
    resume : bool
        Continue the run in ``out_dir`` from its last completed test: the recorded tests are
        replayed (not played again) and the run goes on exactly as if never interrupted.
    overwrite : bool
        Empty ``out_dir`` of another run's files first (else such a folder is refused).

    Raises
    ------
    FolderBusyError
        Another process is writing (or reading) ``out_dir``: its lock names the process.
    """
    from .runfolder import RunFolder

    folder = RunFolder(out_dir)
    with folder.session():          # the folder's lock for the whole run; a refused run leaves no half-made folder
        return _execute(spec, folder, rig=rig, model=model, target=target, law=law, drive0=drive0,
                        keep_responses=keep_responses, progress=progress, resume=resume, overwrite=overwrite)


def _execute(spec, folder, *, rig, model, target, law, drive0, keep_responses, progress, resume, overwrite):
    import contextlib
    import time

    out = folder.path
    t0 = time.perf_counter()
    with contextlib.ExitStack() as stack:
        if rig is None:
            from ._progress import slow_step

            with slow_step(f"run: opening {spec.plant.path.name} (and checking that it plays repeatably)",
                           enabled=progress):
                rig = stack.enter_context(open_rig(spec.plant))
        if target is None:
            target = load_target(spec.target, rig)
        check_target(target, rig.outputs, rig.step_size, where=spec.target.file or f"preset {spec.target.preset}")
        from .memory import check_run_memory

        check_run_memory(target.shape[0], len(rig.inputs), len(rig.outputs), progress=progress,
                         where=str(spec.target.file or f"preset {spec.target.preset}"),
                         kept_tests=spec.stop.max_iter + 1 if keep_responses else 0)
        shifts = spec.target_shifts(rig.outputs, target.shape[0])
        if np.any(shifts):
            from .alignment import shift_target

            target = shift_target(target, shifts)
        if drive0 is None and spec.drive0 is not None:
            drive0 = _read_drive0(spec.drive0, rig, target.shape[0])
        done = folder.claim(_fingerprint(spec, target, drive0, model, law), spec.to_dict(), resume=resume,
                            overwrite=overwrite)
        folder.check_space(_planned_bytes(spec, target, rig))
        _write_target(out, rig, target)
        rig = with_noise(spec, rig, target)
        if model is None and done:
            model = folder.saved_model()
        if model is None:
            model = _model_for(spec, rig, target, progress)
        model.save(out / "model.npz")
        law = law or spec.law.make(rig=rig, model=model)
        if hasattr(law, "progress"):   # a law with slow offline steps says them (lure-model)
            law.progress = progress
        play_rig = rig
        if done:
            drives, responses = folder.recorded(done)
            play_rig = ReplayRig(rig, drives, responses, plays_after=folder.state.get("rig_plays"))
            if progress:
                print(f"resuming {out}: replaying {done} recorded test(s), then playing from test {done} on",
                      file=sys.stderr, flush=True)
        lag = {}
        result, status, error = _iterate(spec, play_rig, target, law, model, drive0, folder, keep_responses,
                                         progress, counter=rig, lag=lag)
    _write_outputs(spec, result, out)
    summary = _summary(spec, result, model, status, error, time.perf_counter() - t0)
    summary["target_shift"] = spec.target_shift
    summary["target_lag"] = lag or None
    if isinstance(play_rig, ReplayRig):   # a resumed run: its first tests came from the record, not the rig
        summary["resume"] = {"recorded_tests": len(play_rig.drives), "replayed_tests": int(play_rig.replayed)}
    write_json(out / "summary.json", summary)
    folder.finish(summary["status"])
    outcome = RunOutcome(summary=summary, result=result, model=model)
    if status == "interrupted":
        from .errors import DfidInterrupted

        raise DfidInterrupted(f"{error}; best drive in {out / 'drive.csv'} — dfid run --resume {out} continues",
                              outcome)
    return outcome


def check_target(target, outputs, step_size: float, *, where: str = "the target") -> None:
    """Refuse a target no run can replay: too short, implausible values, or no dynamic content.

    Raises
    ------
    DfidConfigError
        Naming the file (``where``) and the channel.
    """
    target = np.asarray(target, dtype=np.float64)
    if target.ndim != 2 or target.shape[0] < _MIN_TARGET_ROWS:
        _fail("target", f"{where}: {target.shape[0] if target.ndim else 0} row(s); a DFID target needs at least "
                        f"{_MIN_TARGET_ROWS} samples ({_MIN_TARGET_ROWS * step_size:g} s at {step_size:g} s)")
    for j, name in enumerate(outputs):
        col = target[:, j]
        if not np.all(np.isfinite(col)):
            _fail("target", f"{where}: channel {name!r} holds NaN/inf (first at row {int(np.argmax(~np.isfinite(col)))})")
        peak = float(np.max(np.abs(col)))
        if peak > _MAX_PLAUSIBLE:
            _fail("target", f"{where}: channel {name!r} reaches {peak:.3g}, not a plausible measurement in any unit")
        dyn = float(np.std(col))
        if not dyn > 1e-9 * max(abs(float(np.mean(col))), 1e-300):
            _fail("target", f"{where}: channel {name!r} has no dynamic content (constant {float(np.mean(col)):.6g}): "
                            "there is nothing to replay")


_MIN_TARGET_ROWS = 64
_MAX_PLAUSIBLE = 1e12


def _read_drive0(path, rig, k: int) -> np.ndarray:
    from .io import read_timeseries

    _, data, _ = read_timeseries(path, channels=rig.inputs, step_size=rig.step_size)
    if data.shape[0] != k:
        _fail("drive0", f"{path} has {data.shape[0]} rows but the target has {k}")
    return data


def _fingerprint(spec, target, drive0, model, law) -> str:
    """Digest of what determines a run: its spec, the FMU and model files, the target, drive0, a given model/law."""
    from .runfolder import digest

    parts = [spec.to_dict(), spec.plant.path, target]
    if spec.model is not None:
        parts.append(Path(spec.model))
    if drive0 is not None:
        parts.append(np.asarray(drive0, dtype=np.float64))
    if model is not None:
        parts += [np.asarray(model.taps), np.asarray(model.operating_point)]
    if law is not None:
        parts.append(law.describe())
    return digest(*parts)


def _planned_bytes(spec, target, rig) -> int:
    """Bytes a run may write: every test's drive and response, the CSVs, the model, with a margin."""
    k = target.shape[0]
    m, p = len(rig.inputs), len(rig.outputs)
    per_test = k * (m + p) * 8
    csv = k * (m + p + 2) * 26 * 2
    return int(1.5 * ((spec.stop.max_iter + 1) * per_test + csv) + 1e6)


def _write_target(out, rig, target) -> None:
    from ._progress import slow_step
    from .io import write_timeseries_csv

    with slow_step(f"writing {out / 'target.csv'} ({target.shape[0]:,} rows)"):   # a long target takes a while
        write_timeseries_csv(out / "target.csv", rig.time(target.shape[0]), target, rig.outputs)


def with_noise(spec: RunSpec, rig, target):
    """The rig with the spec's seeded sensor noise (``noise_db`` re the target's dynamic RMS), or the rig."""
    if spec.noise_db is None:
        return rig
    from .rig import NoisyRig

    ref = np.sqrt(np.mean((target - target.mean(axis=0)) ** 2, axis=0))
    return NoisyRig(rig, snr_db=spec.noise_db, reference_rms=ref, seed=spec.noise_seed)


def _model_for(spec, rig, target, progress):
    from .identify import LinearModel

    if spec.model is not None:
        return LinearModel.load(spec.model)
    from ._progress import slow_step

    with slow_step("identify: identifying the rig's linear model from the target (--model FILE skips it)",
                   enabled=progress):
        model = identify_model(spec.identification, rig, target, progress=progress, limits=spec.plant.drive_limits())
    fresh = model.quality.get("fresh")
    if progress and fresh is not None and fresh > -10.0:
        from ._progress import say

        say(f"identify: the linear model predicts fresh data to only {fresh:.1f} dB NEE ({_why_poor(model)}): "
              f"the {spec.law.name} law will lean on "
              "the tests it plays" + (" (its secant update refines the model after every test)"
                                      if spec.law.name == "adaptive-frf" else
                                      " (it tries a Lur'e model of the nonlinearity first, and its secant stage "
                                      "refines the linear model after every test)" if spec.law.name == "lure-model"
                                      else "; adaptive-frf, which refines the model after every test, usually needs "
                                      "fewer") + "; expect more tests than on a well-modelled plant")
    if progress:
        _say_rectifying(spec, model)
    return model


def _why_poor(model) -> str:
    """Why a linear model predicts fresh data poorly, as far as the identification checked: a plant is called
    far from linear only when the FIR covers the measured memory or a rational model did no better."""
    auto = model.info.get("auto") or {}
    memory, rational = auto.get("memory") or {}, auto.get("rational")
    if memory and not memory.get("fir_covers_memory", True) and rational is None:
        return (f"its FIR of {memory['fir_s']:.3g} s is shorter than the plant's memory"
                + (f" of about {memory['memory_s']:.3g} s" if memory.get("memory_s") else "")
                + ": the plant may still be linear; a longer identification (budget_s, duration_s) helps")
    checked = (" and a rational model did no better" if rational is not None else
               " and its FIR covers the plant's measured memory" if memory else "")
    return (f"the plant is far from linear at this level, or the excitation does not reach it{checked}")


#: |mean(y − ŷ)| re the response's RMS [dB] above which the identification's message names an output
_RECTIFYING_DB = -26.0


def _say_rectifying(spec, model) -> None:
    """Name the outputs whose mean under the excitation the linear model does not explain (a rectifying plant)."""
    unexplained = model.info.get("unexplained_mean_db") or []
    gate = spec.law.options.get("mean_gate_db") if spec.law.name == "adaptive-frf" else None
    shown = [(name, db) for name, db in zip(model.outputs, unexplained) if db > (_RECTIFYING_DB if gate is None else gate)]
    if not shown:
        return
    where = ", ".join(f"{name} by {db:.1f} dB re its RMS" for name, db in shown)
    what = ("adaptive-frf's first step leaves the target's mean there to the tests where the target's mean lies "
            "in the direction the plant pushes it (mean_gate_db)" if gate is not None else
            "a first step that corrects the target's mean through the model's static gain may overshoot it "
            "(adaptive-frf's mean_gate_db leaves it to the tests; see README)")
    if spec.law.name == "lure-model":
        what = ("lure-model's Lur'e model makes such a mean from the motion, and it is used when it predicts the "
                "identification record 10 dB better than the linear model; otherwise " + what)
    from ._progress import say

    say(f"identify: under the excitation the response's mean is off the linear model's prediction on {where}: "
        f"the plant likely rectifies (an asymmetric damper, jacking) and makes part of its mean from the motion; "
        f"{what}")


#: the response of the test a lag is estimated from has at least this dynamic RMS re the target's
_LAG_MIN_LEVEL = 0.1


def _check_lag(target, response, outputs, test: int, lag: dict, progress: bool) -> None:
    """Estimate the target's lag from the first test with a dynamic response (into ``lag``); say it on stderr."""
    from .alignment import estimate_lag

    dyn = lambda x: float(np.sqrt(np.mean((x - x.mean(axis=0)) ** 2)))   # noqa: E731
    if dyn(response) < _LAG_MIN_LEVEL * dyn(target):
        return                               # the rig at rest (a zero first drive): nothing to time
    found = estimate_lag(target, response, outputs)
    lag.update(test=test, overall=found["overall"], message=found["message"],
               channels={name: c["lag"] for name, c in found["channels"].items()},
               nee_db={name: c["nee_db"] for name, c in found["channels"].items()})
    if progress and found["message"]:
        print(f"alignment (test {test}): {found['message']}", file=sys.stderr, flush=True)


def _iterate(spec, rig, target, law, model, drive0, folder, keep_responses, progress, counter=None, lag=None):
    from .errors import DfidAborted, DfidInterrupted
    from .iterate import run_dfid

    time_ = rig.time(target.shape[0])

    done = folder.state.get("completed_tests", 0)
    lag = {} if lag is None else lag

    def on_test(it, drive, response, best):
        if not lag:
            _check_lag(target, response, rig.outputs, it, lag, progress)
        if it < done:
            return                           # a replayed test: on disk and in the state already
        folder.commit(it, drive, response, best, time=time_, inputs=rig.inputs, outputs=rig.outputs,
                      plays=getattr(counter, "plays", None))

    try:
        result = run_dfid(rig, target, law, model=model, drive0=drive0, stop=spec.stop, rollback=spec.rollback,
                          slices=list(spec.slices) or None, limits=spec.plant.drive_limits(),
                          damage_exponent=spec.damage_exponent, keep_responses=keep_responses,
                          log_path=folder.path / "log.csv", progress=progress, abort=spec.response_limits(),
                          on_test=on_test, ramp=spec.ramp, srs_damping=spec.srs_damping)
    except DfidInterrupted as exc:
        if exc.result is None:
            folder.finish("interrupted")
            raise DfidInterrupted(f"{exc} — nothing to keep; dfid run --resume {folder.path} starts it again",
                                  None) from None
        return exc.result, "interrupted", str(exc)
    except DfidAborted as exc:
        return exc.result, "aborted", str(exc)
    if result.stop_message:
        return result, "aborted" if result.stop_event in (RESPONSE_LIMIT, PREDICTED_LIMIT) else "not converged", \
            result.stop_message
    return result, "converged" if result.converged else "not converged", ""


def _write_outputs(spec, result, out):
    from .rpc import write_rpc

    result.save(out)                                   # target.csv was written before the first test
    if spec.drive_format != "csv":
        units = spec.plant.units()
        write_rpc(out / "drive.drv", result.time, result.drive, result.inputs, [units.get(n, "") for n in result.inputs],
                  datatype="int16" if spec.drive_format == "drv-int16" else "float")


def _summary(spec, result, model, status, error, wall_s) -> dict:
    if result.stop_event:
        status = f"{status}; {result.stop_event}"
    summary = {"status": status, "error": error, "method": spec.law.name, "law": result.law,
               "fmu": str(spec.plant.path), "inputs": list(result.inputs), "outputs": list(result.outputs),
               "iterations_played": int(len(result.log) - 1),
               "iterations_to_threshold": result.iterations_to_threshold,
               "threshold_db": spec.stop.threshold_db, "threshold_on": spec.stop.threshold_on,
               "best_iteration": result.best_iteration, "best_nee_db": result.best_nee_db,
               "best_nee_dyn_db": float(result.log["nee_dyn_db"].iloc[result.best_iteration]),
               "model": {"method": model.method, "n_taps": model.n_taps, "quality": model.quality},
               "wall_s": round(wall_s, 2)}
    if spec.ramp is not None:
        summary["ramp"] = list(spec.ramp)
        summary["best_level_db"] = float(result.log["level_db"].iloc[result.best_iteration])
    rule = spec.stop.acceptance
    if rule is not None:
        best = result.log.iloc[result.best_iteration].to_dict()
        summary["acceptance"] = {"rule": rule.text, "mode": spec.stop.accept_mode,
                                 "accepted": rule.passed(best, result.outputs),
                                 "binding": rule.binding(best, result.outputs),
                                 "criteria": rule.summary(best, result.outputs)}
    return summary


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` as JSON atomically (a temporary file renamed over ``path``)."""
    import json

    from .files import atomic_write

    text = json.dumps(data, indent=2, default=float)
    atomic_write(path, lambda tmp: tmp.write_text(text))

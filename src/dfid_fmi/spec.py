"""The run specification shared by ``dfid run``, campaign cases and ``dfid paper``: what a run is.

A :class:`RunSpec` is made of a :class:`PlantSpec` (which FMU, which channels, start values,
step, drive limits), a :class:`TargetSpec` (a file or a preset), an :class:`IdentificationSpec`
(how to get the linear model when none is given), a :class:`LawSpec` (the update law and its
options), a :class:`~dfid_fmi.iterate.stopping.StopRule` and a
:class:`~dfid_fmi.iterate.stopping.Rollback`. Every spec is frozen and validated when it is
built: a bad field raises :class:`~dfid_fmi.errors.DfidConfigError` whose ``field`` names it
(a campaign loader turns that into the file, line and key). The allowed choices come from the
registries that define them: :data:`dfid_fmi.identify.METHODS`, :data:`dfid_fmi.iterate.LAWS`,
:data:`dfid_fmi.targets.PRESETS`, :data:`dfid_fmi.io.DRIVE_FORMATS`. :func:`resolve_fmu` finds
an FMU file.

How a spec runs (opening the rig, identifying the model, the loop, the run folder's files and
``summary.json``) is :mod:`dfid_fmi.runner`; :func:`~dfid_fmi.runner.execute` and the runner's
other public names can still be imported from here.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import DfidConfigError
from .identify.excitation import check_band
from .iterate import DEFAULT_LAW
from .iterate.stopping import Rollback, StopRule

__all__ = ["PlantSpec", "TargetSpec", "IdentificationSpec", "LawSpec", "RunSpec", "resolve_fmu"]

#: the runner's public names, still importable from this module (``from dfid_fmi.spec import execute``)
_RUNNER_NAMES = ("execute", "identify_model", "open_rig", "load_target", "with_noise", "check_target", "RunOutcome",
                 "write_json")


def __getattr__(name: str):
    """The runner's public names, looked up when asked for (the runner imports this module, not the reverse)."""
    if name in _RUNNER_NAMES:
        import importlib

        return getattr(importlib.import_module("dfid_fmi.runner"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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


# --------------------------------------------------------------------------- identification

#: a given-level identification's band [Hz], length [s] and FIR length when the spec leaves them out
#: (``dfid identify``'s defaults too); a target-derived one derives all three from the target
GIVEN_LEVEL_BAND_HZ = (0.0, 40.0)
GIVEN_LEVEL_DURATION_S = 60.0
GIVEN_LEVEL_N_TAPS = 1000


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
        Excitation band [Hz] with a given ``rms`` (default :data:`GIVEN_LEVEL_BAND_HZ`).
    duration_s : float, optional
        Excitation length [s] (default: :data:`GIVEN_LEVEL_DURATION_S` with a given ``rms``; derived
        from the target, whatever fits ``budget_s`` of rig time).
    budget_s : float, optional
        Rig time [s] a target-derived identification may take (probe, pilot, excitation, validation);
        default :data:`~dfid_fmi.identify.auto.BUDGET_PER_INPUT_S` per input.
    excitation : {"auto", "white", "test-level"}
        A target-derived identification's excitation: white noise in the target's band at the level that
        gives the target's response RMS, noise with the spectrum and level of the drive the target needs,
        estimated through a low-level white pilot, or (``"auto"``, default) white only where its level stays
        well below the drive the target needs (:func:`~dfid_fmi.identify.auto.model_for_target`).
    n_taps : int, optional
        FIR length (default: from the pulse response when derived, else :data:`GIVEN_LEVEL_N_TAPS`).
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

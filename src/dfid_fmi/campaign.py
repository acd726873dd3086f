"""Scripted DFID campaigns: many (plant, target, method) cases from one TOML file.

It stays one module because the campaign file's schema (below), its validation, the case grid and the
resumable runner are one contract that changes together.

Runs in a local pool of fresh worker processes (so a crashing or leaking FMU only fails its own
case) or on a Dask distributed cluster through its ``concurrent.futures`` executor. Every case
is a :class:`~dfid_fmi.spec.RunSpec` run by :func:`~dfid_fmi.runner.execute`, exactly as ``dfid
run`` runs one, into its own folder; a rerun skips the finished ones (keyed by a hash of the
case definition and the contents of its input files), and an unfinished case continues from its
last completed test (its folder is a :class:`~dfid_fmi.runfolder.RunFolder`), so a campaign killed
at any point resumes to the same results. Every entry is validated on load, with errors naming the file, line and key.
It stays one module because loading a campaign file and running its cases share the case list,
its hashes and the folder layout a rerun resumes from.

File format (see ``examples/campaign_paper.toml``)::

    [campaign]            name, threshold_db, threshold_on ("nee_dyn" | "nee"), accept ("rms_pct<=5,
                          psd_db<=1.5,..."), accept_mode ("instead" | "and"), stop_rule
                          ("total" | "every"), max_iter, patience, damage_band, damage_exponent,
                          rollback_margin_db, min_scale (defaults: StopRule's and Rollback's), slices ([[t0, t1], ...]), noise_db,
                          noise_seed, drive_format ("csv" | "drv" | "drv-int16"),
                          abort_response = {output = limit or [low, high]}, ramp = [-12, 3],
                          target_shift (samples, or {output = samples}; -1: a target made with
                          fmpy.simulate_fmu, see docs/fmu-conventions.md)
    [plants.NAME]         fmu (path relative to the file, or a bundled name), inputs, outputs,
                          step_size, start = {param = value}, identification = {...} (overrides),
                          limits = {amplitude = {F = 3000}, rate = {F = 2e5}, rms = ...},
                          abort_response = {y = 0.12} (a test leaving it ends the case)
    [targets.NAME]        preset (+ seed, duration_s, options = {...}); a plant with P outputs gets
                          P independent signals (seeds seed .. seed+P-1); or file = "target.csv" /
                          "target.rsp" (CSV or RPC III; + resample); with file = a recording, prepare =
                          {channels = ["ch1=y"], scale, detrend, band = [a, b], step_size, crop = [t0, t1],
                          fade, rest = {y = -0.05}, keep_damage, window_s, crossfade_s, damage_exponent, fmu, out, html}
                          makes the target from it as ``dfid target prepare`` does (written on load to out,
                          default prepared/NAME.csv beside the campaign file, with its .cuts.csv and .html)
    [identification]      method (any of dfid_fmi.identify.METHODS), rms, band_hz, duration_s,
                          n_taps, epochs, mu_n, nperseg, seed; without rms, band, level and FIR
                          length come from the target, as in ``dfid run``
    [methods.NAME]        law (any of dfid_fmi.iterate.LAWS) and that law's options
    [grid]                plants = [...], targets = [...], methods = [...]  (cartesian product)
    [[cases]]             plant, target, method, name (explicit cases, added to the grid)
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import re
import sys
import time
import tomllib
import traceback
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path

from .errors import CampaignError, DfidConfigError, DfidError
from .files import atomic_write

__all__ = ["CampaignError", "Campaign", "CaseSpec", "load_campaign", "run_campaign"]

#: [campaign] keys: run settings (RunSpec fields), stop-rule fields and rollback fields
_RUN_KEYS = {"slices", "noise_db", "noise_seed", "damage_exponent", "drive_format", "abort_response", "ramp", "srs_damping",
             "target_shift"}
_STOP_KEYS = {"threshold_db": "threshold_db", "threshold_on": "threshold_on", "stop_rule": "rule",
              "max_iter": "max_iter", "patience": "patience", "damage_band": "damage_band",
              "min_improvement_db": "min_improvement_db", "accept": "accept", "accept_mode": "accept_mode"}
_ROLLBACK_KEYS = {"rollback_margin_db": "margin_db", "min_scale": "min_scale"}


# --------------------------------------------------------------------------- loading

def _line_map(text: str) -> dict:
    """(table path..., key) -> 1-based line number, from a simple scan of the TOML text."""
    lines = {}
    table: tuple = ()
    arrays: dict = {}
    for no, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip() if not raw.strip().startswith("#") else ""
        if not line:
            continue
        m = re.match(r"^\[\[\s*([^\]]+?)\s*\]\]$", line)
        if m:
            name = tuple(p.strip().strip('"') for p in m.group(1).split("."))
            idx = arrays.get(name, -1) + 1
            arrays[name] = idx
            table = name + (idx,)
            lines.setdefault(table, no)
            continue
        m = re.match(r"^\[\s*([^\]]+?)\s*\]$", line)
        if m:
            table = tuple(p.strip().strip('"') for p in m.group(1).split("."))
            for i in range(1, len(table) + 1):
                lines.setdefault(table[:i], no)
            continue
        m = re.match(r'^("?[A-Za-z0-9_\-\.]+"?)\s*=', line)
        if m:
            key = tuple(p.strip().strip('"') for p in m.group(1).split("."))
            lines.setdefault(table + key, no)
    return lines


@dataclass
class CaseSpec:
    """One resolved case: its names, its :class:`~dfid_fmi.spec.RunSpec` and content keys."""

    index: int
    name: str
    plant: str
    target: str
    method: str
    spec: object = None
    key: str = ""
    model_key: str = ""


@dataclass
class Campaign:
    """A validated campaign file."""

    path: Path
    name: str
    settings: dict
    plants: dict
    targets: dict
    identification: dict
    methods: dict
    cases: list = field(default_factory=list)
    #: neither [grid] nor [[cases]] in the file: every plant x target x method runs (said when it starts)
    implicit_grid: bool = False


class _Checker:
    def __init__(self, path: Path, text: str):
        self.path = path
        self.lines = _line_map(text)

    def fail(self, keys: tuple, msg: str):
        line = None
        for i in range(len(keys), 0, -1):
            if keys[:i] in self.lines:
                line = self.lines[keys[:i]]
                break
        where = f"{self.path}:{line}" if line else str(self.path)
        raise CampaignError(f"{where}: {'.'.join(str(k) for k in keys)}: {msg}")

    def table(self, data, keys, allowed, required=()):
        if not isinstance(data, dict):
            self.fail(keys, "must be a table")
        for k in data:
            if k not in allowed:
                import difflib

                near = difflib.get_close_matches(str(k), sorted(allowed), n=3)
                self.fail(keys + (k,), f"unknown key; did you mean {' or '.join(map(repr, near))}?" if near
                          else f"unknown key; allowed: {', '.join(sorted(allowed))}")
        for k in required:
            if k not in data:
                self.fail(keys, f"missing required key {k!r}")

    def names(self, value, keys, pool, what):
        if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
            self.fail(keys, f"must be a non-empty list of {what} names")
        for v in value:
            if v not in pool:
                self.fail(keys, f"unknown {what} {v!r}; defined: {sorted(pool)}")
        return value


def _build(ck, keys: tuple, make, rename=None, **kwargs):
    """``make(**kwargs)``, with a DfidConfigError turned into ``file:line: key: message``
    (``rename`` maps a spec field back to the key the file used)."""
    try:
        return make(**kwargs)
    except TypeError as exc:   # a value of the wrong TOML type (a list or table where a name belongs)
        if "unhashable" not in str(exc) and "not iterable" not in str(exc) and "not supported" not in str(exc):
            raise
        ck.fail(keys, f"a value has the wrong type ({exc})")
    except DfidConfigError as exc:
        sub = tuple(exc.field.split(".")) if exc.field else ()
        if sub and rename and sub[0] in rename:
            sub = (rename[sub[0]],) + sub[1:]
        msg = str(exc)
        for prefix in (f"{exc.field}: ", f"{exc.field} "):
            if exc.field and msg.startswith(prefix):
                msg = msg[len(prefix):]
        ck.fail(keys + sub, msg)


def _settings(ck, data: dict, path: Path) -> dict:
    from .iterate.stopping import Rollback, StopRule

    camp = data.get("campaign", {})
    ck.table(camp, ("campaign",), {"name"} | _RUN_KEYS | set(_STOP_KEYS) | set(_ROLLBACK_KEYS))
    name = camp.get("name", path.stem)
    if not isinstance(name, str):
        ck.fail(("campaign", "name"), f"must be a string, got {name!r}")
    stop = _build(ck, ("campaign",), StopRule, **{_STOP_KEYS[k]: v for k, v in camp.items() if k in _STOP_KEYS})
    for k, v in _STOP_KEYS.items():   # StopRule names the field; the file names the key
        if v != k and k in camp:
            ck.lines.setdefault(("campaign", v), ck.lines.get(("campaign", k)))
    rollback = _build(ck, ("campaign",), Rollback, **{_ROLLBACK_KEYS[k]: v for k, v in camp.items()
                                                       if k in _ROLLBACK_KEYS})
    return {"name": name, "stop": stop, "rollback": rollback, "run": {k: v for k, v in camp.items() if k in _RUN_KEYS}}


def _identification(ck, data, keys: tuple, base=None):
    from .spec import IdentificationSpec

    fields = {f.name for f in dataclasses.fields(IdentificationSpec)}
    ck.table(data, keys, fields)
    merged = {**(base or {}), **data}
    if merged.get("method") == "auto":          # older files: "auto" = derived from the target
        merged = {k: v for k, v in merged.items() if k not in ("method", "rms", "band_hz", "n_taps")}
    _build(ck, keys, IdentificationSpec, **merged)
    return merged


def _plants(ck, data: dict, base: Path, ident: dict) -> dict:
    from .spec import PlantSpec

    plants = {}
    for name, p in data["plants"].items():
        keys = ("plants", name)
        ck.table(p, keys, {"fmu", "inputs", "outputs", "step_size", "start", "limits", "identification",
                           "abort_response"}, required=("fmu",))
        spec = _build(ck, keys, PlantSpec, base_dir=str(base),
                      **{k: v for k, v in p.items() if k not in ("identification", "abort_response")})
        abort = p.get("abort_response", {})
        if not isinstance(abort, dict):
            ck.fail(keys + ("abort_response",), f"must be a table {{output = limit}}, got {abort!r}")
        plants[name] = (spec, _identification(ck, p.get("identification", {}), keys + ("identification",), ident),
                        abort)
    return plants


def _targets(ck, data: dict, base: Path) -> dict:
    from .spec import TargetSpec

    targets = {}
    for name, t in data["targets"].items():
        keys = ("targets", name)
        ck.table(t, keys, {"preset", "csv", "file", "seed", "duration_s", "options", "resample", "prepare"})
        if "csv" in t and "file" in t:
            ck.fail(keys, "give one of 'csv' or 'file'")
        rename = {"file": "csv"} if "csv" in t else None
        t = {("file" if k == "csv" else k): v for k, v in t.items()}
        if ("preset" in t) == ("file" in t):
            ck.fail(keys, "give exactly one of 'preset' or 'file' (CSV or RPC III)")
        if "prepare" in t:
            t = dict(t)
            t["file"] = _prepared_target(ck, keys, name, t.pop("prepare"), t["file"], base)
        targets[name] = _build(ck, keys, TargetSpec, rename=rename, base_dir=str(base), **t)
        if targets[name].file is not None:   # its contents too, before any case is identified or run
            from .io import read_timeseries

            try:
                read_timeseries(targets[name].file)
            except DfidError as exc:
                ck.fail(keys + (rename and "csv" or "file",), str(exc))
    return targets


#: keys of a target's ``prepare`` table: :func:`dfid_fmi.prepare.prepare_target`'s keywords, out and html
_PREPARE_KEYS = {"channels", "scale", "detrend", "band", "step_size", "crop", "fade", "keep_damage", "window_s",
                 "crossfade_s", "damage_exponent", "fmu", "rest", "out", "html"}


def _prepared_target(ck, keys: tuple, name: str, opts, recording, base: Path) -> str:
    """Prepare the target of ``[targets.NAME]`` from its recording (``file``) and write it; its path."""
    from .prepare import prepare_target

    keys = keys + ("prepare",)
    ck.table(opts, keys, _PREPARE_KEYS)
    opts = dict(opts)
    out = base / str(opts.pop("out", f"prepared/{_safe(name)}.csv"))
    html = opts.pop("html", True)
    if not isinstance(html, bool):
        ck.fail(keys + ("html",), f"must be true or false, got {html!r}")
    if "fmu" in opts and (base / str(opts["fmu"])).is_file():
        opts["fmu"] = str(base / str(opts["fmu"]))
    try:
        prep = prepare_target(base / str(recording), **opts)
    except DfidError as exc:
        field_name = getattr(exc, "field", None)
        msg = str(exc)
        if field_name and msg.startswith(field_name + " "):
            msg = msg[len(field_name) + 1:]
        ck.fail(keys + ((field_name,) if field_name in opts else ()), msg)
    prep.write(out, html=html)
    return str(out)


def _methods(ck, data: dict) -> dict:
    from .spec import LawSpec

    methods = {}
    for name, m in data["methods"].items():
        keys = ("methods", name)
        ck.table(m, keys, set(m) | {"law"}, required=("law",))
        try:
            methods[name] = LawSpec(m["law"], {k: v for k, v in m.items() if k != "law"})
        except DfidConfigError as exc:
            ck.fail(keys + ((exc.field,) if exc.field in m else ("law",)), str(exc))
    return methods


def _case_list(ck, data, plants, targets, methods) -> list:
    cases = []
    grid = data.get("grid")
    explicit = data.get("cases", [])
    if grid is None and "cases" in data and isinstance(explicit, list) and not explicit:
        ck.fail(("cases",), "is an empty list, so the campaign has no case: add [[cases]] tables, or remove "
                            "'cases' to run the grid of every plant x target x method")
    if grid is None and not explicit:
        grid = {}
    if grid is not None:
        ck.table(grid, ("grid",), {"plants", "targets", "methods"})
        gp = ck.names(grid.get("plants", list(plants)), ("grid", "plants"), plants, "plant")
        gt = ck.names(grid.get("targets", list(targets)), ("grid", "targets"), targets, "target")
        gm = ck.names(grid.get("methods", list(methods)), ("grid", "methods"), methods, "method")
        cases += [(p, t, m, None) for p, t, m in product(gp, gt, gm)]
    if not isinstance(explicit, list):
        ck.fail(("cases",), "must be an array of tables [[cases]]")
    for i, c in enumerate(explicit):
        keys = ("cases", i)
        ck.table(c, keys, {"plant", "target", "method", "name"}, required=("plant", "target", "method"))
        for k, pool in (("plant", plants), ("target", targets), ("method", methods)):
            if c[k] not in pool:
                ck.fail(keys + (k,), f"unknown {k} {c[k]!r}; defined: {sorted(pool)}")
        cases.append((c["plant"], c["target"], c["method"], c.get("name")))
    return cases


def _case_spec(ck, p, t, m, settings, plants, targets, methods):
    from .spec import IdentificationSpec, RunSpec

    plant, ident, abort = plants[p]
    run = dict(settings["run"])
    if abort:
        run["abort_response"] = {**run.get("abort_response", {}), **abort}
    return _build(ck, ("plants", p) if abort else ("campaign",), RunSpec, plant=plant, target=targets[t],
                  law=methods[m], identification=IdentificationSpec(**ident), stop=settings["stop"],
                  rollback=settings["rollback"], **{k: (tuple(map(tuple, v)) if k == "slices" else v)
                                                    for k, v in run.items()})


def load_campaign(path: str | os.PathLike) -> Campaign:
    """Read and validate a campaign TOML file (every FMU, target file, channel, start value and law option).

    Raises
    ------
    CampaignError
        With ``file:line: key: problem``.
    """
    path = Path(path).resolve()
    if not path.is_file():
        raise CampaignError(f"campaign file not found: {path}")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise CampaignError(f"{path}: not valid TOML (not UTF-8 text: {exc.reason} at byte {exc.start})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"{path}: not valid TOML: {exc}") from None
    ck = _Checker(path, text)
    ck.table(data, (), {"campaign", "plants", "targets", "identification", "methods", "grid", "cases"},
             required=("plants", "targets", "methods"))
    settings = _settings(ck, data, path)
    ident = _identification(ck, data.get("identification", {}), ("identification",))
    plants = _plants(ck, data, path.parent, ident)
    targets = _targets(ck, data, path.parent)
    methods = _methods(ck, data)
    specs, seen = [], set()
    for idx, (p, t, m, nm) in enumerate(_case_list(ck, data, plants, targets, methods)):
        name = nm or f"{p}--{t}--{m}"
        if name in seen:
            raise CampaignError(f"{path}: case {name!r} is defined twice")
        seen.add(name)
        spec = _case_spec(ck, p, t, m, settings, plants, targets, methods)
        specs.append(CaseSpec(index=idx, name=name, plant=p, target=t, method=m, spec=spec))
    return Campaign(path=path, name=settings["name"], settings=settings, plants=plants, targets=targets,
                    identification=ident, methods=methods, cases=specs,
                    implicit_grid="grid" not in data and "cases" not in data)


# --------------------------------------------------------------------------- resolution and keys

def _digest(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _hash(data) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _resolve(campaign: Campaign) -> None:
    """Each case's content keys: of its definition and input files, and of the model it needs."""
    from . import __version__

    digests = {}
    for case in campaign.cases:
        spec = case.spec
        files = [str(spec.plant.path)] + ([spec.target.file] if spec.target.file else [])
        for f in files:
            if f not in digests:
                digests[f] = _digest(f)
        d = spec.to_dict()
        d["plant"].pop("fmu")                      # the path may move; its content is what counts
        model_def = {"plant": d["plant"], "fmu_sha256": digests[files[0]], "identification": d["identification"],
                     "noise": [d["noise_db"], d["noise_seed"]]}
        if spec.identification.from_target:
            model_def["target"] = {k: v for k, v in d["target"].items() if k != "file"}
            model_def["target_sha256"] = digests.get(spec.target.file)
        case.model_key = _hash(model_def)
        d["target"].pop("file")
        case.key = _hash({"version": __version__, "spec": d, "model_key": case.model_key,
                          "inputs_sha256": {os.path.basename(f): digests[f] for f in files}})


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.\-]+", "_", name)


def _case_dir(out: Path, case: CaseSpec) -> Path:
    return out / "cases" / f"{case.index:03d}_{_safe(case.name)}_{case.key}"


# --------------------------------------------------------------------------- worker tasks

@contextlib.contextmanager
def _task_threads(threads: int | None):
    """Numba's parallel loops inside a task use ``threads`` threads (None: ``OMP_NUM_THREADS`` when set,
    as a Dask nanny sets it to 1 for its workers), not every core of the machine: the campaign's workers
    already fill the cores, one case each, and numba sizes its pool from the machine, ignoring
    ``OMP_NUM_THREADS``; N workers x N numba threads on N cores made every case slower."""
    env = os.environ.get("OMP_NUM_THREADS", "")
    if threads is None and env.isdigit() and int(env) >= 1:
        threads = int(env)
    if not threads:
        yield
        return
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(old)


def _identify_task(spec, model_path: str, threads: int | None = None) -> dict:
    """Worker: identify the model of a plant (shared by the cases that use it), as ``dfid run`` would."""
    from .runner import identify_model, load_target, open_rig, with_noise

    path = Path(model_path)
    if path.is_file():
        return {"model_path": model_path, "reused": True}
    t0 = time.perf_counter()
    with _task_threads(threads), open_rig(spec.plant) as rig:
        target = load_target(spec.target, rig)
        model = identify_model(spec.identification, with_noise(spec, rig, target), target, progress=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    model.save(path)  # atomic
    return {"model_path": model_path, "reused": False, "wall_s": time.perf_counter() - t0}


def _failed(folder: Path, error: str, tb: str = "") -> dict:
    from .runner import write_json

    folder.mkdir(parents=True, exist_ok=True)
    summary = {"status": "failed", "error": error, "iterations_to_threshold": None, "iterations_played": None,
               "best_nee_db": None, "best_nee_dyn_db": None}
    if tb:
        summary["traceback"] = tb
    write_json(folder / "summary.json", summary)
    return summary


def _case_task(spec, case_dir: str, model_path: str, threads: int | None = None) -> dict:
    """Worker: run one case with :func:`~dfid_fmi.runner.execute` into its folder (summary.json last)."""
    from .identify import LinearModel
    from .runner import execute

    folder = Path(case_dir)
    summary = folder / "summary.json"
    failed = summary.is_file() and json.loads(summary.read_text()).get("status") == "failed"
    resume = (folder / "run.json").is_file() and not failed      # continue from its last completed test
    try:
        with _task_threads(threads):
            return execute(spec, case_dir, model=LinearModel.load(model_path), progress=False, resume=resume,
                           overwrite=not resume).summary
    except Exception as exc:  # noqa: BLE001 - a failed case is recorded, the campaign goes on
        return _failed(Path(case_dir), f"{type(exc).__name__}: {exc}", traceback.format_exc())


# --------------------------------------------------------------------------- runner

def _executor(workers: int, scheduler: str | None):
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise DfidError("--scheduler needs Dask distributed: pip install 'dfid-fmi[dask]'") from None
        client = Client(scheduler)
        return client.get_executor(), client
    from ._executor import IsolatedProcessExecutor

    return IsolatedProcessExecutor(max_workers=workers), None


def _results_frame(campaign: Campaign, out: Path):
    import pandas as pd

    rows = []
    for case in campaign.cases:
        summ = _case_dir(out, case) / "summary.json"
        if not summ.is_file():
            continue
        s = json.loads(summ.read_text())
        rows.append({"case": case.name, "plant": case.plant, "target": case.target, "method": case.method,
                     "law": case.spec.law.name, "status": s["status"],
                     "iterations_to_threshold": s.get("iterations_to_threshold"),
                     "iterations_played": s.get("iterations_played"), "best_nee_db": s.get("best_nee_db"),
                     "best_nee_dyn_db": s.get("best_nee_dyn_db"), "wall_s": s.get("wall_s"),
                     "error": s.get("error", ""), "key": case.key,
                     "folder": str(_case_dir(out, case).relative_to(out))})
    df = pd.DataFrame(rows)
    if len(df):
        df["iterations_to_threshold"] = df["iterations_to_threshold"].astype("Int64")
        df["iterations_played"] = df["iterations_played"].astype("Int64")
    return df


def _write_results(campaign: Campaign, out: Path):
    df = _results_frame(campaign, out)
    atomic_write(out / "results.csv", lambda tmp: df.to_csv(tmp, index=False))
    try:
        atomic_write(out / "results.parquet", lambda tmp: df.to_parquet(tmp, index=False))
    except ImportError:  # pyarrow missing: CSV only
        pass
    return df


def _todo(campaign: Campaign, out: Path, retry_failed: bool) -> list:
    todo = []
    for case in campaign.cases:
        summ = _case_dir(out, case) / "summary.json"
        if summ.is_file() and (json.loads(summ.read_text()).get("status") != "failed" or not retry_failed):
            continue
        todo.append(case)
    return todo


def _say(progress: bool, campaign: Campaign, text: str) -> None:
    if progress:
        print(f"[campaign {campaign.name}] {text}", file=sys.stderr, flush=True)


def _identify_models(executor, campaign, todo, out, progress, threads=None) -> tuple[dict, dict]:
    """Phase 1: one identification task per distinct model the remaining cases need."""
    paths = {c.model_key: str((out / "models" / f"{c.model_key}.npz").resolve()) for c in todo}
    first = {}
    for c in todo:
        first.setdefault(c.model_key, c)
    futs = {executor.submit(_identify_task, first[k].spec, p, threads): k for k, p in paths.items()
            if not Path(p).is_file()}
    if futs:
        _say(progress, campaign, f"identifying {len(futs)} model(s)")
    errors = {}
    for fut in list(futs):
        try:
            fut.result()
        except Exception as exc:  # noqa: BLE001 - recorded on every case that needs the model
            errors[futs[fut]] = f"identification failed: {exc}"
    return paths, errors


class _Progress:
    """Counts finished / failed cases and prints one line per case with the reason of a failure."""

    def __init__(self, campaign, total, done0, n_workers, progress):
        self.campaign, self.total, self.done0, self.n_workers, self.progress = campaign, total, done0, n_workers, progress
        self.done, self.failed, self.t0 = done0, 0, time.perf_counter()

    def case(self, case, summary, running: int) -> None:
        self.done += 1
        self.failed += summary["status"] == "failed"
        ran = self.done - self.done0
        eta = (time.perf_counter() - self.t0) / ran * (self.total - self.done) if ran else float("nan")
        it = summary.get("iterations_to_threshold")
        _say(self.progress, self.campaign,
             f"{self.done}/{self.total} done, {min(running, self.n_workers)} running, {self.failed} failed, "
             f"ETA {eta:.0f} s | {case.name}: {summary['status']}"
             + (f" in {it} iteration(s)" if it is not None else "")
             + (f" ({(summary['error'].strip().splitlines() or [''])[0][:200]})" if summary.get("error") else ""))


def _run_cases(executor, campaign, todo, out, paths, model_errors, counter, threads=None) -> None:
    """Phase 2: the cases, results.csv rewritten after each."""
    futs = {}
    for c in todo:
        if c.model_key in model_errors:
            counter.case(c, _failed(_case_dir(out, c), model_errors[c.model_key]), 0)
            continue
        futs[executor.submit(_case_task, c.spec, str(_case_dir(out, c).resolve()), paths[c.model_key], threads)] = c
    pending = set(futs)
    while pending:
        finished, pending = wait(pending, timeout=5.0, return_when=FIRST_COMPLETED)
        for fut in finished:
            case = futs[fut]
            try:
                summary = fut.result()
            except Exception as exc:  # noqa: BLE001 - crashed worker: record, go on
                summary = _failed(_case_dir(out, case), f"{type(exc).__name__}: {exc}".strip())
            _write_results(campaign, out)
            counter.case(case, summary, len(pending))


def run_campaign(path, out_dir, *, workers: int | None = None, scheduler: str | None = None,
                 retry_failed: bool = False, progress: bool = True):
    """Run (or resume) a campaign; returns the results DataFrame.

    Parameters
    ----------
    path : path or Campaign
        The TOML file (or a loaded campaign).
    out_dir : path
        Output folder: ``results.csv``/``.parquet``, ``cases/<case>/``, ``models/``.
    workers : int, optional
        Local worker processes (default: the number of cores).
    scheduler : str, optional
        Address of a Dask distributed scheduler; the cases run there instead.
    retry_failed : bool
        Run failed cases again (by default a recorded failure counts as finished).
    progress : bool
        Campaign progress on stderr: cases done / total, running, failed (with the reason), ETA.

    Raises
    ------
    FolderBusyError
        Another process runs a campaign into ``out_dir`` (its lock names it); every case folder is
        locked too, by the run writing it (:func:`~dfid_fmi.runner.execute`).
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise CampaignError(f"workers must be a whole number >= 1, got {workers!r}")
    from .lock import lock_folder

    campaign = path if isinstance(path, Campaign) else load_campaign(path)
    _resolve(campaign)
    out = Path(out_dir)
    (out / "cases").mkdir(parents=True, exist_ok=True)
    (out / "models").mkdir(parents=True, exist_ok=True)
    with lock_folder(out):
        return _run_locked(campaign, out, workers, scheduler, retry_failed, progress)


def _run_locked(campaign, out, workers, scheduler, retry_failed, progress):
    """:func:`run_campaign` once it holds the campaign folder's lock."""
    (out / "campaign.toml").write_text(campaign.path.read_text())
    todo = _todo(campaign, out, retry_failed)
    total = len(campaign.cases)
    if campaign.implicit_grid:
        _say(progress, campaign, f"no [grid] or [[cases]] in {campaign.path.name}: every plant x target x method runs")
    _say(progress, campaign, f"{total} case(s): {total - len(todo)} already finished, {len(todo)} to run")
    if not todo:
        return _write_results(campaign, out)
    n_workers = workers or os.cpu_count() or 1
    executor, client = _executor(n_workers, scheduler)
    # numba threads per task: the local workers' share of the cores (Dask: its workers' OMP_NUM_THREADS)
    threads = None if scheduler else max(1, (os.cpu_count() or 1) // n_workers)
    counter = _Progress(campaign, total, total - len(todo), n_workers, progress)
    try:
        paths, model_errors = _identify_models(executor, campaign, todo, out, progress, threads)
        _run_cases(executor, campaign, todo, out, paths, model_errors, counter, threads)
    finally:
        executor.shutdown(wait=True)
        if client is not None:
            client.close()
    df = _write_results(campaign, out)
    _say(progress, campaign, f"finished in {time.perf_counter() - counter.t0:.1f} s: {out / 'results.csv'}")
    return df

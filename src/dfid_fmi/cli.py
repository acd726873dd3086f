"""The ``dfid`` command.

It stays one module because each subcommand's handler sits next to the parser that defines its
options, and both are thin: the work is done by the modules they call.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import warnings

from .errors import DfidConfigError, DfidError, DfidInterrupted
from .files import hold_interrupt, interrupt_held, raise_held_interrupt

__all__ = ["main", "console"]


def _cmd_fmu_build(args) -> int:
    from .bundled import BUNDLED_MODELS, build_fmu

    names = args.model or sorted(BUNDLED_MODELS)
    for name in names:
        versions = [int(args.fmi_version)] if args.fmi_version else sorted(BUNDLED_MODELS.get(name.lower(), {2: 0}))
        for major in versions:
            path = build_fmu(name, major, out_dir=args.out, compiler=args.cc, verbose=args.verbose)
            print(f"built {path}")
    return 0


def _cmd_fmu_info(args) -> int:
    from .describe import fmu_info

    info = fmu_info(args.path)
    print(info)
    return 0


def _cmd_fmu_validate(args) -> int:
    from fmpy.validation import validate_fmu

    from .rig.fmu import read_fmu_description

    read_fmu_description(args.path)
    problems = validate_fmu(str(args.path))
    for p in problems:
        print(p)
    print(f"{args.path}: {'valid' if not problems else f'{len(problems)} problem(s)'}")
    return 0 if not problems else 1


def _pairs(items, flag: str) -> dict:
    """NAME=VALUE items -> {name: text}."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise DfidConfigError(f"{flag} takes NAME=VALUE, got {item!r}", field=flag)
        name, value = item.split("=", 1)
        out[name.strip()] = value.strip()
    return out


def _parse_named(items, flag):
    """NAME=VALUE items -> {name: float} (None when none given)."""
    if not items:
        return None
    out = {}
    for name, value in _pairs(items, flag).items():
        try:
            out[name] = float(value)
        except ValueError:
            raise DfidConfigError(f"{flag} {name}={value}: {value!r} is not a number", field=flag) from None
    return out


def _parse_range(text, flag: str, what: str):
    if text is None:
        return None
    try:
        lo, hi = (float(x) for x in str(text).split(":"))
    except ValueError:
        raise DfidConfigError(f"{flag} takes {what}, got {text!r}", field=flag) from None
    return lo, hi


def _plant_spec(args, outputs=None):
    from .spec import PlantSpec

    limits = {k: v for k, v in (("amplitude", _parse_named(getattr(args, "limit_amplitude", None), "--limit-amplitude")),
                                ("rate", _parse_named(getattr(args, "limit_rate", None), "--limit-rate")),
                                ("rms", _parse_named(getattr(args, "limit_rms", None), "--limit-rms"))) if v}
    try:
        return PlantSpec(fmu=args.fmu, inputs=args.input or None, outputs=outputs or args.output or None,
                         step_size=args.step_size, start=_pairs(args.start, "--start"), limits=limits)
    except DfidConfigError as exc:
        if not (exc.field or "").startswith("limits."):
            raise
        _, kind, *name = exc.field.split(".", 2)          # limits.amplitude.Q -> --limit-amplitude Q=...
        flag = f"--limit-{kind}" + (f" {name[0]}={limits[kind][name[0]]:g}" if name else "")
        why = str(exc).split(": ", 1)[-1]
        raise DfidConfigError(f"{flag}: {name[0] + ' ' if name else ''}{why}", field=f"--limit-{kind}") from None


def _check_threshold(value) -> None:
    """--threshold-db must be below 0 dB: at 0 dB the first test (the rig at rest) already 'converges'."""
    if value is not None and value >= 0:
        raise DfidConfigError(f"--threshold-db {value:g}: the threshold must be below 0 dB (e.g. -40); NEE 0 dB is an "
                              "error as large as the target, which the first test (a drive at rest) already meets",
                              field="--threshold-db")


def _check_output_file(path, flag: str) -> None:
    """The file ``path`` can be written (its folder exists or can be made, and takes a file), before anything
    is computed: checked by writing and removing a probe in the nearest existing folder."""
    import os
    from pathlib import Path

    path = Path(path)
    if path.is_dir():
        raise DfidConfigError(f"{flag} {path}: is a folder; give a file name", field=flag)
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise DfidConfigError(f"{flag} {path}: {parent} is not a folder", field=flag)
    probe = parent / f".dfid-write-probe.{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
        if path.exists() and not os.access(path, os.W_OK):
            raise PermissionError(13, "Permission denied")
    except OSError as exc:
        raise DfidConfigError(f"{flag} {path}: cannot write there ({exc.strerror or exc})", field=flag) from None


def _cmd_identify(args) -> int:
    import warnings
    from pathlib import Path

    from .identify import identify, model_quality
    from .io import read_timeseries_csv
    from .runner import open_rig
    from .spec import IdentificationSpec

    if args.method != "linearize" and args.rms is None:
        raise DfidConfigError("--rms is required: the excitation RMS in the input's units "
                              "(e.g. 2500 for the bundled suspension's force in N)", field="--rms")
    # every numeric option range-checked before the rig plays anything (the errors name the option)
    _check_output_file(args.out, "--out")
    band = _parse_range(args.band, "--band", "LOW:HIGH in Hz")
    try:
        IdentificationSpec(method=args.method, rms=args.rms, band_hz=band, duration_s=args.duration,
                           n_taps=args.taps, epochs=args.epochs, mu_n=args.mu, nperseg=args.nperseg, seed=args.seed)
    except DfidConfigError as exc:
        flag = {"rms": "--rms", "band_hz": "--band", "duration_s": "--duration", "n_taps": "--taps",
                "epochs": "--epochs", "mu_n": "--mu", "nperseg": "--nperseg", "seed": "--seed"}.get(exc.field, exc.field)
        raise DfidConfigError(f"{flag} {str(exc).split(': ', 1)[-1]}", field=flag) from None
    plant = _plant_spec(args)
    with open_rig(plant, check_repeatability=False) as rig:
        drive = None
        if args.drive:   # read (and checked) before anything is played, the repeatability probe too
            _, drive, _ = read_timeseries_csv(args.drive, channels=rig.inputs, step_size=rig.step_size)
        if band is not None and band[1] > 0.5 / rig.step_size:
            raise DfidConfigError(f"--band {args.band}: the high edge {band[1]:g} Hz is above the rig's Nyquist "
                                  f"frequency {0.5 / rig.step_size:g} Hz (step {rig.step_size:g} s)", field="--band")
        rig.check_repeatability()
        if not args.output:
            print(f"identify: fitting every output of the FMU, {list(rig.outputs)} (--output NAME, repeatable, "
                  "fits only those: a run uses its target's columns)", file=sys.stderr, flush=True)
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            model = identify(rig, args.method, band_hz=band,
                             rms=args.rms, duration_s=args.duration, seed=args.seed, n_taps=args.taps,
                             epochs=args.epochs, mu_n=args.mu, nperseg=args.nperseg, progress=True)
        if drive is not None:
            model.quality["drive"] = model_quality(model, rig, drive)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    model.info["fmu"] = str(Path(plant.path).resolve())   # lets dfid run point at this model (_model_hint)
    model.save(out)
    _print_model(model, out, args.drive)
    fresh = model.quality.get("fresh")
    if fresh is not None and fresh > -10.0:
        from .progress import say

        say(f"dfid: warning: the model predicts fresh data to only {fresh:.1f} dB NEE: the rig is far from linear at "
            f"--rms {args.rms:g} (or the excitation misses it); try a level near the drive's, or let dfid run "
            "identify from the target")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        png = out.with_suffix(".png")
        model.plot().savefig(png, dpi=120)
        print(f"wrote {png}")
    return 0


def _print_model(model, out, drive_file):
    print(f"model: {model.method}, {model.n_taps} taps, {list(model.inputs)} -> {list(model.outputs)}, "
          f"step {model.step_size:g} s ({model.info.get('wall_s', 0):.1f} s)")
    print(f"{'data':16s} {'NEE [dB]':>9s}")
    labels = {"identification": "identification", "fresh": "fresh excitation", "drive": f"drive {drive_file}"}
    for key, value in model.quality.items():
        print(f"{labels.get(key, key):16s} {value:9.2f}")
    print(f"wrote {out}")


def _parse_abort(items) -> dict:
    """--abort-response NAME=MAX | NAME=LOW:HIGH items -> {name: max or (low, high)}."""
    out = {}
    for name, value in _pairs(items, "--abort-response").items():
        try:
            out[name] = tuple(float(v) for v in value.split(":")) if ":" in value else float(value)
        except ValueError:
            raise DfidConfigError(f"--abort-response {name}={value}: give MAX or LOW:HIGH in the output's units",
                                  field="--abort-response") from None
    return out


def _run_spec(args):
    from .iterate.stopping import StopRule
    from .spec import TargetSpec

    for flag in ("fmu", "target"):
        if getattr(args, flag) is None:
            raise DfidConfigError(f"--{flag} is required (or --resume DIR)", field=f"--{flag}")

    target = TargetSpec(file=args.target, resample=args.resample)
    _check_threshold(args.threshold_db)
    stop = StopRule(threshold_db=args.threshold_db, threshold_on=args.threshold_on, rule=args.stop_rule,
                    max_iter=args.max_iter, patience=args.patience, accept=args.accept,
                    accept_mode="and" if args.accept_and_threshold else "instead",
                    damage_band=_parse_range(args.damage_band, "--damage-band", "A:B"))
    law_options = {} if args.step is None else {"step": args.step}
    shift = _parse_target_shift(args.target_shift)
    with _shift_errors_as_option():
        return _build_run_spec(args, target, stop, law_options, shift)


@contextlib.contextmanager
def _shift_errors_as_option():
    """A ``target_shift`` refusal (checked against the outputs and the target's rows) names ``--target-shift``."""
    try:
        yield
    except DfidConfigError as exc:
        if exc.field != "target_shift":
            raise
        raise DfidConfigError("--target-shift" + str(exc)[len("target_shift"):], field="--target-shift") from None


def _parse_target_shift(items):
    """--target-shift N | NAME=N items -> N (every channel), {name: N} or 0; the text must be an integer."""
    if not items:
        return 0
    out = {}
    for item in items:
        name, _, text = item.rpartition("=")
        try:
            n = int(text.strip())
        except ValueError:
            raise DfidConfigError(f"--target-shift {item}: {text.strip()!r} is not an integer number of samples "
                                  "(N or OUTPUT=N; -1 moves the target one sample earlier)",
                                  field="--target-shift") from None
        out[name.strip() or None] = n
    if None in out:
        if len(out) > 1:
            raise DfidConfigError("--target-shift: give N for every channel or OUTPUT=N per channel, not both",
                                  field="--target-shift")
        return out[None]
    return out


def _build_run_spec(args, target, stop, law_options, shift):
    from .spec import IdentificationSpec, LawSpec, RunSpec

    return RunSpec(plant=_plant_spec(args, outputs=args.output or target.columns()), target=target,
                   law=LawSpec(args.method, law_options), identification=IdentificationSpec(
                       method=args.identify_method, budget_s=args.identify_seconds, excitation=args.identify_excitation),
                   model=args.model, stop=stop, slices=tuple(_parse_range(s, "--slice", "T0:T1 in seconds")
                                                             for s in args.slice or []),
                   noise_db=args.noise_db, noise_seed=args.noise_seed, damage_exponent=args.damage_exponent,
                   drive_format=args.drive_format, drive0=args.drive0, abort_response=_parse_abort(args.abort_response),
                   ramp=_parse_range(args.ramp, "--ramp", "START_DB:STEP_DB, e.g. -12:3"), srs_damping=args.srs,
                   target_shift=shift)


def _resumed_spec(args):
    """The spec of the run in ``--resume DIR`` (its run.json); no other run option may be given."""
    import json
    from pathlib import Path

    from .errors import RunFolderError
    from .spec import RunSpec

    parser_defaults = build_parser().parse_args(["run", "--resume", args.resume])
    given = [k for k, v in vars(args).items() if k not in ("resume", "func") and v != getattr(parser_defaults, k)]
    if given:
        raise DfidConfigError(f"--resume takes every setting from {Path(args.resume) / 'run.json'}; drop "
                              + ", ".join("--" + k.replace("_", "-") for k in given), field="--resume")
    path = Path(args.resume) / "run.json"
    try:
        return RunSpec.from_dict(json.loads(path.read_text())["spec"])
    except FileNotFoundError:
        raise RunFolderError(f"nothing to resume in {args.resume}: it holds no run.json", field="--resume") from None
    except (ValueError, KeyError) as exc:
        raise RunFolderError(f"{path} is not a run description: {exc}", field="--resume") from None


def _cmd_run(args) -> int:
    from .runner import execute

    if args.resume:
        from pathlib import Path

        if args.out is not None and Path(args.out).resolve() != Path(args.resume).resolve():
            raise DfidConfigError(f"--resume {args.resume} writes into that folder; drop --out {args.out}",
                                  field="--out")
        # bare: every setting from DIR/run.json; with the run's options: they must be the recorded ones
        spec = _run_spec(args) if (args.fmu or args.target) else _resumed_spec(args)
        out = args.resume
    else:
        if args.out is None:
            raise DfidConfigError("--out is required (or --resume DIR)", field="--out")
        spec, out = _run_spec(args), args.out
        _model_hint(spec)
    outcome = execute(spec, out, progress=True, resume=bool(args.resume), overwrite=args.overwrite)
    s = outcome.summary
    goal = (f"the acceptance rule{' and ' + format(s['threshold_db'], 'g') + ' dB' if spec.stop.accept_mode == 'and' else ''}"
            if spec.stop.accept else f"{s['threshold_db']:g} dB")
    reached = (f"{goal} reached at iteration {s['iterations_to_threshold']}" if s["iterations_to_threshold"] is not None
               else f"{goal} not reached")
    print(f"{spec.law.name}: {s['status']}; {reached}; {s['iterations_played']} iteration(s) played; best NEE "
          f"{s['best_nee_db']:.2f} dB (target mean removed: {s['best_nee_dyn_db']:.2f} dB) at "
          f"iteration {s['best_iteration']}")
    if "acceptance" in s:
        a = s["acceptance"]
        print(f"acceptance ({a['rule']}) of iteration {s['best_iteration']}: "
              + ("accepted" if a["accepted"] else f"not accepted — {a['binding']}"))
    if s["error"]:
        print(f"dfid: {s['error']}", file=sys.stderr)
    print(f"wrote {', '.join(str(out) + '/' + n for n in ('log.csv', 'drive.csv', 'response.csv', 'summary.json'))}")
    return 1 if s["status"].startswith("aborted") else 0


def _model_hint(spec) -> None:
    """Without --model: name a model that ``dfid identify`` wrote for this FMU, inputs, outputs and step
    in the working folder, which --model would use instead of identifying again."""
    import json
    from pathlib import Path

    import numpy as np

    if spec.model is not None:
        return
    fmu = str(Path(spec.plant.path).resolve())
    for path in sorted(Path.cwd().glob("*.npz"))[:50]:
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
        except Exception:  # noqa: BLE001 - any other .npz is not a hint
            continue
        info = meta.get("info") or {}
        if info.get("fmu") != fmu or (spec.plant.inputs and list(spec.plant.inputs) != meta.get("inputs")) \
                or (spec.plant.outputs and list(spec.plant.outputs) != meta.get("outputs")) \
                or (spec.plant.step_size and abs(spec.plant.step_size - meta.get("step_size", 0)) > 1e-12):
            continue
        print(f"dfid: hint: {path.name} is a model of this FMU from dfid identify ({meta.get('inputs')} -> "
              f"{meta.get('outputs')}); --model {path.name} uses it instead of identifying again",
              file=sys.stderr, flush=True)
        return


def _print_status(status) -> None:
    from .report import markdown_table

    log = status["log"]
    if len(log):
        cols = [c for c in ("iteration", "nee_db", "nee_dyn_db", "event") if c in log]
        print(markdown_table(log[cols].fillna("")))
    print(f"{status['folder']}: {status['status']}; {status['completed_tests']} test(s) recorded"
          + (f"; best: iteration {status['best_iteration']} (NEE {status['best_nee_db']:.2f} dB)"
             if status["best_iteration"] is not None else ""))
    if status["next_drive"]:
        print(f"next: play {status['next_drive']} on the rig, then dfid iterate next {status['folder']} "
              "--response RESPONSE.csv")


def _cmd_iterate(args) -> int:
    from .external import iterate_init, iterate_next, iterate_status, iterate_with_command
    from .iterate.stopping import StopRule

    if args.iterate_command == "init":
        _check_threshold(args.threshold_db)
        law_options = {} if args.step is None else {"step": args.step}
        stop = StopRule(threshold_db=args.threshold_db, threshold_on=args.threshold_on, max_iter=args.max_iter)
        shift = _parse_target_shift(args.target_shift)
        with _shift_errors_as_option():
            status = iterate_init(args.target, args.model, args.out, law=args.method, law_options=law_options,
                                  stop=stop, drive0=args.drive0, drive_format=args.drive_format,
                                  abort_response=_parse_abort(args.abort_response), target_shift=shift,
                                  overwrite=args.overwrite)
    elif args.iterate_command == "next":
        status = iterate_next(args.folder, args.response, force=args.force)
    elif args.iterate_command == "run":
        status = iterate_with_command(args.folder, args.rig_command, timeout_s=args.timeout)
    else:
        status = iterate_status(args.folder)
    _print_status(status)
    return 0


def _cmd_convert(args) -> int:
    from pathlib import Path

    from .io import read_timeseries, write_timeseries
    from .rpc import RPC_SUFFIXES

    known = (".csv",) + RPC_SUFFIXES
    if Path(args.output).suffix.lower() not in known:
        raise DfidConfigError(f"{args.output}: unknown suffix {Path(args.output).suffix or '(none)'!r}; "
                              f"the output's suffix picks its format: {', '.join(known)}", field="output")
    t, data, names = read_timeseries(args.input)
    path = write_timeseries(args.output, t, data, names, datatype="int16" if args.int16 else "float")
    print(f"{args.input} -> {path}: {len(names)} channel(s) {list(names)}, {len(t)} samples, step "
          f"{(t[1] - t[0]) if len(t) > 1 else 0:g} s")
    return 0


def _cmd_paper(args) -> int:
    from pathlib import Path

    from .experiments.paper import run_paper

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise DfidConfigError(f"--out {out}: is a file; dfid paper writes a folder (results, figures, report)",
                              field="--out")
    _check_output_file(out / "results.md", "--out")
    run_paper(args.out, quick=args.quick, progress=True)
    from pathlib import Path

    print((Path(args.out) / "results.md").read_text())
    print(f"report: {Path(args.out) / 'report.md'}")
    return 0


def _cmd_target(args) -> int:
    import numpy as np

    if getattr(args, "target_command", None) == "prepare":
        return _cmd_target_prepare(args)
    if args.out is None:
        raise DfidConfigError("--out is required (the CSV file to write)", field="--out")

    from .io import write_timeseries_csv
    from .targets import band_energy_shares, preset_target

    d = preset_target(args.preset, args.duration, args.step, seed=args.seed)
    path = write_timeseries_csv(args.out, np.arange(d.shape[0]) * args.step, d, [args.name])
    print(f"{args.preset} target, {args.duration:g} s at {1 / args.step:g} Hz, seed {args.seed}: {path}")
    print((100 * band_energy_shares(d, args.step)).round(2).to_string(header=False) + "   (% of dynamic energy)")
    return 0


def _cmd_target_prepare(args) -> int:
    from pathlib import Path

    from .prepare import OPTIONS, cuts_path, html_path, prepare_target

    scale = _parse_named(args.scale, "--scale")
    out = Path(args.out)
    if out.suffix.lower() != ".csv":
        raise DfidConfigError(f"--out {out}: the target is written as CSV; give a .csv file", field="--out")
    try:
        prep = prepare_target(args.input, channels=args.channel, scale=scale, detrend=args.detrend, band=args.band,
                              step_size=args.step_size, crop=args.crop, fade=args.fade, keep_damage=args.keep_damage,
                              window_s=args.window, crossfade_s=args.crossfade,
                              damage_exponent=args.damage_exponent, fmu=args.fmu,
                              rest=_parse_named(args.rest, "--rest"))
    except DfidConfigError as exc:
        flag = OPTIONS.get(exc.field)
        if flag is None or not str(exc).startswith(exc.field):
            raise
        raise type(exc)(flag + str(exc)[len(exc.field):], field=flag) from None
    prep.write(out, html=not args.no_html)
    from .report import markdown_table

    r = prep.report
    show = r[["channel", "time_kept_pct", "damage_kept_pct", "rms_change_pct", "psd_change_db",
              "psd_shape_change_db", "max_step_before", "max_step_at_joins"]]
    print(markdown_table(show), end="")
    print(f"{args.input} -> {out}: {len(prep.frame.columns)} channel(s) {list(prep.frame.columns)}, "
          f"{len(prep.frame)} samples at {prep.step_size:g} s ({len(prep.frame) * prep.step_size:g} s)")
    print(f"wrote {out}, {cuts_path(out)}" + ("" if args.no_html else f", {html_path(out)}"))
    return 0


def _cmd_campaign(args) -> int:
    from .campaign import run_campaign

    if args.workers is not None and args.workers < 1:
        raise DfidConfigError(f"--workers must be >= 1, got {args.workers}", field="--workers")
    df = run_campaign(args.file, args.out, workers=args.workers, scheduler=args.scheduler,
                      retry_failed=args.retry_failed, progress=True)
    from .report import markdown_table

    show = [c for c in ("case", "status", "iterations_to_threshold", "best_nee_db", "wall_s") if c in df]
    print(markdown_table(df[show]) if len(df) else "no cases")
    return 0 if len(df) and (df["status"] != "failed").all() else 1


def _cmd_report(args) -> int:
    from .report import write_html_report

    path = write_html_report(args.folder, args.out, progress=True)
    print(f"wrote {path}")
    return 0


def _add_plant_options(p, output_help: str, required: bool = True):
    p.add_argument("--fmu", required=required, help="FMU path, or a bundled model name (suspension, halfcar, fullcar)")
    p.add_argument("--input", action="append", help="input variable, repeatable (default: the FMU's inputs)")
    p.add_argument("--output", action="append", help=f"output variable, repeatable (default: {output_help})")
    p.add_argument("--start", action="append", metavar="NAME=VALUE", help="parameter start value, repeatable")
    p.add_argument("--step-size", type=float, metavar="SECONDS",
                   help="communication step [s] (default: the FMU's default experiment)")


def _add_fmu_parser(sub):
    from .bundled import BUNDLED_MODELS

    fmu = sub.add_parser("fmu", help="build, inspect and validate FMUs")
    fsub = fmu.add_subparsers(dest="fmu_command", metavar="SUBCOMMAND")
    fsub.required = True
    b = fsub.add_parser("build", help="compile the bundled plant FMUs from their C sources into fmus/")
    b.add_argument("model", nargs="*", help=f"bundled model names {sorted(BUNDLED_MODELS)} (default: all)")
    b.add_argument("--fmi-version", choices=["2", "3"], help="build only this FMI version (default: all)")
    b.add_argument("--out", help="output folder (default: fmus/ of the source tree, or $DFID_FMI_FMU_DIR)")
    b.add_argument("--cc", help="C compiler (default: $CC, cc, gcc, clang)")
    b.add_argument("-v", "--verbose", action="store_true", help="print the compiler commands")
    b.set_defaults(func=_cmd_fmu_build)
    i = fsub.add_parser("info", help="print an FMU's version, kinds, variables and default experiment")
    i.add_argument("path", help="the .fmu file")
    i.set_defaults(func=_cmd_fmu_info)
    v = fsub.add_parser("validate", help="validate an FMU with fmpy")
    v.add_argument("path", help="the .fmu file")
    v.set_defaults(func=_cmd_fmu_validate)


def _add_identify_parser(sub):
    from .identify import METHODS
    from .spec import GIVEN_LEVEL_BAND_HZ, GIVEN_LEVEL_DURATION_S, GIVEN_LEVEL_N_TAPS, IdentificationSpec

    ident = IdentificationSpec()

    idp = sub.add_parser("identify", help="identify a linear FIR model of an FMU rig")
    _add_plant_options(idp, "all outputs")
    idp.add_argument("--method", default="lms", choices=list(METHODS))
    idp.add_argument("--rms", type=float, help="excitation RMS in the input's units (required but for linearize)")
    band = ":".join(f"{f:g}" for f in GIVEN_LEVEL_BAND_HZ)
    idp.add_argument("--band", default=band, help=f"excitation band LOW:HIGH in Hz (default {band})")
    idp.add_argument("--duration", type=float, default=GIVEN_LEVEL_DURATION_S,
                     help=f"excitation length in s (default {GIVEN_LEVEL_DURATION_S:g})")
    idp.add_argument("--seed", type=int, default=ident.seed,
                     help=f"excitation seed (default {ident.seed}; fresh data uses seed+1)")
    idp.add_argument("--taps", type=int, default=GIVEN_LEVEL_N_TAPS, help=f"FIR length (default {GIVEN_LEVEL_N_TAPS})")
    idp.add_argument("--epochs", type=int, default=ident.epochs, help=f"LMS epochs (default {ident.epochs})")
    idp.add_argument("--mu", type=float, default=ident.mu_n,
                     help=f"LMS initial normalized step (default {ident.mu_n:g})")
    idp.add_argument("--nperseg", type=int, default=ident.nperseg,
                     help=f"Welch segment for h1/h2/hv (default {ident.nperseg})")
    idp.add_argument("--drive", help="CSV drive (time + input column) to rate the model on as well")
    idp.add_argument("--out", required=True, help="model file to write (.npz)")
    idp.add_argument("--plot", action="store_true", help="also write a PNG of the model next to --out")
    idp.set_defaults(func=_cmd_identify)


def _add_run_parser(sub):
    from .identify import METHODS
    from .identify.auto import BUDGET_PER_INPUT_S, EXCITATIONS
    from .spec import IdentificationSpec
    from .io import DRIVE_FORMATS
    from .iterate import DEFAULT_LAW, LAWS
    from .iterate.stopping import STOP_RULES, THRESHOLD_ON, StopRule

    rp = sub.add_parser("run", help="iterate a drive file on an FMU rig until it replays a target")
    _add_plant_options(rp, "the target's columns", required=False)
    rp.add_argument("--target", help="target CSV (time [s] + one column per output) or RPC III .rsp (required)")
    rp.add_argument("--method", default=DEFAULT_LAW, choices=sorted(LAWS),
                    help=f"update law (default {DEFAULT_LAW}: the fewest tests on the plant zoo, "
                         "benchmarks/bench_zoo.py; pt-fxlms: the paper's)")
    rp.add_argument("--model", help="LinearModel .npz (default: identify one from the target)")
    _ident, _stop = IdentificationSpec(), StopRule()
    rp.add_argument("--identify-method", default=_ident.method, choices=[m for m in METHODS if m != "linearize"],
                    help=f"identification method when no --model is given (default {_ident.method})")
    rp.add_argument("--identify-seconds", type=float, default=None,
                    help=f"rig time the identification may take: probe, pilot, excitation and validation (default "
                         f"{BUDGET_PER_INPUT_S:g} s per input)")
    rp.add_argument("--identify-excitation", default=_ident.excitation, choices=list(EXCITATIONS),
                    help=f"identification excitation (default {_ident.excitation}: white unless white noise at the "
                         "target's response level would drive the rig more than twice the drive the target "
                         "needs; white: band-limited white noise at that level; test-level: the spectrum and "
                         "level of the drive the target needs, estimated through a low-level white pilot)")
    rp.add_argument("--step", type=float, help="mu_n for pt-fxlms, beta for the inverse methods (default 1)")
    rp.add_argument("--threshold-db", type=float, default=_stop.threshold_db,
                    help=f"stop at this NEE (default {_stop.threshold_db:g})")
    rp.add_argument("--threshold-on", default=_stop.threshold_on, choices=sorted(THRESHOLD_ON),
                    help=f"apply the threshold to the NEE with the target mean removed (nee_dyn) or to the paper's "
                         f"NEE on the target as given (nee; default {_stop.threshold_on})")
    rp.add_argument("--stop-rule", default=_stop.rule, choices=list(STOP_RULES),
                    help="several outputs: stop on the weighted total NEE or only when every channel passes "
                         f"(default {_stop.rule})")
    rp.add_argument("--max-iter", type=int, default=_stop.max_iter,
                    help=f"most iterations after the initial one (default {_stop.max_iter})")
    rp.add_argument("--accept", metavar="RULE",
                    help='stop when every channel meets this rule instead of the NEE threshold, e.g. '
                         '"rms_pct<=5,peak_pct<=10,psd_db<=1.5,damage=0.9:1.1,trac>=0.98"')
    rp.add_argument("--accept-and-threshold", action="store_true",
                    help="with --accept: the NEE threshold must be met as well")
    rp.add_argument("--slice", action="append", metavar="T0:T1", help="adapt only in this interval [s], repeatable")
    rp.add_argument("--resample", action="store_true", help="interpolate a target at another step onto the rig's")
    rp.add_argument("--target-shift", action="append", metavar="N|OUTPUT=N",
                    help="shift the target by N samples before the run (target[k - N]; -1 moves it one sample "
                         "earlier, the end repeating the last sample), for every channel or one output, "
                         "repeatable: -1 aligns a target made with fmpy.simulate_fmu (one sample late on "
                         "feedthrough outputs) with this project's convention; the run says when it sees a lag")
    rp.add_argument("--limit-amplitude", action="append", metavar="INPUT=MAX", help="largest |drive| (input units)")
    rp.add_argument("--limit-rate", action="append", metavar="INPUT=MAX", help="largest |d drive/dt| (units/s)")
    rp.add_argument("--limit-rms", action="append", metavar="INPUT=MAX", help="largest drive RMS (input units)")
    rp.add_argument("--noise-db", type=float, help="add seeded sensor noise at this SNR (dB re the target's RMS)")
    rp.add_argument("--noise-seed", type=int, default=0)
    rp.add_argument("--damage-exponent", type=float, default=5.0, help="Basquin exponent of the pseudo-damage (5)")
    rp.add_argument("--damage-band", metavar="A:B", help="also accept when every damage ratio is in [A, B]")
    rp.add_argument("--patience", type=int,
                    help=f"stop after this many iterations without {_stop.min_improvement_db:g} dB improvement")
    rp.add_argument("--drive-format", default="csv", choices=list(DRIVE_FORMATS),
                    help="also write the drive as an RPC III .drv file (32-bit float or int16)")
    rp.add_argument("--srs", type=float, nargs="?", const=0.05, metavar="DAMPING",
                    help="also log the shock-response-spectrum error (damping ratio, default 0.05): for "
                         "shock-like targets; the acceptance measure srs_db")
    rp.add_argument("--ramp", metavar="START_DB:STEP_DB",
                    help="bring the drive up in levels: start at START_DB (e.g. -12) of the target and rise by "
                         "STEP_DB (e.g. 3) each time a level passes the stop rule")
    rp.add_argument("--drive0", metavar="FILE", help="initial drive (CSV or RPC III .drv; default: zeros, at rest)")
    rp.add_argument("--abort-response", action="append", metavar="OUTPUT=MAX|OUTPUT=LOW:HIGH",
                    help="end the run when a test's response leaves these limits (and do not play a drive the "
                         "model predicts to leave them), repeatable")
    rp.add_argument("--out", help="output folder (required; refused if it holds another run)")
    rp.add_argument("--overwrite", action="store_true", help="empty --out of a previous run's files first")
    rp.add_argument("--resume", metavar="DIR",
                    help="continue the interrupted or killed run in DIR from its last completed test: alone, "
                         "every setting comes from DIR/run.json; with the run's options, they must be the same")
    rp.set_defaults(func=_cmd_run)


def _add_other_parsers(sub):
    from .targets import PRESETS

    cv = sub.add_parser("convert", help="convert a time history between CSV and RPC III (.rsp/.drv/.tim)")
    cv.add_argument("input", help="CSV or RPC III file")
    cv.add_argument("output", help="CSV or RPC III file (by suffix)")
    cv.add_argument("--int16", action="store_true", help="RPC III as 16-bit integers (full scale per channel)")
    cv.set_defaults(func=_cmd_convert)
    pp = sub.add_parser("paper", help="re-measure the paper's case studies and write a report")
    pp.add_argument("--out", default="results/paper", help="output folder (default results/paper)")
    pp.add_argument("--quick", action="store_true", help="reduced settings (a smoke test, ~30 s)")
    pp.set_defaults(func=_cmd_paper)
    tp = sub.add_parser("target", help="write a synthetic suspension-displacement target CSV")
    tp.add_argument("--preset", default="paper-like", choices=sorted(PRESETS))
    tp.add_argument("--duration", type=float, default=25.0, help="length in s (default 25)")
    tp.add_argument("--step", type=float, default=0.001, help="time step in s (default 0.001)")
    tp.add_argument("--seed", type=int, default=0)
    tp.add_argument("--name", default="y", help="column name (the FMU output, default y)")
    tp.add_argument("--out", help="CSV file to write (required)")
    tp.set_defaults(func=_cmd_target)
    tsub = tp.add_subparsers(dest="target_command", metavar="SUBCOMMAND")
    _add_target_prepare_parser(tsub)
    cp = sub.add_parser("campaign", help="run (or resume) a DFID campaign from a TOML file")
    cp.add_argument("file", help="campaign TOML file")
    cp.add_argument("--out", required=True, help="output folder")
    cp.add_argument("--workers", type=int, help="local worker processes (default: number of cores)")
    cp.add_argument("--scheduler", help="Dask distributed scheduler address (needs the [dask] extra)")
    cp.add_argument("--retry-failed", action="store_true", help="run failed cases again")
    cp.set_defaults(func=_cmd_campaign)
    rep = sub.add_parser("report", help="write a self-contained HTML report of a campaign or run folder")
    rep.add_argument("folder", help="campaign output folder or dfid run folder")
    rep.add_argument("--out", help="HTML file (default FOLDER/report.html)")
    rep.set_defaults(func=_cmd_report)


def _add_target_prepare_parser(tsub):
    from .prepare import DETRENDS

    pr = tsub.add_parser("prepare", help="make a target from a recording: channels, scaling, detrend, band-pass, "
                                         "resampling, crop, fades, fatigue editing; writes TARGET.csv, "
                                         "TARGET.cuts.csv and a before/after page TARGET.html")
    pr.add_argument("input", help="the recording (a data-logger file; CSV with time first)")
    pr.add_argument("--out", required=True, help="target CSV to write (TARGET.cuts.csv and TARGET.html beside it)")
    pr.add_argument("--channel", action="append", metavar="NAME[=NEWNAME]",
                    help="keep this channel, renamed (e.g. to the FMU's output), repeatable (default: all)")
    pr.add_argument("--scale", action="append", metavar="NAME=FACTOR", help="multiply a channel, repeatable")
    pr.add_argument("--detrend", choices=sorted(DETRENDS), help="remove the mean or a linear drift")
    pr.add_argument("--band", metavar="A:B", help="zero-phase band-pass A to B Hz (A = 0: low-pass)")
    pr.add_argument("--step-size", type=float, metavar="S",
                    help="the rig's step [s]: resample with an anti-alias filter (default: the FMU's step, else "
                         "the recording's)")
    pr.add_argument("--crop", metavar="T0:T1", help="keep T0 to T1 s of the recording")
    pr.add_argument("--fade", type=float, metavar="S",
                    help="raised-cosine fade from and to the rest value (--rest) at the ends [s]")
    pr.add_argument("--rest", action="append", metavar="NAME=VALUE",
                    help="a channel's rest value (the rig's operating point) the fades go from and to, "
                         "repeatable (default: its mean, zero after --detrend)")
    pr.add_argument("--keep-damage", type=float, metavar="FRACTION",
                    help="fatigue editing: cut the stretches that carry little rainflow pseudo-damage, keeping "
                         "this share of every channel's (e.g. 0.95)")
    pr.add_argument("--window", type=float, metavar="S",
                    help="fatigue-editing window [s] (default: 4 periods of the lowest band frequency)")
    pr.add_argument("--crossfade", type=float, metavar="S",
                    help="crossfade at each cut [s] (default: 1 period of the lowest band frequency)")
    pr.add_argument("--damage-exponent", type=float, default=5.0, help="Basquin exponent of the pseudo-damage (5)")
    pr.add_argument("--fmu", help="check the channels are this FMU's outputs and the step suits it "
                                  "(FMU path or bundled model name)")
    pr.add_argument("--no-html", action="store_true", help="do not write the before/after page")
    pr.set_defaults(func=_cmd_target)


def _add_iterate_parser(sub):
    from .io import DRIVE_FORMATS
    from .iterate import DEFAULT_LAW, LAWS
    from .iterate.stopping import THRESHOLD_ON, StopRule

    it = sub.add_parser("iterate", help="iterate with a physical rig or an external program, one test at a time "
                                        "(all state in a folder)")
    isub = it.add_subparsers(dest="iterate_command", metavar="SUBCOMMAND")
    isub.required = True
    i = isub.add_parser("init", help="check target and model, write the first drive into DIR")
    i.add_argument("--target", required=True, help="target CSV (time + one column per output) or RPC III .rsp")
    i.add_argument("--model", required=True, help="LinearModel .npz of the rig (dfid identify)")
    i.add_argument("--out", required=True, help="the folder that holds the iteration")
    i.add_argument("--method", default=DEFAULT_LAW, choices=sorted(LAWS), help=f"update law (default {DEFAULT_LAW})")
    i.add_argument("--step", type=float, help="mu_n for pt-fxlms, beta for the inverse methods (default 1)")
    _stop = StopRule()
    i.add_argument("--threshold-db", type=float, default=_stop.threshold_db,
                   help=f"stop at this NEE (default {_stop.threshold_db:g})")
    i.add_argument("--threshold-on", default=_stop.threshold_on, choices=sorted(THRESHOLD_ON))
    i.add_argument("--max-iter", type=int, default=_stop.max_iter,
                   help=f"most tests after the initial one (default {_stop.max_iter})")
    i.add_argument("--drive0", metavar="FILE", help="first drive (CSV or .drv; default zeros)")
    i.add_argument("--drive-format", default="csv", choices=list(DRIVE_FORMATS), help="format of the drive files")
    i.add_argument("--abort-response", action="append", metavar="OUTPUT=MAX|OUTPUT=LOW:HIGH")
    i.add_argument("--target-shift", action="append", metavar="N|OUTPUT=N",
                   help="shift the target by N samples before the iteration (target[k - N]), for every channel "
                        "or one output, repeatable; as dfid run --target-shift")
    i.add_argument("--overwrite", action="store_true", help="empty DIR of a previous run's files first")
    i.set_defaults(func=_cmd_iterate)
    n = isub.add_parser("next", help="record the measured response to the last drive, write the next drive")
    n.add_argument("folder", help="the iteration's folder")
    n.add_argument("--response", required=True, help="measured response (CSV or RPC III .rsp)")
    n.add_argument("--force", action="store_true",
                   help="record a response bit-identical to an earlier test's (refused otherwise: the same file "
                        "given twice)")
    n.set_defaults(func=_cmd_iterate)
    s = isub.add_parser("status", help="the log so far and what comes next")
    s.add_argument("folder")
    s.set_defaults(func=_cmd_iterate)
    r = isub.add_parser("run", help="go on, playing every test through an external program")
    r.add_argument("folder")
    r.add_argument("--rig-command", required=True, metavar="CMD",
                   help='command run once per test, e.g. "play {drive} {response}" ({drive_drv} / '
                        "{response_rsp} for RPC III files)")
    r.add_argument("--timeout", type=float, help="longest one test may take [s]")
    r.set_defaults(func=_cmd_iterate)


class _Parser(argparse.ArgumentParser):
    """argparse, with a usage error as one line ``dfid: error: ...`` (exit 2) like every other error."""

    def error(self, message):
        sub = self.prog.partition(" ")[2]
        self.exit(2, f"dfid: error: {sub + ': ' if sub else ''}{message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="dfid", description="Drive file identification for FMU test-rig plants.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    _add_fmu_parser(sub)
    _add_identify_parser(sub)
    _add_run_parser(sub)
    _add_iterate_parser(sub)
    _add_other_parsers(sub)
    return parser


#: options whose value may start with "-" (``--ramp -12:3``), which argparse would take for an option
_NEGATIVE_VALUE_OPTIONS = ("--ramp", "--band", "--slice", "--damage-band", "--target-shift", "--crop")


def _join_negative_values(argv: list) -> list:
    """``["--ramp", "-12:3"]`` -> ``["--ramp=-12:3"]``."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] in _NEGATIVE_VALUE_OPTIONS and i + 1 < len(argv) and argv[i + 1].startswith("-") \
                and argv[i + 1][1:2].isdigit():
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def main(argv=None) -> int:
    """The ``dfid`` command: a project error is one line on stderr (exit 2), Ctrl-C one line (exit 130);
    a bug keeps its traceback."""
    parser = build_parser()
    args = parser.parse_args(_join_negative_values(sys.argv[1:] if argv is None else list(argv)))
    saved = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        return int(args.func(args) or 0)
    except DfidInterrupted as exc:
        print(f"dfid: {exc}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("dfid: interrupted", file=sys.stderr)
        return 130
    except DfidError as exc:
        print(f"dfid: error: {exc}", file=sys.stderr)
        return 2
    finally:
        warnings.showwarning = saved


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """A dfid-fmi warning as one line ``dfid: warning: ...`` (no source line); any other the default way."""
    from .errors import DfidWarning

    if not issubclass(category, DfidWarning):   # what Python's own showwarning writes
        (sys.stderr if file is None else file).write(warnings.formatwarning(message, category, filename, lineno, line))
        return
    from .progress import say

    say(f"dfid: warning: {message}", file=sys.stderr if file is None else file)



#: functions that run as finalizers (garbage collection): a KeyboardInterrupt raised inside one is not
#: propagated but printed as "Exception ignored in ..." with a traceback, and lost (measured: llvmlite's
#: ``__del__``, numba's type-disposal weakref callback)
_FINALIZERS = ("__del__", "_on_type_disposal", "_remove", "callback")
#: packages whose Python code runs as callbacks from C (llvmlite's object-cache notification during numba
#: compilation, measured): an exception there is printed and lost too
_CALLBACK_PACKAGES = ("/llvmlite/", "/numba/")


def _sigint(signum, frame):
    """Ctrl-C: KeyboardInterrupt, but never inside a finalizer or a C callback — there it is delivered again
    50 ms later, until it lands in ordinary code."""
    import threading

    f = frame
    for _ in range(6):
        if f is None:
            break
        if f.f_code.co_name in _FINALIZERS or any(part in f.f_code.co_filename for part in _CALLBACK_PACKAGES):
            hold_interrupt()                 # the loop raises it after the test being played at the latest
            threading.Timer(0.05, _redeliver).start()
            return
        f = f.f_back
    if interrupt_held():
        raise_held_interrupt()
    raise KeyboardInterrupt


def _redeliver():
    """Send the held Ctrl-C again, unless the loop has raised it meanwhile."""
    import os

    if interrupt_held():
        os.kill(os.getpid(), signal.SIGINT)


def console() -> int:
    """The console script: :func:`main` with a Ctrl-C that is never lost in a finalizer, then Ctrl-C is
    ignored while the interpreter exits (everything is on disk by then)."""
    signal.signal(signal.SIGINT, _sigint)
    rc = main()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    return rc


if __name__ == "__main__":  # pragma: no cover
    sys.exit(console())

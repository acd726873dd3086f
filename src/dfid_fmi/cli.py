"""The ``dfid`` command."""

from __future__ import annotations

import argparse
import sys

from .errors import DfidError

__all__ = ["main"]


def _cmd_fmu_build(args) -> int:
    from .fmus import BUNDLED_MODELS, build_fmu

    names = args.model or sorted(BUNDLED_MODELS)
    for name in names:
        versions = [int(args.fmi_version)] if args.fmi_version else sorted(BUNDLED_MODELS.get(name.lower(), {2: 0}))
        for major in versions:
            path = build_fmu(name, major, out_dir=args.out, compiler=args.cc, verbose=args.verbose)
            print(f"built {path}")
    return 0


def _cmd_fmu_info(args) -> int:
    from .fmus import fmu_info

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


def _parse_start(items) -> dict:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise ValueError(f"--start takes NAME=VALUE, got {item!r}")
        name, value = item.split("=", 1)
        out[name.strip()] = value.strip()
    return out


def _parse_named(items, flag):
    """NAME=VALUE items -> {name: float} (None when none given)."""
    if not items:
        return None
    out = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"{flag} takes INPUT=VALUE, got {item!r}")
        name, value = item.split("=", 1)
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"{flag} {item!r}: {value!r} is not a number") from None
    return out


def _cmd_convert(args) -> int:
    from .io import read_timeseries, write_timeseries

    t, data, names = read_timeseries(args.input)
    path = write_timeseries(args.output, t, data, names, datatype="int16" if args.int16 else "float")
    print(f"{args.input} -> {path}: {len(names)} channel(s) {list(names)}, {len(t)} samples, step "
          f"{(t[1] - t[0]) if len(t) > 1 else 0:g} s")
    return 0


def _parse_band(text: str):
    try:
        lo, hi = (float(x) for x in text.split(":"))
    except ValueError:
        raise ValueError(f"--band takes LOW:HIGH in Hz, got {text!r}") from None
    return lo, hi


def _resolve_fmu(text: str):
    """A path, or the name of a bundled model (built when missing)."""
    from pathlib import Path

    from .fmus import BUNDLED_MODELS, bundled_fmu

    p = Path(text)
    if not p.exists() and p.suffix == "" and text.lower() in BUNDLED_MODELS:
        return bundled_fmu(text.lower())
    return p


def _open_rig(args):
    from .rig import FmuRig

    return FmuRig(_resolve_fmu(args.fmu), inputs=args.input or None, outputs=args.output or None,
                  start_values=_parse_start(args.start))


def _cmd_identify(args) -> int:
    import warnings
    from pathlib import Path

    from .identify import identify, model_quality
    from .io import read_timeseries_csv

    with _open_rig(args) as rig:
        if args.method != "linearize" and args.rms is None:
            raise ValueError("--rms is required: the excitation RMS in the input's units "
                             f"({rig.inputs[0]}; e.g. 2500 for the bundled suspension's force in N)")
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            model = identify(rig, args.method, band_hz=_parse_band(args.band), rms=args.rms,
                             duration_s=args.duration, seed=args.seed, n_taps=args.taps, epochs=args.epochs,
                             mu_n=args.mu, nperseg=args.nperseg, progress=True)
        if args.drive:
            _, drive, _ = read_timeseries_csv(args.drive, channels=rig.inputs, step_size=rig.step_size)
            model.quality["drive"] = model_quality(model, rig, drive)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    model.save(out)
    print(f"model: {model.method}, {model.n_taps} taps, {list(model.inputs)} -> {list(model.outputs)}, "
          f"step {model.step_size:g} s ({model.info.get('wall_s', 0):.1f} s)")
    print(f"{'data':16s} {'NEE [dB]':>9s}")
    labels = {"identification": "identification", "fresh": "fresh excitation", "drive": f"drive {args.drive}"}
    for key, value in model.quality.items():
        print(f"{labels.get(key, key):16s} {value:9.2f}")
    print(f"wrote {out}")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        fig = model.plot()
        png = out.with_suffix(".png")
        fig.savefig(png, dpi=120)
        print(f"wrote {png}")
    return 0


def _target_columns(path):
    import pandas as pd

    from .io import TimeSeriesError
    from .rpc import RPC_SUFFIXES, read_rpc

    if str(path).lower().endswith(RPC_SUFFIXES):
        return list(read_rpc(path)[2])

    try:
        cols = [str(c).strip() for c in pd.read_csv(path, nrows=0).columns]
    except FileNotFoundError:
        raise TimeSeriesError(f"target file not found: {path}") from None
    except pd.errors.EmptyDataError:
        raise TimeSeriesError(f"{path} is empty") from None
    return cols[1:]


def _cmd_run(args) -> int:
    import json
    import time
    from pathlib import Path

    from .identify import LinearModel
    from .identify.auto import model_for_target
    from .iterate import DfidAborted, make_law, parse_slice, run_dfid
    from .rig import FmuRig
    from .targets import load_target_csv

    import numpy as np

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fmu = _resolve_fmu(args.fmu)
    from .rig.fmu import read_fmu_description

    fmu_units = {v.name: (v.unit or "") for v in read_fmu_description(fmu).modelVariables}
    outputs = args.output or _target_columns(args.target)
    slices = [parse_slice(s) for s in args.slice or []]
    t_start = time.perf_counter()
    from .iterate import DriveLimits
    from .rig import NoisyRig

    limits = DriveLimits(amplitude=_parse_named(args.limit_amplitude, "--limit-amplitude"),
                         rate=_parse_named(args.limit_rate, "--limit-rate"),
                         rms=_parse_named(args.limit_rms, "--limit-rms"))
    with FmuRig(fmu, inputs=args.input or None, outputs=outputs, start_values=_parse_start(args.start)) as fmu_rig:
        t, target = load_target_csv(args.target, fmu_rig.outputs, fmu_rig.step_size, resample=args.resample)
        rig = fmu_rig
        if args.noise_db is not None:
            ref = np.sqrt(np.mean((target - target.mean(axis=0)) ** 2, axis=0))
            rig = NoisyRig(fmu_rig, snr_db=args.noise_db, reference_rms=ref, seed=args.noise_seed)
        if args.model:
            model = LinearModel.load(args.model)
        else:
            model = model_for_target(rig, target, method=args.identify_method, progress=True)
            model.save(out / "model.npz")
        law = make_law(args.method, args.step, rig=rig, model=model)
        try:
            band = None if args.damage_band is None else tuple(float(v) for v in args.damage_band.split(":"))
            result = run_dfid(rig, target, law, model=model, threshold_db=args.threshold_db,
                              max_iter=args.max_iter, slices=slices, log_path=out / "log.csv", progress=True,
                              threshold_on=args.threshold_on, limits=limits if limits.active() else None,
                              damage_exponent=args.damage_exponent, damage_band=band, patience=args.patience)
            status = "converged" if result.converged else "not converged"
        except DfidAborted as exc:
            result = exc.result
            status = f"aborted: {exc}"
    result.save(out)
    if args.drive_format in ("drv", "drv-int16"):
        from .rpc import write_rpc

        units = [fmu_units.get(n, "") for n in result.inputs]
        write_rpc(out / "drive.drv", result.time, result.drive, result.inputs, units,
                  datatype="int16" if args.drive_format == "drv-int16" else "float")
    if result.stop_event:
        status = f"{status}; {result.stop_event}"
    summary = {"status": status, "method": args.method, "law": result.law, "fmu": str(fmu),
               "inputs": list(result.inputs), "outputs": list(result.outputs),
               "iterations_played": int(len(result.log) - 1),
               "iterations_to_threshold": result.iterations_to_threshold, "threshold_db": args.threshold_db,
               "best_iteration": result.best_iteration, "final_nee_db": result.final_nee_db,
               "final_nee_dyn_db": float(result.log["nee_dyn_db"].iloc[result.best_iteration]),
               "model": {"method": model.method, "n_taps": model.n_taps, "quality": model.quality},
               "wall_s": round(time.perf_counter() - t_start, 2)}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    reached = (f"-40 dB reached at iteration {result.iterations_to_threshold}"
               if result.iterations_to_threshold is not None else f"threshold {args.threshold_db:g} dB not reached")
    print(f"{args.method}: {status}; {reached}; {len(result.log) - 1} iteration(s) played; best NEE "
          f"{summary['final_nee_db']:.2f} dB (target mean removed: {summary['final_nee_dyn_db']:.2f} dB) at "
          f"iteration {result.best_iteration}")
    print(f"wrote {out / 'log.csv'}, {out / 'drive.csv'}, {out / 'response.csv'}, {out / 'summary.json'}")
    return 0 if not status.startswith("aborted") else 1


def _cmd_paper(args) -> int:
    from .paper import run_paper

    run_paper(args.out, quick=args.quick, progress=True)
    from pathlib import Path

    print((Path(args.out) / "results.md").read_text())
    print(f"report: {Path(args.out) / 'report.md'}")
    return 0


def _cmd_target(args) -> int:
    import numpy as np

    from .io import write_timeseries_csv
    from .targets import band_energy_shares, preset_target

    d = preset_target(args.preset, args.duration, args.step, seed=args.seed)
    path = write_timeseries_csv(args.out, np.arange(d.shape[0]) * args.step, d, [args.name])
    print(f"{args.preset} target, {args.duration:g} s at {1 / args.step:g} Hz, seed {args.seed}: {path}")
    print((100 * band_energy_shares(d, args.step)).round(2).to_string(header=False) + "   (% of dynamic energy)")
    return 0


def _cmd_campaign(args) -> int:
    from .campaign import run_campaign

    df = run_campaign(args.file, args.out, workers=args.workers, scheduler=args.scheduler,
                      retry_failed=args.retry_failed, progress=True)
    from .report import markdown_table

    show = [c for c in ("case", "status", "iterations_to_threshold", "final_nee_db", "wall_s") if c in df]
    print(markdown_table(df[show]) if len(df) else "no cases")
    return 0 if len(df) and (df["status"] != "failed").all() else 1


def _cmd_report(args) -> int:
    from .report import write_html_report

    path = write_html_report(args.folder, args.out)
    print(f"wrote {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dfid", description="Drive file identification for FMU test-rig plants.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    fmu = sub.add_parser("fmu", help="build, inspect and validate FMUs")
    fsub = fmu.add_subparsers(dest="fmu_command", metavar="SUBCOMMAND")
    fsub.required = True

    b = fsub.add_parser("build", help="compile the bundled plant FMUs from their C sources into fmus/")
    b.add_argument("model", nargs="*", help="bundled model names (default: all)")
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

    idp = sub.add_parser("identify", help="identify a linear FIR model of an FMU rig")
    idp.add_argument("--fmu", required=True, help="FMU path, or a bundled model name (suspension)")
    idp.add_argument("--input", action="append", help="input variable (default: the FMU's inputs)")
    idp.add_argument("--output", action="append", help="output variable, repeatable (default: all outputs)")
    idp.add_argument("--start", action="append", metavar="NAME=VALUE", help="parameter start value, repeatable")
    idp.add_argument("--method", default="lms", choices=["lms", "ls", "h1", "h2", "hv", "linearize"])
    idp.add_argument("--rms", type=float, help="excitation RMS in the input's units (required but for linearize)")
    idp.add_argument("--band", default="0:40", help="excitation band LOW:HIGH in Hz (default 0:40)")
    idp.add_argument("--duration", type=float, default=60.0, help="excitation length in s (default 60)")
    idp.add_argument("--seed", type=int, default=0, help="excitation seed (default 0; fresh data uses seed+1)")
    idp.add_argument("--taps", type=int, default=1000, help="FIR length (default 1000)")
    idp.add_argument("--epochs", type=int, default=100, help="LMS epochs (default 100)")
    idp.add_argument("--mu", type=float, default=0.5, help="LMS initial normalized step (default 0.5)")
    idp.add_argument("--nperseg", type=int, default=8192, help="Welch segment for h1/h2/hv (default 8192)")
    idp.add_argument("--drive", help="CSV drive (time + input column) to rate the model on as well")
    idp.add_argument("--out", required=True, help="model file to write (.npz)")
    idp.add_argument("--plot", action="store_true", help="also write a PNG of the model next to --out")
    idp.set_defaults(func=_cmd_identify)

    rp = sub.add_parser("run", help="iterate a drive file on an FMU rig until it replays a target")
    rp.add_argument("--fmu", required=True, help="FMU path, or a bundled model name (suspension)")
    rp.add_argument("--input", action="append", help="input variable, repeatable (default: the FMU's inputs)")
    rp.add_argument("--output", action="append", help="output variable, repeatable (default: the target's columns)")
    rp.add_argument("--target", required=True, help="target CSV (time [s] + one column per output) or RPC III .rsp")
    rp.add_argument("--method", default="pt-fxlms",
                    choices=["pt-fxlms", "inverse-fir", "inverse-frf", "pt-linesearch", "pt-cg", "norm-optimal",
                             "refit-inverse", "nonlinear-model"],
                    help="update law (nonlinear-model: offline iteration on a fitted NARX model, the fastest)")
    rp.add_argument("--model", help="LinearModel .npz (default: identify one from the target)")
    rp.add_argument("--identify-method", default="ls", choices=["ls", "lms", "h1"],
                    help="identification method when no --model is given (default ls)")
    rp.add_argument("--step", type=float, help="mu_n for pt-fxlms, beta for the inverse methods (default 1)")
    rp.add_argument("--threshold-db", type=float, default=-40.0, help="stop at this NEE (default -40)")
    rp.add_argument("--threshold-on", default="nee", choices=["nee", "nee_dyn"],
                    help="apply the threshold to the paper's NEE or to the one with the target mean removed")
    rp.add_argument("--max-iter", type=int, default=50, help="most iterations after the initial one (default 50)")
    rp.add_argument("--slice", action="append", metavar="T0:T1", help="adapt only in this interval [s], repeatable")
    rp.add_argument("--start", action="append", metavar="NAME=VALUE", help="parameter start value, repeatable")
    rp.add_argument("--resample", action="store_true", help="interpolate a target at another step onto the rig's")
    rp.add_argument("--limit-amplitude", action="append", metavar="INPUT=MAX", help="largest |drive| (input units)")
    rp.add_argument("--limit-rate", action="append", metavar="INPUT=MAX", help="largest |d drive/dt| (units/s)")
    rp.add_argument("--limit-rms", action="append", metavar="INPUT=MAX", help="largest drive RMS (input units)")
    rp.add_argument("--noise-db", type=float, help="add seeded sensor noise at this SNR (dB re the target's RMS)")
    rp.add_argument("--noise-seed", type=int, default=0)
    rp.add_argument("--damage-exponent", type=float, default=5.0, help="Basquin exponent of the pseudo-damage (5)")
    rp.add_argument("--damage-band", metavar="A:B", help="also accept when every damage ratio is in [A, B]")
    rp.add_argument("--patience", type=int, help="stop after this many iterations without 0.1 dB improvement")
    rp.add_argument("--drive-format", default="csv", choices=["csv", "drv", "drv-int16"],
                    help="also write the drive as an RPC III .drv file (32-bit float or int16)")
    rp.add_argument("--out", required=True, help="output folder")
    rp.set_defaults(func=_cmd_run)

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
    tp.add_argument("--preset", default="paper-like", choices=["paper-like", "broadband"])
    tp.add_argument("--duration", type=float, default=25.0, help="length in s (default 25)")
    tp.add_argument("--step", type=float, default=0.001, help="time step in s (default 0.001)")
    tp.add_argument("--seed", type=int, default=0)
    tp.add_argument("--name", default="y", help="column name (the FMU output, default y)")
    tp.add_argument("--out", required=True, help="CSV file to write")
    tp.set_defaults(func=_cmd_target)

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
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (DfidError, ValueError, FileNotFoundError) as exc:
        print(f"dfid: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

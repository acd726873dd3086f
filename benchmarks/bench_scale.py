"""Scale: one MIMO DFID iteration on rig-sized problems (N x N channels, records up to 1 h at 1 kHz).

    python benchmarks/bench_scale.py [--sizes 8,12] [--durations 25,1200,3600]
                                     [--laws pt-fxlms,inverse-frf,adaptive-frf] [--cubic-sizes 8] [--quick]

Plants: N masses in a chain (mass m, a spring k to ground each, neighbours coupled by springs kc),
modal damping ζ = 0.02 on every mode (lowest mode 5 Hz, highest ≈ 8.7 Hz), a force on each mass
and its displacement measured: a linear `PythonRig` (`linear_plant`, ZOH) and, for the sizes in
``--cubic-sizes``, a nonlinear variant with cubic springs to ground (k3 x³, ≈ 30 % of the linear
spring force at 2σ of the target), integrated by RK4 in a numba kernel defined here.

Model for the laws: the plant's exact small-signal FIR (`numeric_linearization`, ``--taps`` taps;
with ζ = 0.02 at 5 Hz the pulse response decays as e^(-0.63 t), 8192 taps leave ≈ -45 dB), with
the identification band 0–20 Hz recorded so the inverse laws taper there. Target: Gaussian noise
band-limited to 0.2–15 Hz (an ideal filter), faded in and out over 1 s, 0.01 m RMS per channel.

Every case runs in a fresh (spawned) process and is timed separately:

* identification: one process per (plant, size), `identify(rig, --id, rms=..., duration_s=--id-s,
  n_taps=--id-taps, validate=False)`: MIMO H1 (default) or LS from one multi-input excitation
  (plays included). It does not depend on the target length.
* per (plant, size, record length, law): law set-up; one play; the first correction (from a zero
  drive) and a second one after playing the corrected drive (the one that matters for the
  adaptive law's secant update and Anderson step); the log: its set-up (target damage, PSD
  bands) and one `IterationLog.add` row with every metric `run_dfid` logs by default (NEE per
  channel, TRAC, rainflow pseudo-damage ratio, third-octave PSD error), plus the shock response
  spectrum the log adds when ``srs_damping`` is set; and the process's peak resident memory
  (``ru_maxrss``). "iteration" = play + second correction + log row.
* per (plant, size, record length) and law of ``--loop-laws`` (default adaptive-frf): the whole
  loop, `run_dfid` for ``--loop-tests`` tests, as `dfid run` iterates (best-drive copies,
  rollback state and log included): "iteration" = the largest per-test wall time after the first
  (play + log row + the correction that follows), and the process's peak memory.

A case whose process passes ``--timeout`` seconds or ``--max-rss-gb`` resident memory is stopped
and reported as skipped (with what was predicted or seen). Prints one Markdown table.
Goals (issue 17): at 1 h × 8×8 and at 20 min × 12×12 one iteration ≤ 10 s, peak ≤ 4 GB, set-up ≤ 30 s.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import queue as queue_mod
import resource
import time

import numba
import numpy as np

H = 0.001                  # step [s]
MASS, ZETA, F1_HZ = 100.0, 0.02, 5.0
K_GROUND = MASS * (2 * np.pi * F1_HZ) ** 2
K_COUPLE = 0.5 * K_GROUND
K_CUBIC = 7.0e7            # N/m^3
TARGET_RMS, TARGET_HZ, BAND_HZ = 0.01, 15.0, (0.0, 20.0)
ID_RMS = 300.0             # N per input (≈ the target's displacement level)


# --------------------------------------------------------------------------- plants

def _matrices(n):
    """(M, C, K) of the chain: modal damping ZETA on every mode."""
    k = np.diag([K_GROUND + 2 * K_COUPLE] * n) - K_COUPLE * (np.eye(n, k=1) + np.eye(n, k=-1))
    k[0, 0] -= K_COUPLE
    k[-1, -1] -= K_COUPLE
    w2, phi = np.linalg.eigh(k / MASS)              # mass-normalized modes (M = m I)
    c = MASS * phi @ np.diag(2 * ZETA * np.sqrt(w2)) @ phi.T
    return MASS * np.eye(n), c, k


def _names(n):
    return [f"F{i + 1}" for i in range(n)], [f"x{i + 1}" for i in range(n)]


def linear_chain(n):
    from dfid_fmi.rig.python_plants import linear_plant

    m, c, k = _matrices(n)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-k / MASS, -c / MASS]])
    b = np.vstack([np.zeros((n, n)), np.eye(n) / MASS])
    cc = np.hstack([np.eye(n), np.zeros((n, n))])
    ins, outs = _names(n)
    return linear_plant(a, b, cc, step_size=H, inputs=ins, outputs=outs, name=f"chain{n}")


@numba.njit(cache=True, inline="always")
def _cubic_acc(f, x, v, c, k, k3, m, out):
    n = x.shape[0]
    for i in range(n):
        acc = f[i] - k3 * x[i] * x[i] * x[i]
        for j in range(n):
            acc -= c[i, j] * v[j] + k[i, j] * x[j]
        out[i] = acc / m


@numba.njit(cache=True)
def _cubic_kernel(drive, out, c, k, k3, m, h, n_sub):
    """RK4 (n_sub sub-steps, force held) of m x'' + C x' + K x + k3 x³ = F; out[k] = x before stepping."""
    n_rows, n = drive.shape
    x, v = np.zeros(n), np.zeros(n)
    xs, vs = np.zeros(n), np.zeros(n)
    a1, a2, a3, a4 = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    v2, v3, v4 = np.zeros(n), np.zeros(n), np.zeros(n)
    dt = h / n_sub
    for r in range(n_rows):
        f = drive[r]
        for i in range(n):
            out[r, i] = x[i]
        if r == n_rows - 1:
            break
        for _ in range(n_sub):
            _cubic_acc(f, x, v, c, k, k3, m, a1)
            for i in range(n):
                xs[i] = x[i] + 0.5 * dt * v[i]
                v2[i] = v[i] + 0.5 * dt * a1[i]
            _cubic_acc(f, xs, v2, c, k, k3, m, a2)
            for i in range(n):
                xs[i] = x[i] + 0.5 * dt * v2[i]
                v3[i] = v[i] + 0.5 * dt * a2[i]
            _cubic_acc(f, xs, v3, c, k, k3, m, a3)
            for i in range(n):
                xs[i] = x[i] + dt * v3[i]
                v4[i] = v[i] + dt * a3[i]
            _cubic_acc(f, xs, v4, c, k, k3, m, a4)
            for i in range(n):
                x[i] = x[i] + dt / 6.0 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
                v[i] = v[i] + dt / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])
        for i in range(n):
            if not (np.isfinite(x[i]) and np.isfinite(v[i])):
                return 1, r
    return 0, n_rows


def cubic_chain(n, n_sub=2):
    from dfid_fmi.rig.python_plants import PythonPlant

    _, c, k = _matrices(n)
    c, k = np.ascontiguousarray(c), np.ascontiguousarray(k)
    ins, outs = _names(n)

    def kernel(drive, params, out, h):
        return _cubic_kernel(np.ascontiguousarray(drive), out, c, k, K_CUBIC, MASS, h, n_sub)

    return PythonPlant(name=f"cubic-chain{n}", inputs=tuple(ins), outputs=tuple(outs), parameters={},
                       default_step_size=H, kernel=kernel,
                       failures={1: "the state became non-finite"})


def _rig(plant, n):
    from dfid_fmi import PythonRig

    rig = PythonRig(linear_chain(n) if plant == "linear" else cubic_chain(n))
    rig.play(np.zeros((10, n)))            # compile outside the timing
    return rig


def _peak_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# --------------------------------------------------------------------------- cases (child processes)

def _identify_case(plant, n, method, id_s, id_taps, nperseg, q):
    from dfid_fmi.identify import identify

    rig = _rig(plant, n)
    t0 = time.perf_counter()
    model = identify(rig, method, rms=ID_RMS, duration_s=id_s, n_taps=id_taps, band_hz=BAND_HZ,
                     nperseg=nperseg, validate=False)
    t_id = time.perf_counter() - t0
    q.put(dict(kind="id", identify_s=t_id, quality_db=float(model.quality["identification"]),
               peak_rss_mb=_peak_mb()))


def _law(name):
    from dfid_fmi.iterate import AdaptiveInverseFRF, InverseFRF, PTFxLMS

    return {"pt-fxlms": PTFxLMS, "inverse-frf": InverseFRF, "adaptive-frf": AdaptiveInverseFRF}[name](1.0)


def _target(n, seconds):
    """Gaussian noise band-limited to 0.2–TARGET_HZ (an ideal filter: no energy left above the model's band,
    which no band-limited law could correct), faded in and out over 1 s (a field record starts at rest)."""
    from scipy import signal

    k = int(round(seconds / H))
    spec = np.fft.rfft(np.random.default_rng(0).standard_normal((k, n)), axis=0)
    f = np.fft.rfftfreq(k, H)
    spec[(f < 0.2) | (f > TARGET_HZ)] = 0.0
    t = np.fft.irfft(spec, n=k, axis=0)
    del spec
    t *= signal.windows.tukey(k, 2.0 / seconds)[:, None]
    t *= TARGET_RMS / np.sqrt(np.mean(t * t, axis=0))
    return t


def _problem(plant, n, seconds, taps):
    """(rig, model, target): the plant, its exact small-signal FIR (band 0–20 Hz recorded), the target."""
    from dfid_fmi.identify import LinearModel, numeric_linearization

    rig = _rig(plant, n)
    lin = numeric_linearization(rig, n_taps=taps, amplitude=1.0)
    model = LinearModel(taps=lin.taps, step_size=H, inputs=rig.inputs, outputs=rig.outputs,
                        operating_point=lin.operating_point, info={"band_hz": list(BAND_HZ)})
    return rig, model, _target(n, seconds)


def _law_case(plant, n, seconds, law_name, taps, q):
    from dfid_fmi.iterate.log import IterationLog
    from dfid_fmi.metrics import nee_db, shock_response_spectrum

    rig, model, target = _problem(plant, n, seconds, taps)
    law = _law(law_name)
    r = dict(kind="law")
    t0 = time.perf_counter()
    law.setup(model, target)
    r["setup_s"] = time.perf_counter() - t0
    drive = np.zeros_like(target)
    error = target - rig.play(drive)
    # a law with memory of past tests (adaptive-frf: secant sums, `depth` tests for the Anderson step)
    # is timed once that memory is full: depth + 2 corrections; a memoryless law after 2
    n_corr = getattr(law, "depth", 0) + 2
    for i in range(n_corr):
        t0 = time.perf_counter()
        du = law.correction(drive, error)
        r["corr1_s" if i == 0 else "corr2_s"] = time.perf_counter() - t0
        drive = drive + du
        del du
        t0 = time.perf_counter()
        response = rig.play(drive)
        r["play_s"] = time.perf_counter() - t0
        error = target - response
        r["nee_db"] = float(nee_db(error, target))
    r["corrections"] = n_corr
    r["form"] = law.describe().get("form", "")
    t0 = time.perf_counter()
    log = IterationLog(target, rig.inputs, rig.outputs, weights=np.ones(n), damage_exponent=5.0, step_size=H)
    r["log_setup_s"] = time.perf_counter() - t0
    e2 = np.sum(error * error, axis=0)
    t0 = time.perf_counter()
    log.add(1, drive, response, error, e2, step=1.0, wall_s=0.0)
    r["log_row_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    shock_response_spectrum(response, 1 / H, log.bands[:, 1], 0.05)
    r["srs_s"] = time.perf_counter() - t0
    r["iteration_s"] = r["play_s"] + r["corr2_s"] + r["log_row_s"]
    r["peak_rss_mb"] = _peak_mb()
    q.put(r)


def _loop_case(plant, n, seconds, law_name, taps, tests, q):
    """The whole loop: `run_dfid` with the law for ``tests`` tests (threshold unreachable), as `dfid run`
    iterates; a row's ``wall_s`` is its play + log row + the correction after it (one complete
    iteration), so the steady state is the largest ``wall_s`` after the law's memory filled."""
    from dfid_fmi.iterate import run_dfid
    from dfid_fmi.iterate.stopping import StopRule

    rig, model, target = _problem(plant, n, seconds, taps)
    law = _law(law_name)
    t0 = time.perf_counter()
    res = run_dfid(rig, target, law, model=model, stop=StopRule(threshold_db=-300.0, max_iter=tests), progress=False)
    total = time.perf_counter() - t0
    wall = res.log["wall_s"].to_numpy()
    q.put(dict(kind="loop", tests=tests, loop_s=total, iteration_s=float(np.max(wall[1:-1])),
               iterations_s=[round(float(w), 2) for w in wall], nee_db=float(res.log["nee_dyn_db"].min()),
               peak_rss_mb=_peak_mb(), form=law.describe().get("form", "")))


def _rss_gb(pid):
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 2 ** 20
    except OSError:
        pass
    return 0.0


def _spawn(ctx, target, args, timeout, max_rss_gb):
    """Run ``target(*args, queue)`` in a fresh process; (result dict, note) with the note set when stopped."""
    q = ctx.Queue()
    p = ctx.Process(target=target, args=(*args, q))
    t0 = time.perf_counter()
    p.start()
    peak = 0.0
    while True:
        try:
            row = q.get(timeout=0.5)
            p.join()
            row["case_wall_s"] = time.perf_counter() - t0
            return row, ""
        except queue_mod.Empty:
            pass
        peak = max(peak, _rss_gb(p.pid))
        wall = time.perf_counter() - t0
        why = (f"stopped after {wall:.0f} s (> {timeout:.0f} s)" if wall > timeout else
               f"stopped at {peak:.1f} GB RSS (> {max_rss_gb:g} GB)" if peak > max_rss_gb else
               f"process died (exit {p.exitcode}, {peak:.1f} GB RSS seen)" if not p.is_alive() else "")
        if why:
            if p.is_alive():
                p.kill()
            p.join()
            return {}, why


# --------------------------------------------------------------------------- main

def _fmt(v, digits=2):
    return "–" if v is None else f"{v:.{digits}f}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="8,12", help="N of the linear N x N plants")
    ap.add_argument("--cubic-sizes", default="8", help="N of the cubic-spring variants ('' for none)")
    ap.add_argument("--durations", default="25,1200,3600", help="record lengths [s]")
    ap.add_argument("--laws", default="pt-fxlms,inverse-frf,adaptive-frf")
    ap.add_argument("--taps", type=int, default=8192, help="taps of the exact FIR the laws use")
    ap.add_argument("--id", default="h1", choices=["h1", "ls", "none"], help="identification method timed")
    ap.add_argument("--id-s", type=float, default=300.0, help="identification record [s]")
    ap.add_argument("--id-taps", type=int, default=8192)
    ap.add_argument("--nperseg", type=int, default=16384)
    ap.add_argument("--timeout", type=float, default=180.0, help="stop a case after this many seconds")
    ap.add_argument("--max-rss-gb", type=float, default=18.0, help="stop a case above this resident memory")
    ap.add_argument("--loop-laws", default="adaptive-frf", help="laws also timed in the whole loop (run_dfid)")
    ap.add_argument("--loop-tests", type=int, default=7, help="tests of each loop case")
    ap.add_argument("--quick", action="store_true", help="8x8 linear only, 25 s, short identification")
    args = ap.parse_args(argv)
    if args.quick:
        args.sizes, args.cubic_sizes, args.durations, args.id_s = "8", "", "25", 60.0
    durations = [float(s) for s in args.durations.split(",") if s]
    laws = [s for s in args.laws.split(",") if s]
    cases = [("linear", int(s)) for s in args.sizes.split(",") if s]
    cases += [("cubic", int(s)) for s in args.cubic_sizes.split(",") if s]
    ctx = mp.get_context("spawn")
    rows = []
    t_all = time.perf_counter()
    for plant, n in cases:
        if args.id != "none":
            r, note = _spawn(ctx, _identify_case, (plant, n, args.id, args.id_s, args.id_taps, args.nperseg),
                             args.timeout, args.max_rss_gb)
            rows.append(dict(plant=plant, n=n, record_s=args.id_s, law=f"identify ({args.id}, {args.id_taps} taps)",
                             note=note or f"model NEE {r['quality_db']:.1f} dB", **r))
            print(rows[-1], flush=True)
        for seconds in durations:
            for law in laws:
                r, note = _spawn(ctx, _law_case, (plant, n, seconds, law, args.taps), args.timeout,
                                 args.max_rss_gb)
                rows.append(dict(plant=plant, n=n, record_s=seconds, law=law,
                                 note=note or f"NEE after {r['corrections']} updates {r['nee_db']:.1f} dB", **r))
                print(rows[-1], flush=True)
            for law in [s for s in args.loop_laws.split(",") if s]:
                r, note = _spawn(ctx, _loop_case, (plant, n, seconds, law, args.taps, args.loop_tests),
                                 args.timeout, args.max_rss_gb)
                rows.append(dict(plant=plant, n=n, record_s=seconds, law=f"{law} (run_dfid, {args.loop_tests} tests)",
                                 note=note or f"best NEE {r['nee_db']:.1f} dB; wall per test {r['iterations_s']}", **r))
                print(rows[-1], flush=True)
    print()
    print("| plant | N×N | record s | law | identify s | set-up s | play s | correction s (1st / 2nd) "
          "| log set-up s | log row s | + SRS s | iteration s | peak MB | case wall s | note |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        corr = (f"{r['corr1_s']:.2f} / {r['corr2_s']:.2f}" if "corr1_s" in r else "–")
        print(f"| {r['plant']} | {r['n']}×{r['n']} | {r['record_s']:.0f} | {r['law']} | {_fmt(r.get('identify_s'))} "
              f"| {_fmt(r.get('setup_s'))} | {_fmt(r.get('play_s'))} | {corr} | {_fmt(r.get('log_setup_s'))} "
              f"| {_fmt(r.get('log_row_s'))} | {_fmt(r.get('srs_s'))} | {_fmt(r.get('iteration_s'))} "
              f"| {_fmt(r.get('peak_rss_mb'), 0)} | {_fmt(r.get('case_wall_s'), 0)} | {r['note']} |")
    print(f"\ntotal wall {time.perf_counter() - t_all:.0f} s")


if __name__ == "__main__":
    main()

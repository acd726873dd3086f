"""What an exact local model would buy: Newton steps on the rig's true tangent-linear operator, per zoo cell.

    python benchmarks/bench_newton_bound.py [--plants a,b] [--steps 5] [--krylov 40] [--out results/newton]

A reference, not a law: the update laws see the rig only through the tests they play, and this
script plays the rig many more times. Every cell starts as ``bench_zoo.py`` does (the default
identification, then adaptive-frf's first test from a zero drive). From that drive, each further
"test" is one exact Newton step: the correction ``Δu`` solves ``J Δu = e`` for the error ``e`` of the
current test, ``J`` the rig's tangent-linear operator along the current drive (the response to a
drive change that is small enough to be linear, by a forward finite difference of relative size
``1e-4``), by GMRES (``--krylov`` matrix-vector products, one rig play each) preconditioned by the
regularized band-limited inverse of the identified model (adaptive-frf without learning). Those
plays are counted apart, as "oracle plays", and would be impossible on a physical rig.

What the table says: where exact Newton reaches -40 dB within a few tests, a law with a better local
model of the plant (the Jacobian along the trajectory, time-varying) could too; where even exact
Newton does not, a step from any local linear model overshoots or stalls there (non-smooth plants:
stick-slip, the steps are too large for the tangent), and the secant information the tests give is
what converges. adaptive-frf's count from the same identification is beside it.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd


def _nee_dyn_db(error, target) -> float:
    from dfid_fmi.metrics import nee_db

    return float(nee_db(error - error.mean(axis=0), target - target.mean(axis=0)))


def newton_cell(rig, target, model, steps: int = 5, krylov: int = 40, threshold_db: float = -40.0,
                rel_step: float = 1e-4) -> dict:
    """Exact-tangent Newton steps from adaptive-frf's first test (see the module docstring).

    Returns ``{"nee_dyn_db": [test 0, test 1, ...], "iterations": first test at or below the threshold
    or None, "oracle_plays": int}``."""
    from scipy.sparse.linalg import LinearOperator, gmres

    from dfid_fmi.iterate import AdaptiveInverseFRF, make_law, run_dfid

    first = run_dfid(rig, target, make_law("adaptive-frf", rig=rig, model=model), model=model, max_iter=1,
                     threshold_db=-999.0, threshold_on="nee_dyn", progress=False)
    nees = [float(v) for v in first.log["nee_dyn_db"]]
    u = np.array(first.last_drive, dtype=np.float64)
    shape = u.shape
    inverse = AdaptiveInverseFRF(update="none", depth=0, cg_iter=0, relax_epsilon=False)
    inverse.setup(model, target)
    y = rig.play(u)
    plays = 0
    for _ in range(steps):
        if nees[-1] <= threshold_db:
            break
        e = target - y

        def precondition(w):
            return inverse.correction(u, w.reshape(target.shape))

        def tangent(w, u=u, y=y):
            nonlocal plays
            v = precondition(w)
            scale = rel_step * np.sqrt(np.mean(u ** 2)) / max(np.sqrt(np.mean(v ** 2)), 1e-300)
            plays += 1
            return ((rig.play(u + scale * v) - y) / scale).ravel()

        op = LinearOperator((e.size, e.size), matvec=tangent, dtype=np.float64)
        w, _ = gmres(op, e.ravel(), rtol=1e-4, restart=krylov, maxiter=1)
        u = u + precondition(w).reshape(shape)
        y = rig.play(u)
        nees.append(_nee_dyn_db(target - y, target))
    hit = next((i for i, v in enumerate(nees) if v <= threshold_db), None)
    return {"nee_dyn_db": nees, "iterations": hit, "oracle_plays": plays}


def main(argv=None) -> int:
    from dfid_fmi.iterate import make_law, run_dfid
    from dfid_fmi.report import markdown_table
    from dfid_fmi.runner import identify_model
    from dfid_fmi.spec import IdentificationSpec
    from dfid_fmi.zoo import ZOO, zoo_rig, zoo_targets

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", default=",".join(ZOO))
    ap.add_argument("--duration", type=float, default=20.0, help="target length [s]")
    ap.add_argument("--steps", type=int, default=5, help="Newton steps after the first test")
    ap.add_argument("--krylov", type=int, default=40, help="GMRES matrix-vector products (rig plays) per step")
    ap.add_argument("--max-iter", type=int, default=15, help="tests of adaptive-frf")
    ap.add_argument("--out", default="results/newton")
    args = ap.parse_args(argv)
    rows = []
    t_all = time.perf_counter()
    for name in args.plants.split(","):
        rig = zoo_rig(name)
        for kind, target in zoo_targets(name, duration_s=args.duration).items():
            model = identify_model(IdentificationSpec(), rig, target, progress=False)
            t0 = time.perf_counter()
            newton = newton_cell(rig, target, model, steps=args.steps, krylov=args.krylov)
            law = run_dfid(rig, target, make_law("adaptive-frf", rig=rig, model=model), model=model,
                           max_iter=args.max_iter, threshold_db=-40.0, threshold_on="nee_dyn", progress=False)
            it_n, it_l = newton["iterations"], law.iterations_to_threshold
            row = {"plant": name, "target": kind,
                   "exact_newton": it_n if it_n is not None else f">{len(newton['nee_dyn_db']) - 1}",
                   "adaptive_frf": it_l if it_l is not None else f">{len(law.log) - 1}",
                   "newton_nee_dyn_db": " ".join(f"{v:.1f}" for v in newton["nee_dyn_db"]),
                   "law_nee_dyn_db": " ".join(f"{v:.1f}" for v in law.log["nee_dyn_db"][:len(newton["nee_dyn_db"])]),
                   "oracle_plays": newton["oracle_plays"], "wall_s": round(time.perf_counter() - t0, 1)}
            rows.append(row)
            print(f"[{name} {kind}] exact Newton {row['exact_newton']} ({row['newton_nee_dyn_db']}), "
                  f"adaptive-frf {row['adaptive_frf']}, {row['oracle_plays']} oracle plays",
                  file=sys.stderr, flush=True)
    table = pd.DataFrame(rows)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "newton.csv", index=False)
    print(markdown_table(table.drop(columns=["wall_s"])))
    print(f"\ntotal wall time {time.perf_counter() - t_all:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

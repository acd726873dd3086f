"""Offline iteration on an identified nonlinear model between physical tests.

The paper's conclusion proposes it: iterate the drive on a model, play the result on the rig,
correct the model's target by the residual the rig measured, repeat. After physical test i with
drive uᵢ and measured response yᵢ, the mismatch ``rᵢ = yᵢ − M(uᵢ)`` of the black-box model M on
*this* trajectory is known; the next drive solves, offline on the model,

    M(uᵢ₊₁) = d − rᵢ,

so that on the rig ``y(uᵢ₊₁) ≈ M(uᵢ₊₁) + rᵢ = d`` as far as the mismatch changes little between
neighbouring trajectories. The offline solve is itself a damped DFID on the model (the linear
inverse-FRF or norm-optimal step, with rollback on the model), started from uᵢ, so it cannot run
away; ``damping`` < 1 blends the residual correction. With ``refit=True`` the model is refitted
after every test on the identification data plus every (drive, response) pair seen so far.
"""

from __future__ import annotations

import numpy as np

from ..metrics import nee_db
from .base import UpdateLaw
from .inverse_frf import InverseFRF

__all__ = ["NonlinearModelIteration"]


class NonlinearModelIteration(UpdateLaw):
    """Drive update by offline iteration on a nonlinear black-box model with residual correction.

    Parameters
    ----------
    narx : NarxModel
        The identified model (:func:`dfid_fmi.identify.fit_narx`).
    step : float
        Damping of the residual correction (1 = full).
    inner_max : int
        Offline iterations on the model per physical test.
    inner_tol_db : float
        Stop the offline iteration when the model's NEE (dynamic part) reaches this.
    refit : bool
        Refit the model after every physical test on all data seen (needs ``id_data``).
    id_data : list of (drive, response), optional
        The identification records, kept for refitting.
    fit_options : dict
        Keyword arguments of :func:`fit_narx` for the refits.
    """

    name = "nonlinear-model"

    def __init__(self, narx, step: float = 1.0, inner_max: int = 60, inner_tol_db: float = -80.0,
                 refit: bool = False, id_data=None, fit_options=None):
        super().__init__()
        if narx is None:
            raise ValueError("the nonlinear-model law needs a fitted NarxModel (dfid_fmi.identify.fit_narx)")
        if not (0 < step <= 1.5):
            raise ValueError(f"step (residual damping) must be in (0, 1.5], got {step}")
        self.narx = narx
        self.step = float(step)
        self.inner_max = int(inner_max)
        self.inner_tol_db = float(inner_tol_db)
        self.refit = bool(refit)
        self.id_data = list(id_data or [])
        self.fit_options = dict(fit_options or {})
        self.history: list = []
        self.inner_log: list = []

    def _setup(self, model, target):
        if target.shape[1] != 1 or model.taps.shape[2] != 1:
            raise ValueError("the nonlinear-model law is single-input single-output")
        self.target = target
        self.inner = InverseFRF(1.0)
        self.inner.mask = self.mask
        self.inner.setup(model, target)

    def _model_solve(self, goal, u0):
        """Damped inverse-FRF iteration on the model: M(u) ≈ goal, from u0."""
        u = u0.copy()
        y0 = self.narx.operating_point
        dyn = goal - goal.mean()
        best_u, best = u, np.inf
        beta = 1.0
        for it in range(self.inner_max):
            sim = self.narx.simulate(u)
            if not np.all(np.isfinite(sim)):
                u = best_u.copy()
                beta *= 0.5
                continue
            e = goal - sim
            nee = nee_db(e, dyn) if np.any(dyn) else nee_db(e, goal - y0)
            if nee < best - 1e-9:
                best, best_u = nee, u.copy()
            elif nee > best + 1.0:
                u = best_u.copy()
                beta *= 0.5
                if beta < 1e-3:
                    break
                continue
            if nee <= self.inner_tol_db:
                break
            du = self.inner.correction(u, e)
            if self.mask is not None:
                du = du * self.mask
            u = u + beta * du
        self.inner_log.append({"inner_iterations": it + 1, "model_nee_dyn_db": float(best)})
        return best_u

    def correction(self, drive, error):
        response = self.target - error
        self.history.append((drive.copy(), response.copy()))
        if self.refit:
            from ..identify.narx import fit_narx

            data = self.id_data + self.history
            self.narx = fit_narx([d for d, _ in data], [r for _, r in data], self.narx.step_size,
                                 operating_point=self.narx.operating_point, **self.fit_options)
        residual = response - self.narx.simulate(drive)
        goal = self.target - self.step * residual
        u_new = self._model_solve(goal, drive)
        return u_new - drive

    def reset_memory(self):
        pass

    def describe(self):
        return {**super().describe(), "inner_max": self.inner_max, "inner_tol_db": self.inner_tol_db,
                "refit": self.refit, "narx": {k: v for k, v in self.narx.info.items()}}

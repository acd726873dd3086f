"""PythonRig: the rig interface for plants written in Python/numba (no FMU, no compiler)."""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from ..errors import DfidConfigError, StepError, VariableError
from .base import Rig, as_seconds, select_channels
from .python_plants import PLANTS, PythonPlant

__all__ = ["PythonRig"]


class PythonRig(Rig):
    """A rig whose plant is a numba kernel; same interface and sample convention as FmuRig.

    Parameters
    ----------
    plant : str or PythonPlant
        A bundled plant name (``"suspension"``: the same model as ``fmus/Suspension.fmu``) or a
        :class:`~dfid_fmi.rig.python_plants.PythonPlant`.
    inputs, outputs : sequence of str, optional
        Channel names, as for :class:`~dfid_fmi.FmuRig` (default: all).
    step_size : float, optional
        Time step [s] (default: the plant's, 1 ms for the suspension).
    start_values : mapping, optional
        Parameter values by name (the FMU's parameter names).
    """

    def __init__(self, plant: str | PythonPlant = "suspension", inputs: Sequence[str] | None = None,
                 outputs: Sequence[str] | None = None, step_size: float | None = None,
                 start_values: Mapping[str, object] | None = None, *, start_time: float = 0.0):
        if isinstance(plant, str):
            if plant.lower() not in PLANTS:
                raise DfidConfigError(f"unknown Python plant {plant!r} (parameter plant); available: "
                                      f"{sorted(PLANTS)}")
            plant = PLANTS[plant.lower()]
        self.plant = plant
        where = f"Python plant {plant.name!r}"
        self.inputs = select_channels(inputs, plant.inputs, "input", where, {"output": plant.outputs})
        if self.inputs != tuple(plant.inputs):
            raise VariableError(f"{where} takes all its inputs {list(plant.inputs)} in that order")
        self.outputs = select_channels(outputs, plant.outputs, "output", where, {"input": plant.inputs})
        self._cols = np.array([plant.outputs.index(n) for n in self.outputs])
        self.step_size = as_seconds(step_size if step_size is not None else plant.default_step_size, "step_size",
                                  positive=True)
        self.start_time = as_seconds(start_time, "start_time")
        self.start_values = dict(start_values or {})
        params = {k: d for k, (_, d) in plant.parameters.items()}
        for name, value in self.start_values.items():
            if name not in plant.parameters:
                raise VariableError(f"{where} has no parameter named {name!r}; its parameters are "
                                    f"{list(plant.parameters)}")
            kind = plant.parameters[name][0]
            try:
                if kind == "Boolean" and isinstance(value, str):
                    if value.strip().lower() not in ("true", "false", "1", "0"):
                        raise ValueError("not a boolean")
                    value = value.strip().lower() in ("true", "1")
                value = float(value)
                if kind == "Integer" and value != int(value):
                    raise ValueError("not an integer")
            except (TypeError, ValueError) as exc:
                raise VariableError(f"start value {value!r} for {name!r} ({kind}) is invalid: {exc}") from None
            params[name] = value
        self._params = np.array([float(params[k]) for k in plant.parameters], dtype=np.float64)

    @property
    def input_range(self) -> dict[str, tuple[float, float]]:
        """``{input: (min, max)}`` the plant declares (see :attr:`PythonPlant.input_range`)."""
        return {n: (float(lo), float(hi)) for n, (lo, hi) in self.plant.input_range.items() if n in self.inputs}

    def _play(self, drive: np.ndarray) -> np.ndarray:
        full = np.zeros((drive.shape[0], len(self.plant.outputs)), dtype=np.float64)
        status, k = self.plant.kernel(drive, self._params, full, self.step_size)
        status, k = int(status), int(k)
        if status != 0:
            t = self.start_time + k * self.step_size
            reason = self.plant.failures.get(status, f"status {status}")
            raise StepError(f"Python plant {self.plant.name!r} failed at drive row {k} (t = {t:g} s): "
                            f"{reason}. The {k + 1} response row(s) up to it are in .partial_response",
                            step=k, time=t, status="error",
                            partial_response=full[: k + 1, self._cols].copy())
        if np.array_equal(self._cols, np.arange(full.shape[1])):
            return full
        return np.ascontiguousarray(full[:, self._cols])

"""Shared pieces of the zoo: the :class:`ZooPlant` record, and the builders of a plant's kernel and record.

A plant module writes its physics as numba functions ``_deriv`` and ``_output`` (see
:func:`make_player`), then ``_kernel = plant_kernel(_deriv, _output, ...)`` and
``NAME = zoo_plant(name, _kernel, __doc__, ...)``.

numba caching: numba cannot cache a function that receives or closes over a jitted function (the
jitted function pickles into the cache key with a new id in every process), and it checks only the
source file of the function it caches. So :func:`plant_kernel` builds, for every plant, its own
``njit(cache=True)`` player, here, whose jitted functions are *globals* of a namespace of its own,
and which closes over one string: a digest of the source files of the jitted functions it calls by
their global names, and of those they call (the plant module, ``damper.py`` for the quarter
car, ``_roadcorner.py`` and ``_hydraulic.py`` for the road simulators and the flow actuator:
plant modules import the jitted functions they call by name, so that the digest finds them). The
digest is part of numba's cache key, so an edit to any of those files recompiles the player, and
an edit to this module too (numba checks this file: the player's code lives here).
The cache files are ``zoo/__pycache__/_base.play_<module>-<line>.py3*.nbi`` / ``.nbc``.
A cached player compiles its callees only when it is itself compiled; a *cached* callee that calls
a jitted function of another module would be loaded stale then, so such callees are not cached
(``quartercar._suspension``, ``_deriv``, ``_output``; the functions of ``_roadcorner.py``, and of the
road simulators and the flow actuator).
"""

from __future__ import annotations

import builtins
import hashlib
import inspect
import types
from dataclasses import dataclass, field

import numba
import numpy as np
from numba.core.dispatcher import Dispatcher

from ..rig.python_plants import PythonPlant

__all__ = ["ZooPlant", "make_player", "plant_kernel", "zoo_plant", "with_derived", "sub_steps", "FAILURES",
           "STEP_SIZE", "DEFAULT_KINDS"]

#: kernel status codes shared by every zoo plant
FAILURES = {1: "the state became non-finite (the drive is too large for the plant)",
            2: "invalid parameters or step size (masses/time constants must be > 0, nSubSteps >= 1)"}
#: default communication step of a zoo plant [s] (a plant may declare its own: ``zoo_plant(step_size=...)``)
STEP_SIZE = 0.001
#: target kind -> spectrum name of a plant that declares no kinds (see :attr:`ZooPlant.kinds`)
DEFAULT_KINDS = {"paper-like": "paper-like", "broadband": "broadband"}


@dataclass(frozen=True)
class ZooPlant:
    """A held-out benchmark plant: the :class:`PythonPlant` plus what a benchmark needs.

    Attributes
    ----------
    plant : PythonPlant
        Kernel and variable metadata (``plant.units`` holds every input, output and parameter).
    outputs : tuple of str
        The controlled outputs (the channels a target is given on), as many as inputs.
    description : str
        One line: physical meaning, input → output with units.
    nonlinearity : str
        What is nonlinear (``"none"`` for a linear plant).
    rest : dict
        Output name -> value at rest at the operating point (zero drive) [output units].
    travel : tuple of float
        Usable travel (half stroke) of each controlled output [output units].
    drive_rms : tuple of float
        Drive RMS of the pilot run used to linearise the plant at a realistic level [input units].
    response_rms : dict
        Target kind (a key of :attr:`kinds`) -> RMS of each controlled output about its rest
        value [output units].
    low_hz : float
        Lower band edge of the targets' dynamic content [Hz].
    doc : str
        The plant's documentation (physical meaning, units of every channel and parameter).
    kinds : dict
        Target kind -> name of its response spectrum (a key of
        :data:`dfid_fmi.zoo.targets.SPECTRA`), in the order the targets are made (each kind's
        seeded stream follows from its position). Default :data:`DEFAULT_KINDS`: the
        ``paper-like`` and ``broadband`` targets of every plant that declares no kinds of its own.
    pilot_hz : tuple of float
        Band ``(lo, hi)`` [Hz] of the pilot noise the targets' maker linearises the plant with (it
        should cover the targets' band).
    linear_range : dict
        Diagnostic output -> open range ``(lo, hi)`` inside which the plant's main nonlinearity is
        inactive (a tyre force in ``(0, inf)``: the wheel on its pad; a valve command in
        ``(-1, 1)``: the spool not saturated); see :meth:`activity`. Empty: not declared.
    """

    plant: PythonPlant
    outputs: tuple
    description: str
    nonlinearity: str
    rest: dict
    travel: tuple
    drive_rms: tuple
    response_rms: dict
    low_hz: float = 0.2
    doc: str = ""
    kinds: dict = field(default_factory=lambda: dict(DEFAULT_KINDS))
    pilot_hz: tuple = (0.1, 25.0)
    linear_range: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        """Registry name of the plant."""
        return self.plant.name

    @property
    def inputs(self) -> tuple:
        """Drive channel names."""
        return tuple(self.plant.inputs)

    @property
    def linear(self) -> bool:
        """True for a linear plant."""
        return self.nonlinearity == "none"

    @property
    def step_size(self) -> float:
        """The plant's communication step [s] (the step its targets are made at)."""
        return self.plant.default_step_size

    def activity(self, response) -> np.ndarray:
        """The samples where the plant's main nonlinearity is active.

        Parameters
        ----------
        response : ndarray (K, len(plant.outputs))
            A record of every output, ``zoo_rig(name, outputs="all").play(drive)``.

        Returns
        -------
        ndarray of bool (K,)
            True where any output of :attr:`linear_range` is not strictly inside its range
            (``mean()`` of it: the share of the samples).
        """
        y = np.asarray(response, dtype=np.float64)
        if y.ndim != 2 or y.shape[1] != len(self.plant.outputs):
            raise ValueError(f"activity needs a record of every output of {self.name!r} "
                             f"({len(self.plant.outputs)} columns), got shape {y.shape}")
        active = np.zeros(y.shape[0], dtype=bool)
        for name, (lo, hi) in self.linear_range.items():
            col = y[:, self.plant.outputs.index(name)]
            active |= ~((col > lo) & (col < hi))
        return active


def make_player(deriv, output):
    """Build a numba player of an ODE plant with held (zero-order-hold) inputs.

    Parameters
    ----------
    deriv : numba function ``deriv(x, u, p, dx)``
        Writes the state derivative ``dx`` for state ``x``, held input row ``u`` and derived
        parameter array ``p``.
    output : numba function ``output(x, u, p, y)``
        Writes the output row ``y`` from the state and the input row the plant sees now
        (feedthrough).

    Returns
    -------
    play : numba function ``play(drive, out, x0, p, h, n_sub, n_delay) -> (status, k)``
        From ``x0``, for every drive row ``k``, with ``u_k = drive[k - n_delay]`` (zeros before
        row ``n_delay``: a pure transport delay of ``n_delay`` steps): writes
        ``output(x_k, u_k)`` into ``out[k]`` (the sample convention of
        :mod:`dfid_fmi.rig.base`), then makes ``n_sub`` classical RK4 sub-steps of ``h / n_sub``
        [s] with ``u_k`` held. Status 1 and the row when the state becomes non-finite, else 0
        and K. Inlined into its caller (the cached player of :func:`plant_kernel`).
    """

    @numba.njit(inline="always")
    def play(drive, out, x0, p, h, n_sub, n_delay):
        n_rows, n_in = drive.shape
        nx = x0.shape[0]
        x = x0.copy()
        xt = np.empty(nx)
        k1, k2, k3, k4 = np.empty(nx), np.empty(nx), np.empty(nx), np.empty(nx)
        u = np.zeros(n_in)
        dt = h / n_sub
        for k in range(n_rows):
            for j in range(n_in):
                u[j] = drive[k - n_delay, j] if k >= n_delay else 0.0
            output(x, u, p, out[k])
            if k == n_rows - 1:
                break
            for _ in range(n_sub):
                deriv(x, u, p, k1)
                for i in range(nx):
                    xt[i] = x[i] + 0.5 * dt * k1[i]
                deriv(xt, u, p, k2)
                for i in range(nx):
                    xt[i] = x[i] + 0.5 * dt * k2[i]
                deriv(xt, u, p, k3)
                for i in range(nx):
                    xt[i] = x[i] + dt * k3[i]
                deriv(xt, u, p, k4)
                for i in range(nx):
                    x[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            for i in range(nx):
                if not np.isfinite(x[i]):
                    return 1, k
        return 0, n_rows

    return play


def sub_steps(params, h) -> int:
    """``nSubSteps`` (the last parameter) as an int, or 0 when it or the step ``h`` is invalid."""
    n_sub = int(params[-1])
    if n_sub < 1 or not (h > 0.0) or n_sub != params[-1]:
        return 0
    return n_sub


def with_derived(params, *values) -> np.ndarray:
    """The plant's parameters without ``nSubSteps`` (the last), followed by derived ``values``."""
    return np.concatenate((params[:-1], values))


def _sources_digest(funcs) -> str:
    """SHA-256 of the source files of the jitted ``funcs`` and of every jitted function they call."""
    files, todo, seen = {}, list(funcs), set()
    while todo:
        func = todo.pop()
        if id(func) in seen:
            continue
        seen.add(id(func))
        py = func.py_func
        files[py.__module__] = inspect.getsourcefile(py)
        todo.extend(g for g in map(py.__globals__.get, py.__code__.co_names) if isinstance(g, Dispatcher))
    digest = hashlib.sha256()
    for module in sorted(files):
        with open(files[module], "rb") as f:
            digest.update(module.encode() + b"\0" + f.read())
    return digest.hexdigest()


def _player_template(sources):
    def play(drive, out, x0, p, h, n_sub, n_delay):
        sources  # noqa: B018 - the closure cell that puts the sources' digest in numba's cache key
        return player(drive, out, x0, p, h, n_sub, n_delay)  # noqa: F821 - a global of the namespace below

    return play


def _cached_player(deriv, output):
    """The plant's ``njit(cache=True)`` player of :func:`make_player` (see the module docstring)."""
    module = deriv.py_func.__module__
    template = _player_template(_sources_digest((deriv, output)))
    namespace = {"__name__": module, "__builtins__": builtins, "player": make_player(deriv, output)}
    play = types.FunctionType(template.__code__, namespace, "play", None, template.__closure__)
    play.__qualname__ = "play_" + module.rsplit(".", 1)[-1]
    return numba.njit(cache=True)(play)


def plant_kernel(deriv, output, start, check, prepare=None, *, delay=None):
    """Build the :class:`PythonPlant` kernel ``kernel(drive, params, out, h) -> (status, k)`` of an ODE plant.

    Parameters
    ----------
    deriv, output : numba functions
        ``deriv(x, u, p, dx)`` and ``output(x, u, p, y)``, as for :func:`make_player`.
    start : int or callable ``start(params) -> x0``
        Initial state: the number of states (the plant starts from ``x = 0``), or a function of
        the parameters.
    check : callable ``check(params) -> bool``
        True when ``params`` (the plant's parameters in table order, ``nSubSteps`` last) are
        valid; else (or when ``nSubSteps`` or the step is invalid) the kernel returns status 2.
    prepare : callable ``prepare(params) -> p``, optional
        The parameter array ``p`` of ``deriv`` and ``output``, from valid parameters (default:
        ``params`` without ``nSubSteps``; see :func:`with_derived`).
    delay : callable ``delay(params, h) -> int``, optional
        Transport delay in steps, negative when invalid (default: none).

    Returns
    -------
    kernel : function
        Named ``_kernel`` of the module of ``deriv``: bind it to ``_kernel`` there, so that a rig
        playing the plant can be pickled.
    """
    play = _cached_player(deriv, output)

    def kernel(drive, params, out, h):
        n_sub = sub_steps(params, h)
        n_delay = 0 if delay is None else delay(params, h)
        if n_sub == 0 or n_delay < 0 or not check(params):
            return 2, 0
        p = np.ascontiguousarray(params[:-1]) if prepare is None else prepare(params)
        x0 = start(params) if callable(start) else np.zeros(start)
        return play(drive, out, x0, p, h, n_sub, n_delay)

    kernel.__module__ = deriv.py_func.__module__
    kernel.__name__ = kernel.__qualname__ = "_kernel"
    kernel.__doc__ = f"Kernel of the plant of :mod:`{kernel.__module__}` (see its docstring)."
    return kernel


def zoo_plant(name, kernel, doc, *, inputs, outputs, parameters, n_sub, controlled, description, nonlinearity,
              travel, drive_rms, response_rms, rest=None, low_hz=0.2, invalid=None, input_range=None,
              step_size=STEP_SIZE, kinds=None, pilot_hz=(0.1, 25.0), linear_range=None) -> ZooPlant:
    """Build a :class:`ZooPlant` and its :class:`PythonPlant` (1 ms step unless told, the zoo's failure codes).

    Parameters
    ----------
    name : str
        Registry name.
    kernel : function
        From :func:`plant_kernel`.
    doc : str
        The plant module's docstring.
    inputs, outputs : dict
        Channel name -> unit, in the kernel's order.
    parameters : dict
        Name -> ``(default, unit)`` of the real parameters, in the kernel's order; the integer
        ``nSubSteps [1]`` (RK4 sub-steps per step, default ``n_sub``) follows them.
    n_sub : int
    controlled : tuple of str
        The controlled outputs (:attr:`ZooPlant.outputs`).
    rest : dict, optional
        Output -> value at rest, for the outputs that do not rest at 0.
    invalid : str, optional
        Explanation of status 2 (default: :data:`FAILURES`).
    input_range : dict, optional
        Input -> ``(min, max)`` the actuators can play (their authority, as an FMU declares ``min``/``max``):
        the drive limits of every run on the plant unless overridden.
    step_size : float
        The plant's communication step [s] (:data:`STEP_SIZE`, 1 ms, unless its content needs a
        smaller one): the default step of its rigs, and the step its targets are made at.
    kinds : dict, optional
        Target kind -> spectrum name (default :data:`DEFAULT_KINDS`); ``response_rms`` must give
        a level for every kind.
    pilot_hz, linear_range
        As in :class:`ZooPlant` (``linear_range``: default none).
    description, nonlinearity, travel, drive_rms, response_rms, low_hz
        As in :class:`ZooPlant`.
    """
    kinds = dict(DEFAULT_KINDS if kinds is None else kinds)
    if set(response_rms) != set(kinds):
        raise ValueError(f"{name}: response_rms gives levels for {sorted(response_rms)}, the kinds are {sorted(kinds)}")
    unknown = set(linear_range or {}) - set(outputs)
    if unknown:
        raise ValueError(f"{name}: linear_range names {sorted(unknown)}, which are not outputs")
    table = {**{k: ("Real", v, unit) for k, (v, unit) in parameters.items()}, "nSubSteps": ("Integer", n_sub, "1")}
    plant = PythonPlant(name=name, inputs=tuple(inputs), outputs=tuple(outputs),
                        parameters={k: (kind, v) for k, (kind, v, _) in table.items()},
                        default_step_size=float(step_size), kernel=kernel,
                        units={**inputs, **outputs, **{k: unit for k, (_, _, unit) in table.items()}},
                        failures=FAILURES if invalid is None else {**FAILURES, 2: invalid},
                        input_range=dict(input_range or {}))
    return ZooPlant(plant=plant, outputs=tuple(controlled), description=description, nonlinearity=nonlinearity,
                    rest={**dict.fromkeys(outputs, 0.0), **(rest or {})}, travel=tuple(travel),
                    drive_rms=tuple(drive_rms), response_rms=response_rms, low_hz=low_hz, doc=doc, kinds=kinds,
                    pilot_hz=tuple(pilot_hz), linear_range=dict(linear_range or {}))

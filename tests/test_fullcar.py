"""The full-car (four-poster, 4x4) FMU: build, rest, symmetry, an independent integration, static gain, CLI."""

import json

import numpy as np
import pandas as pd
import pytest
from fmpy.validation import validate_fmu
from scipy import signal
from scipy.integrate import solve_ivp

import dfid_fmi
from dfid_fmi import FmuRig, bundled
from dfid_fmi.identify import numeric_linearization

H = 0.001
INPUTS = ("F_fl", "F_fr", "F_rl", "F_rr")
Y = ("y_fl", "y_fr", "y_rl", "y_rr")
OUTPUTS = Y + ("a_body", "pitch", "roll")


@pytest.fixture(scope="module")
def fullcar_path():
    return dfid_fmi.bundled_fmu("fullcar")


@pytest.fixture(scope="module")
def rig(fullcar_path):
    with FmuRig(fullcar_path) as r:
        yield r


@pytest.fixture(scope="module")
def start(fullcar_path):
    """The parameters' start values as the model description documents them."""
    info = dfid_fmi.fmu_info(fullcar_path)
    return {v["name"]: float(v["start"]) for v in info.variables
            if v["causality"] == "parameter" and v["type"] == "Real"}


# ---------------------------------------------------------------------- the documented equations
class Reference:
    """The equations of models/fullcar/sources/model.c, rewritten from its comment block.

    x = [z, zd, th, thd, ph, phd, zw_fl, zwd_fl, zw_fr, zwd_fr, zw_rl, zwd_rl, zw_rr, zwd_rr].
    """

    def __init__(self, p, linear=False):
        self.p = p
        self.X = np.array([p["a"], p["a"], -p["b"], -p["b"]])                  # pitch levers
        self.L = 0.5 * p["track"] * np.array([1.0, -1.0, 1.0, -1.0])           # roll levers (left +)
        self.c = np.array([[p["c1_front"], p["c2_front"], p["c3_front"]]] * 2
                          + [[p["c1_rear"], p["c2_rear"], p["c3_rear"]]] * 2)
        self.d = np.array([p["d_front"]] * 2 + [p["d_rear"]] * 2)
        y0 = p["y_start"]
        self.Fs0 = self.c[:, 0] * y0 + self.c[:, 1] * y0 ** 2 + self.c[:, 2] * y0 ** 3
        self.k0 = self.c[:, 0] + 2 * self.c[:, 1] * y0 + 3 * self.c[:, 2] * y0 ** 2
        self.linear = linear

    def spring(self, y):
        if self.linear:
            return self.Fs0 + self.k0 * (y - self.p["y_start"])
        return self.c[:, 0] * y + self.c[:, 1] * y ** 2 + self.c[:, 2] * y ** 3

    def y(self, x):
        return self.p["y_start"] + x[0] + self.X * x[2] + self.L * x[4] - x[6::2]

    def rhs(self, t, x, F):
        p = self.p
        v = x[1] + self.X * x[3] + self.L * x[5] - x[7::2]
        S = -(self.spring(self.y(x)) - self.Fs0) - self.d * v
        Q = S + F
        dx = np.empty(14)
        dx[0], dx[2], dx[4] = x[1], x[3], x[5]
        dx[1] = Q.sum() / p["m_body"]
        dx[3] = self.X @ Q / p["I_pitch"]
        dx[5] = self.L @ Q / p["I_roll"]
        dx[6::2] = x[7::2]
        dx[7::2] = (-S - p["k_tyre"] * x[6::2] - p["c_tyre"] * x[7::2]) / p["m_wheel"]
        return dx

    def play(self, drive):
        """Drive rows held over each step (as the rig does); outputs read at t_k after row k is set."""
        x, out = np.zeros(14), []
        for F in drive:
            out.append(np.r_[self.y(x), self.rhs(0.0, x, F)[1], x[2], x[4]])
            x = solve_ivp(self.rhs, (0.0, H), x, args=(F,), method="DOP853", rtol=1e-12, atol=1e-15).y[:, -1]
        return np.array(out)

    def jacobian(self):
        J, e = np.zeros((14, 14)), 1e-7
        for j in range(14):
            dx = np.zeros(14)
            dx[j] = e
            J[:, j] = (self.rhs(0, dx, np.zeros(4)) - self.rhs(0, -dx, np.zeros(4))) / (2 * e)
        return J


def smooth_noise(n, rms, seed, cutoff_hz=30.0):
    b, a = signal.butter(2, cutoff_hz, fs=1 / H)
    d = signal.lfilter(b, a, np.random.default_rng(seed).normal(size=(n, 4)), axis=0)
    return rms * d / d.std(axis=0)


def modes(eigenvalues):
    """(frequency Hz, damping ratio) of the oscillatory eigenvalues, by frequency."""
    lam = eigenvalues[eigenvalues.imag > 0]
    lam = lam[np.argsort(np.abs(lam))]
    return np.abs(lam) / (2 * np.pi), -lam.real / np.abs(lam)


# ---------------------------------------------------------------------- tests
@pytest.mark.slow
def test_builds_validates_and_loads(tmp_path, capsys):
    from dfid_fmi.cli import main
    from dfid_fmi.errors import DfidConfigError
    from dfid_fmi.spec import resolve_fmu

    assert main(["fmu", "build", "fullcar", "--out", str(tmp_path)]) == 0   # as `dfid fmu build fullcar`
    path = tmp_path / "FullCar.fmu"
    assert f"built {path}" in capsys.readouterr().out
    assert validate_fmu(str(path)) == []
    assert sorted(bundled.BUNDLED_MODELS["fullcar"]) == [2]
    with pytest.raises(DfidConfigError, match="'fullcar' has no FMI 3 variant"):
        bundled.build_fmu("fullcar", 3, out_dir=tmp_path)
    assert resolve_fmu("fullcar") == dfid_fmi.bundled_fmu("fullcar")        # `--fmu fullcar`
    info = dfid_fmi.fmu_info(path)
    assert info.fmi_version == "2.0" and info.kinds == ["co-simulation"]
    assert info.default_experiment["stepSize"] == pytest.approx(H)
    names = {v["name"]: v for v in info.variables}
    units = {"F_fl": "N", "y_fl": "m", "a_body": "m/s2", "pitch": "rad", "roll": "rad", "I_roll": "kg.m2",
             "track": "m", "c3_rear": "N/m3", "d_front": "N.s/m"}
    assert {n: names[n]["unit"] for n in units} == units
    assert all(names[n]["description"] for n in names)
    with FmuRig(path) as r:
        assert r.inputs == INPUTS and r.outputs == OUTPUTS and r.step_size == H


def test_zero_drive_stays_at_rest_and_every_actuator_moves_every_sensor(rig):
    rest = rig.play(np.zeros((5000, 4)))
    np.testing.assert_allclose(rest[:, :4], -0.05, rtol=0, atol=1e-12)     # y_start, the half car's
    np.testing.assert_allclose(rest[:, 4:], 0.0, rtol=0, atol=1e-12)
    assert np.ptp(rest, axis=0).max() <= 1e-12
    t = np.arange(3000) * H
    for j in range(4):
        d = np.zeros((3000, 4))
        d[:, j] = 1000.0 * np.sin(2 * np.pi * 1.5 * t)
        y = rig.play(d)
        swing = np.ptp(y, axis=0)
        assert (swing[:4] > 1e-4).all() and swing[4] > 0.1 and (swing[5:] > 1e-4).all()   # coupled through the body
        assert np.argmax(swing[:4]) == j                                                   # own corner moves most


def test_left_right_symmetry(rig):
    front, rear = smooth_noise(4000, 800.0, seed=1)[:, :2].T
    d = np.column_stack([front, front, rear, rear])
    y = rig.play(d)
    np.testing.assert_allclose(y[:, 0], y[:, 1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(y[:, 2], y[:, 3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(y[:, 6], 0.0, rtol=0, atol=1e-15)
    assert np.ptp(y[:, 0]) > 1e-3 and np.ptp(y[:, 5]) > 1e-3              # it did pitch and heave
    # a drive and its mirror image (left <-> right) give mirrored responses, roll reversed
    d = smooth_noise(3000, 800.0, seed=2)
    y, ym = rig.play(d), rig.play(d[:, [1, 0, 3, 2]])
    np.testing.assert_allclose(ym[:, :4], y[:, [1, 0, 3, 2]], rtol=0, atol=1e-14)
    np.testing.assert_allclose(ym[:, 4:6], y[:, 4:6], rtol=0, atol=1e-10)
    np.testing.assert_allclose(ym[:, 6], -y[:, 6], rtol=0, atol=1e-14)


@pytest.mark.slow
@pytest.mark.parametrize("changed", [{}, {"a": 1.25, "b": 1.4, "track": 1.6, "I_roll": 600.0, "m_wheel": 45.0,
                                          "c3_rear": 9e6, "d_rear": 3300.0, "c_tyre": 150.0}],
                         ids=["start-values", "other-parameters"])
def test_matches_an_independent_integration_of_the_documented_equations(fullcar_path, start, changed):
    p = {**start, **changed}
    drive = smooth_noise(1000, 1500.0, seed=3)        # ~1 cm suspension travel: the cubic spring is exercised
    ref = Reference(p).play(drive)
    scale = np.ptp(ref, axis=0)
    assert scale[:4].min() > 5e-3
    for n_sub, tol in ((2, 1e-8), (32, 1e-12)):       # RK4: the gap shrinks as nSubSteps^-4 (2.2e-9 -> 3e-14)
        with FmuRig(fullcar_path, start_values={**changed, "nSubSteps": n_sub}) as r:
            y = r.play(drive)
        assert (np.abs(y - ref).max(axis=0) <= tol * scale).all(), (n_sub, np.abs(y - ref).max(axis=0) / scale)


def test_static_gain_against_stiffness_algebra(fullcar_path, rig, start):
    """A small constant force: the static deflection of the corner springs in series with the tyres.

    Linear algebra: each corner is its tangent spring k0_c in series with the tyre, ks_c = k0_c kt / (k0_c + kt);
    the body displacement q = (z, th, ph) solves sum_c ks_c L_c' L_c q = sum_c L_c' F_c with L_c = (1, x_c, l_c);
    the suspension takes the share kt / (k0_c + kt) of the corner's displacement L_c q. The spring's higher terms
    around y_start, (c2 + 3 c3 y0) dy^2 + c3 dy^3, are 2e-4 and 1e-7 of k0 dy at the dy <= 2e-5 m of 1 N: a
    one-sided check to 1e-3 of the largest deflection, the central difference (which cancels the quadratic
    term) to 1e-6, and the FMU with linear=true (the tangent springs) to 1e-8.
    """
    ref = Reference(start)
    kt = start["k_tyre"]
    ks = ref.k0 * kt / (ref.k0 + kt)
    Lc = np.column_stack([np.ones(4), ref.X, ref.L])
    K = Lc.T @ (ks[:, None] * Lc)
    assert ref.k0 == pytest.approx([47500.0, 47500.0, 41250.0, 41250.0])     # the documented tangents
    t = np.arange(10000) * H
    ramp = np.clip(t / 1.0, 0, 1) ** 2 * (3 - 2 * np.clip(t / 1.0, 0, 1))    # smooth 1 s ramp, then 9 s hold
    with FmuRig(fullcar_path, start_values={"linear": True}) as lin:
        for F in ([1.0, 0, 0, 0], [0, 0, 0, 1.0], [1.0, 1.0, 1.0, 1.0], [1.0, -0.5, 0.3, 0.8]):
            F = np.asarray(F)
            q = np.linalg.solve(K, Lc.T @ F)
            r = (Lc @ q) * kt / (ref.k0 + kt)
            want = np.r_[r, 0.0, q[1], q[2]]                                   # y - y_start, a_body, pitch, roll
            up, down = (rig.play(s * ramp[:, None] * F)[-1] for s in (1.0, -1.0))
            up[:4] += 0.05
            down[:4] += 0.05
            big = np.abs(want).max()
            np.testing.assert_allclose(up, want, rtol=0, atol=1e-3 * big)
            np.testing.assert_allclose((up - down) / 2, want, rtol=0, atol=1e-6 * big)
            exact = lin.play(ramp[:, None] * F)[-1]
            exact[:4] += 0.05
            np.testing.assert_allclose(exact, want, rtol=0, atol=1e-8 * big)


@pytest.mark.slow
def test_modes_from_the_fmu_pulse_response(fullcar_path, start):
    """Eigen-realization (ERA) of the FMU's numeric pulse response = eigenvalues of the documented equations."""
    with FmuRig(fullcar_path, outputs=list(Y)) as r:
        taps = numeric_linearization(r, n_taps=2000, amplitude=1.0).taps    # (n, 4, 4); taps[0] = 0
    n_blocks = 40
    H0 = np.block([[taps[1 + i + j] for j in range(n_blocks)] for i in range(n_blocks)])
    H1 = np.block([[taps[2 + i + j] for j in range(n_blocks)] for i in range(n_blocks)])
    U, s, Vt = np.linalg.svd(H0)
    assert s[13] > 1e4 * s[14]                                                # 14 states, 7 modes
    S = np.diag(s[:14] ** -0.5)
    A = S @ U[:, :14].T @ H1 @ Vt[:14].T @ S
    f, zeta = modes(np.log(np.linalg.eigvals(A).astype(complex)) / H)
    f_ref, zeta_ref = modes(np.linalg.eigvals(Reference(start).jacobian()))
    np.testing.assert_allclose(f, f_ref, rtol=1e-6)
    np.testing.assert_allclose(zeta, zeta_ref, rtol=1e-5)
    assert ((1.0 < f[:3]) & (f[:3] < 2.2)).all() and ((0.2 < zeta[:3]) & (zeta[:3] < 0.4)).all()   # body
    assert ((9.0 < f[3:]) & (f[3:] < 12.0)).all() and ((0.3 < zeta[3:]) & (zeta[3:] < 0.55)).all()  # wheel hop


@pytest.mark.slow
def test_cli_run_smoke(fullcar_path, tmp_path, capsys):
    from dfid_fmi.cli import main
    from dfid_fmi.io import write_timeseries_csv

    t = np.arange(6000) * H
    fade = np.clip(t / 0.5, 0, 1) * np.clip((t[-1] - t) / 0.5, 0, 1)
    drive = np.column_stack([600.0 * np.sin(2 * np.pi * f * t + ph) for f, ph in
                             ((0.8, 0.0), (1.3, 1.0), (1.9, 2.0), (2.6, 3.0))]) * fade[:, None]
    with FmuRig(fullcar_path, outputs=list(Y)) as r:                       # a known smooth drive
        target = r.play(drive)
    csv = write_timeseries_csv(tmp_path / "target.csv", t, target, list(Y))
    assert list(pd.read_csv(csv).columns) == ["time", *Y]
    out = tmp_path / "run"
    assert main(["run", "--fmu", "fullcar", "--target", str(csv), "--max-iter", "3", "--out", str(out)]) == 0
    log = pd.read_csv(out / "log.csv")
    assert {f"nee_db[{y}]" for y in Y} | {f"drive_rms[{u}]" for u in INPUTS} <= set(log.columns)
    assert list(pd.read_csv(out / "drive.csv").columns) == ["time", *INPUTS]
    assert list(pd.read_csv(out / "response.csv").columns) == ["time", *Y]
    assert 1 <= log["iteration"].max() <= 3
    assert log["nee_db"].min() < log["nee_db"].iloc[0] - 10                  # the iteration got closer
    assert json.loads((out / "summary.json").read_text())["best_iteration"] == int(log.loc[log["nee_db"].idxmin(),
                                                                                          "iteration"])


def test_fmu_state_round_trip_and_settable_parameters(fullcar_path, tmp_path):
    """Through fmpy: saved and serialized states replay bit for bit; only inputs and tunables change after init."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fullcar_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fullcar_path), str(tmp_path / "x")),
                    modelIdentifier="FullCar", instanceName="fc")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        out = [vr[n] for n in OUTPUTS]
        forces = smooth_noise(400, 1000.0, seed=4)

        def run(k0, k1):
            rows = []
            for k in range(k0, k1):
                fmu.setReal([vr[n] for n in INPUTS], list(forces[k]))
                fmu.doStep(k * H, H)
                rows.append(fmu.getReal(out))
            return np.array(rows)

        run(0, 100)
        state = fmu.getFMUState()
        blob = fmu.serializeFMUState(state)
        first = run(100, 200)
        fmu.setFMUState(state)
        np.testing.assert_array_equal(run(100, 200), first)
        restored = fmu.deserializeFMUState(blob)
        fmu.setFMUState(restored)
        np.testing.assert_array_equal(run(100, 200), first)
        fmu.freeFMUState(restored)
        fmu.freeFMUState(state)
        fmu.setReal([vr["d_front"], vr["d_rear"], vr["c_tyre"]], [3500.0, 3000.0, 120.0])   # tunable
        for name in ("m_body", "track", "c1_front", "y_start", "y_fl", "roll"):
            with pytest.raises(FMICallException):
                fmu.setReal([vr[name]], [1.0])
        with pytest.raises(FMICallException):
            fmu.setInteger([vr["nSubSteps"]], [4])
    finally:
        fmu.terminate()
        fmu.freeInstance()

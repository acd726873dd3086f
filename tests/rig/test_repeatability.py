"""Repeatability is checked when an FmuRig is opened, not assumed (dfid_fmi.rig.repeat).

The conformance FMUs of models/repeat each break one promise: BadReset's fmi2Reset keeps its
integrator's state (and it cannot save its state), BadState's fmi2SetFMUstate does not restore its
backlash's output (though it declares it can), Unrepeatable drifts with every initialization in the
process. Each test first shows the defect with the check switched off, so it fails if the FMU
stops being broken or the rig stops catching it.
"""

import numpy as np
import pytest

import dfid_fmi
from dfid_fmi import BuildError, FmuRig, NotRepeatableError
from dfid_fmi.rig import fmu as fmu_module
from dfid_fmi.rig.adapters import FmiAdapter
from dfid_fmi.rig.repeat import PROBE_SAMPLES, first_difference, probe_drive



def conformance_fmu(name, major):
    try:
        return dfid_fmi.bundled_fmu(name, major)
    except BuildError as exc:
        pytest.skip(f"bundled FMU {name!r} (FMI {major}.0) cannot be built here: {exc}")


@pytest.fixture(scope="module")
def badreset_path():
    return conformance_fmu("badreset", 2)


@pytest.fixture(scope="module")
def badstate_path():
    return conformance_fmu("badstate", 2)


@pytest.fixture(scope="module")
def unrepeatable_path():
    return conformance_fmu("unrepeatable", 2)


def _drive(rig, n=400):
    k = np.arange(n)
    cols = [0.3 * np.sin(2 * np.pi * k / (50 + 7 * j)) + 0.2 for j in range(len(rig.inputs))]
    return np.column_stack(cols) if cols else np.zeros((n, 0))


def _stderr_lines(capsys):
    return [line for line in capsys.readouterr().err.splitlines() if line.strip()]


# ---------------------------------------------------------------------- the probe itself

def test_probe_drive_is_deterministic_inside_declared_ranges_and_moves_every_input():
    centers, ranges, scales = [0.0, 5.0, 0.95], [(-np.inf, np.inf), (-np.inf, np.inf), (-1.0, 1.0)], [1.0, 1.0, 1.0]
    d = probe_drive(centers, ranges, scales)
    assert d.shape == (PROBE_SAMPLES, 3)
    assert np.array_equal(d, probe_drive(centers, ranges, scales))
    assert d[:, 2].min() >= -1.0 and d[:, 2].max() <= 1.0          # clipped into the declared range
    for j, c in enumerate(centers):
        assert np.ptp(d[:, j]) > 0                                  # every input is excited
        assert np.abs(d[:, j] - c).max() <= 0.1 * max(abs(c), 1.0) + 1e-12   # small, around its start
    assert not np.allclose(d[:, 0], d[:, 1] - 5.0)                  # columns are not the same signal


def test_first_difference_is_bitwise_and_finds_the_first_row():
    a = np.zeros((5, 2))
    assert first_difference(a, a.copy()) is None
    b = a.copy()
    b[3, 1], b[4, 0] = 1e-300, 1.0
    assert first_difference(a, b) == (3, 1)
    assert first_difference(a, -a) == (0, 0)                        # -0.0 differs from 0.0 in a bit
    n = np.full((2, 1), np.nan)
    assert first_difference(n, n.copy()) is None                    # the same NaN is the same bits


# ---------------------------------------------------------------------- bad reset: a new instance per play

def test_bad_reset_fmu_is_shown_broken_without_the_check(badreset_path, capsys):
    rig = FmuRig(badreset_path, check_repeatability=False)
    try:
        assert rig.reset_mode == "reset" and not rig.repeatability_checked
        d = _drive(rig)
        assert not np.array_equal(rig.play(d), rig.play(d))     # the defect the check must catch
    finally:
        rig.close()
    assert _stderr_lines(capsys) == []


@pytest.mark.parametrize("playback", ["fast", "fmpy"])
def test_bad_reset_fmu_is_reinstantiated_for_every_play_and_says_so_once(badreset_path, capsys, playback):
    rig = FmuRig(badreset_path, playback=playback)
    try:
        assert rig.reset_mode == "reinstantiate" and rig.repeatability_checked
        lines = _stderr_lines(capsys)
        assert len(lines) == 1
        assert "BadReset.fmu" in lines[0] and "reset" in lines[0] and "re-creates the instance" in lines[0]
        assert "sample" in lines[0] and "'y'" in lines[0]
        d = _drive(rig)
        plays = [rig.play(d) for _ in range(3)]
        assert all(np.array_equal(plays[0], p) for p in plays[1:])
        # and it is the response of a fresh instance: y_k = sum_{i<k} k u_i h with k = 1, y_start = 0
        expected = np.concatenate([[0.0], np.cumsum(d[:-1, 0] * rig.step_size)])
        np.testing.assert_allclose(plays[0][:, 0], expected, rtol=1e-12, atol=1e-15)
        assert _stderr_lines(capsys) == []                      # said once, at open
    finally:
        rig.close()


def test_reinstantiation_loads_the_library_anew_each_play(badreset_path, monkeypatch):
    loads = []
    real_load = FmiAdapter.load
    monkeypatch.setattr(FmiAdapter, "load", lambda self, *a: (loads.append(a), real_load(self, *a))[1])
    rig = FmuRig(badreset_path)
    try:
        n_open = len(loads)
        d = _drive(rig, 50)
        first = rig.play(d)
        second = rig.play(d)
        assert len(loads) == n_open + 2 and np.array_equal(first, second)
        assert len({a[0] for a in loads}) == 1                  # always the same unpacked folder
    finally:
        rig.close()


# ---------------------------------------------------------------------- broken state restore: reset instead

def test_broken_state_fmu_is_shown_broken_without_the_check(badstate_path):
    rig = FmuRig(badstate_path, check_repeatability=False)
    try:
        assert rig.reset_mode == "state"
        d = _drive(rig)
        assert not np.array_equal(rig.play(d), rig.play(d))
    finally:
        rig.close()


def test_broken_state_fmu_falls_back_to_reset_and_says_so_once(badstate_path, capsys):
    rig = FmuRig(badstate_path)
    try:
        assert rig.reset_mode == "reset" and rig.repeatability_checked
        assert rig._state is None                              # the useless saved state is freed
        lines = _stderr_lines(capsys)
        assert len(lines) == 1 and "BadState.fmu" in lines[0] and "saved FMU state" in lines[0]
        d = _drive(rig)
        plays = [rig.play(d) for _ in range(3)]
        assert all(np.array_equal(plays[0], p) for p in plays[1:])
        assert _stderr_lines(capsys) == []
    finally:
        rig.close()


# ---------------------------------------------------------------------- never repeatable: refused

def test_fmu_that_never_repeats_is_refused_with_one_line(unrepeatable_path, capsys):
    with pytest.raises(NotRepeatableError) as info:
        FmuRig(unrepeatable_path)
    exc = info.value
    text = str(exc)
    assert "\n" not in text
    assert "Unrepeatable.fmu" in text and "new instance" in text
    assert f"sample {exc.step}" in text and "'y'" in text
    assert exc.channel == "y" and exc.step == 0 and exc.time == 0.0
    first, second = exc.values
    assert first != second and repr(first) in text and repr(second) in text
    assert _stderr_lines(capsys) == []                         # refused, not warned


# ---------------------------------------------------------------------- faithful FMUs: unchanged, cheap

@pytest.mark.parametrize("name, major, mode", [("suspension", 2, "state"), ("suspension", 3, "state"),
                                               ("suspension-me", 2, "state"), ("nosave", 2, "reset")])
def test_faithful_fmus_keep_their_mode_and_the_probe_is_two_short_plays(name, major, mode, capsys, monkeypatch):
    path = conformance_fmu(name, major)
    rows, loads = [], []
    real_play, real_load = FmiAdapter.play_fast, FmiAdapter.load
    monkeypatch.setattr(FmiAdapter, "play_fast",
                        lambda self, io, drive, *a: (rows.append(drive.shape[0]), real_play(self, io, drive, *a))[1])
    monkeypatch.setattr(FmiAdapter, "load", lambda self, *a: (loads.append(1), real_load(self, *a))[1])
    kw = {"step_size": 1e-3} if name == "nosave" else {}
    rig = FmuRig(path, **kw)
    try:
        assert rig.reset_mode == mode and rig.repeatability_checked
        assert rows == [PROBE_SAMPLES, PROBE_SAMPLES] and len(loads) == 1
        assert _stderr_lines(capsys) == []
    finally:
        rig.close()


@pytest.mark.parametrize("name, major", [("suspension", 2), ("suspension", 3), ("suspension-me", 2),
                                         ("suspension-me", 3)])
def test_reinstantiate_mode_gives_the_state_mode_response(name, major):
    """Re-creating the instance (new library load, re-bound fast-loop functions) for every play is
    the same plant: bit-identical to restoring the saved state, for each FMI version and kind."""
    path = conformance_fmu(name, major)
    ref, rig = FmuRig(path), FmuRig(path)
    try:
        rig.reset_mode = "reinstantiate"
        d = 0.01 * _drive(ref)
        want = ref.play(d)
        for _ in range(2):
            assert np.array_equal(rig.play(d), want)
    finally:
        ref.close()
        rig.close()


def test_probe_that_makes_the_fmu_fail_leaves_the_declared_mode(badreset_path, monkeypatch):
    """An FMU that fails on the probe drive is not judged (the check needs one good play) and the
    next play still starts from a reset instance."""
    monkeypatch.setattr(fmu_module, "probe_drive", lambda *a, **k: np.full((PROBE_SAMPLES, 1), np.nan))
    rig = FmuRig(badreset_path)
    try:
        assert rig.reset_mode == "reset" and not rig.repeatability_checked
        assert rig._needs_reinit
    finally:
        rig.close()


def test_a_reset_that_fails_falls_back_to_a_new_instance(monkeypatch, capsys):
    """An FMU whose fmi2Reset returns an error is re-created for every play instead (and says why)."""
    from fmpy.fmi1 import FMICallException

    def failing_reset(self):
        raise FMICallException("fmi2Reset", 3)

    monkeypatch.setattr(FmiAdapter, "reset", failing_reset)
    rig = FmuRig(conformance_fmu("nosave", 2), step_size=1e-3)
    try:
        assert rig.reset_mode == "reinstantiate" and rig.repeatability_checked
        lines = _stderr_lines(capsys)
        assert len(lines) == 1 and "NoSave.fmu" in lines[0] and "fmi2Reset" in lines[0]
        d = _drive(rig, 100)
        assert np.array_equal(rig.play(d), rig.play(d))
    finally:
        rig.close()


def test_a_linear_limiter_whose_reset_keeps_its_state_converges_in_two_tests():
    """The OpenModelica-style block of the issue: a limiter (a fast lag, linear inside its limits) whose
    fmi2Reset keeps its state. Re-created for every play, it plays like any linear plant: the default
    identification and law reach -40 dB within 2 tests on a target from a known drive inside the limits."""
    from dfid_fmi.iterate import make_law, run_dfid
    from dfid_fmi.spec import IdentificationSpec, identify_model

    with FmuRig(dfid_fmi.bundled_fmu("badlimiter"), step_size=0.001) as rig:
        assert rig.reset_mode == "reinstantiate"
        t = np.arange(8000) * 0.001
        fade = np.clip(t / 0.5, 0.0, 1.0) ** 2 * np.clip((t[-1] - t) / 0.5, 0.0, 1.0) ** 2   # from and to rest
        drive = (fade * (3.0 * np.sin(2 * np.pi * 1.3 * t) + 2.0 * np.sin(2 * np.pi * 4.1 * t + 1.0)))[:, None]
        target = rig.play(drive)
        model = identify_model(IdentificationSpec(), rig, target, progress=False)
        result = run_dfid(rig, target, make_law("lure-model", rig=rig, model=model), model=model, max_iter=4,
                          threshold_db=-40.0, progress=False)
    assert result.iterations_to_threshold is not None and result.iterations_to_threshold <= 2, result.log

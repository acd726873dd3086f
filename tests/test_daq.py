"""dfid_fmi.daq: recordings written here by each format's own library are read back to the same
samples, names, units, groups, rates and start times; and every refusal is one line naming the
file and the channel."""

import sys

import numpy as np
import pytest

from dfid_fmi.daq import FORMATS, Channel, read_recording, recording_frame
from dfid_fmi.errors import DfidConfigError, TimeSeriesError

asammdf = pytest.importorskip("asammdf")
nptdms = pytest.importorskip("nptdms")
h5py = pytest.importorskip("h5py")
pyuff = pytest.importorskip("pyuff")

RNG = np.random.default_rng(32)
T1 = np.arange(400) * 0.005          # 200 Hz
T2 = 0.25 + np.arange(150) * 0.01    # 100 Hz, starting later
A, B, C = RNG.normal(size=400), RNG.normal(size=400), RNG.normal(size=150)


def one_line(exc_info) -> str:
    text = str(exc_info.value)
    assert "\n" not in text
    return text


def by_name(chans):
    return {c.name: c for c in chans}


# --------------------------------------------------------------------------- writers used by the tests

def write_mdf(path, version="4.10", groups=None):
    """Two channel groups: 'Front axle' (acc, force at 200 Hz) and 'Rear axle' (acc, 100 Hz)."""
    from asammdf import MDF, Signal

    groups = groups or [
        ("Front axle", [Signal(A, T1, name="acc", unit="m/s^2"), Signal(B, T1, name="force", unit="N")]),
        ("Rear axle", [Signal(C, T2, name="acc", unit="g")]),
    ]
    mdf = MDF(version=version)
    for comment, sigs in groups:
        mdf.append(sigs, comment=comment)
    mdf.save(path, overwrite=True)
    mdf.close()
    return path


def write_mat73(path, variables: dict):
    """A MATLAB v7.3 MAT-file as MATLAB lays it out: an HDF5 file behind a 512-byte user block
    holding the 128-byte MAT header (version 0x0200, 'IM'); every variable a dataset with a
    MATLAB_class attribute, stored transposed (MATLAB is column-major, so a K x 1 column is a
    1 x K dataset); a struct a group with MATLAB_class 'struct'; a char array uint16 codes."""

    def put(node, name, value):
        if isinstance(value, dict):
            grp = node.create_group(name)
            grp.attrs["MATLAB_class"] = np.bytes_("struct")
            for k, v in value.items():
                put(grp, k, v)
        elif isinstance(value, str):
            ds = node.create_dataset(name, data=np.array([[ord(c)] for c in value], dtype=np.uint16).T)
            ds.attrs["MATLAB_class"] = np.bytes_("char")
            ds.attrs["MATLAB_int_decode"] = np.int32(2)
        else:
            arr = np.asarray(value, dtype=np.float64).reshape(-1, 1)   # a MATLAB column
            ds = node.create_dataset(name, data=arr.T)
            ds.attrs["MATLAB_class"] = np.bytes_("double")

    with h5py.File(path, "w", userblock_size=512) as f:
        for k, v in variables.items():
            put(f, k, v)
    text = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5 schema 1.00 ."
    header = text.ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02" + b"IM"
    with open(path, "r+b") as fh:
        fh.write(header)
    return path


def uff58(name, data, t, unit):
    return pyuff.prepare_58(
        binary=0, id1=name, func_type=1, ver_num=0, load_case_id=0, rsp_ent_name="car", rsp_node=1, rsp_dir=3,
        ref_ent_name="NONE", ref_node=0, ref_dir=0, ord_data_type=4, num_pts=len(data), abscissa_spacing=1,
        abscissa_min=float(t[0]), abscissa_inc=float(t[1] - t[0]), abscissa_spec_data_type=17,
        abscissa_axis_units_lab="s", ordinate_spec_data_type=12, ordinate_axis_units_lab=unit,
        orddenom_spec_data_type=0, z_axis_spec_data_type=0, data=data, x=t)


# --------------------------------------------------------------------------- round trips

@pytest.mark.parametrize("version, suffix", [("4.10", ".mf4"), ("3.30", ".mdf")])
def test_mdf_round_trip(tmp_path, version, suffix):
    chans = read_recording(write_mdf(tmp_path / f"rec{suffix}", version))
    assert [c.name for c in chans] == ["Front axle/acc", "force", "Rear axle/acc"]   # 'acc' is in both groups
    got = by_name(chans)
    np.testing.assert_array_equal(got["Front axle/acc"].samples, A)
    np.testing.assert_array_equal(got["force"].samples, B)
    np.testing.assert_array_equal(got["Rear axle/acc"].samples, C)
    assert [(c.unit, c.group) for c in chans] == [("m/s^2", "Front axle"), ("N", "Front axle"), ("g", "Rear axle")]
    assert got["force"].rate_hz == pytest.approx(200.0, rel=1e-12)
    assert got["Rear axle/acc"].rate_hz == pytest.approx(100.0, rel=1e-12)
    assert got["Rear axle/acc"].t0 == pytest.approx(0.25)
    assert all(c.samples.dtype == np.float64 and c.samples.ndim == 1 for c in chans)
    # channels chosen, in the order asked for; "group/name" works also for a unique name
    some = read_recording(tmp_path / f"rec{suffix}", ["Rear axle/acc", "Front axle/force"])
    assert [c.name for c in some] == ["Rear axle/acc", "force"]
    np.testing.assert_array_equal(some[1].samples, B)


def test_same_group_and_channel_names_are_numbered(tmp_path):
    from asammdf import Signal

    path = write_mdf(tmp_path / "rec.mf4", groups=[("g", [Signal(A, T1, name="acc")]),
                                                   ("g", [Signal(B, T1, name="acc")])])
    chans = read_recording(path)
    assert [c.name for c in chans] == ["g/acc#1", "g/acc#2"]
    np.testing.assert_array_equal(read_recording(path, ["g/acc#2"])[0].samples, B)


def test_mdf_ambiguous_name_lists_the_occurrences(tmp_path):
    path = write_mdf(tmp_path / "rec.mf4")
    with pytest.raises(TimeSeriesError) as exc:
        read_recording(path, ["acc"])
    assert "'acc' occurs 2 times" in one_line(exc) and "'Front axle/acc', 'Rear axle/acc'" in str(exc.value)


def test_tdms_round_trip(tmp_path):
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    path = tmp_path / "rec.tdms"
    with TdmsWriter(path) as w:
        w.write_segment([
            GroupObject("Front"),
            ChannelObject("Front", "acc", A, properties={"wf_increment": 0.005, "wf_start_offset": 0.0,
                                                         "unit_string": "m/s^2"}),
            ChannelObject("Front", "force", B, properties={"wf_increment": 0.005, "unit_string": "N"}),
            # a group timed by a 'Time' channel instead of waveform properties
            ChannelObject("Rear", "Time", T2),
            ChannelObject("Rear", "acc", C, properties={"unit_string": "g"}),
            ChannelObject("Rear", "note", np.array(["x"] * 150)),     # text: not a numeric channel
        ])
    chans = read_recording(path)
    assert [c.name for c in chans] == ["Front/acc", "force", "Rear/acc"]
    got = by_name(chans)
    np.testing.assert_array_equal(got["Front/acc"].samples, A)
    np.testing.assert_array_equal(got["force"].samples, B)
    np.testing.assert_array_equal(got["Rear/acc"].samples, C)
    assert [(c.unit, c.group) for c in chans] == [("m/s^2", "Front"), ("N", "Front"), ("g", "Rear")]
    assert got["force"].rate_hz == pytest.approx(200.0) and got["Rear/acc"].rate_hz == pytest.approx(100.0)
    assert got["Rear/acc"].t0 == pytest.approx(0.25)
    with pytest.raises(TimeSeriesError) as exc:
        read_recording(path, ["note"])
    assert "'note'" in one_line(exc) and "not a numeric time history" in str(exc.value)


def test_mat_v5_round_trip(tmp_path):
    import scipy.io

    path = tmp_path / "rec.mat"
    scipy.io.savemat(path, {
        "time": T1, "acc": A, "force": B.reshape(-1, 1),              # row and column vectors
        "units": {"acc": "m/s^2", "force": "N"},
        "rear": {"t": T2, "acc": C},                                 # a struct: a channel group
        "wheel": {"values": C[:100], "fs": 50.0, "unit": "mm"},      # a struct: one channel
    })
    chans = read_recording(path)
    assert [c.name for c in chans] == ["acc", "force", "rear/acc", "wheel"]
    got = by_name(chans)
    np.testing.assert_array_equal(got["acc"].samples, A)
    np.testing.assert_array_equal(got["force"].samples, B)
    np.testing.assert_array_equal(got["rear/acc"].samples, C)
    np.testing.assert_array_equal(got["wheel"].samples, C[:100])
    assert [(c.unit, c.group) for c in chans] == [("m/s^2", ""), ("N", ""), ("", "rear"), ("mm", "")]
    assert [c.rate_hz for c in chans] == pytest.approx([200.0, 200.0, 100.0, 50.0])
    assert got["rear/acc"].t0 == pytest.approx(0.25)


def test_mat_v73_round_trip(tmp_path):
    path = write_mat73(tmp_path / "rec73.mat", {
        "time": T1, "acc": A, "force": B, "units": {"acc": "m/s^2", "force": "N"},
        "rear": {"time": T2, "acc": C},
    })
    import scipy.io

    assert scipy.io.matlab.matfile_version(str(path))[0] == 2     # scipy sees a v7.3 file
    chans = read_recording(path)
    assert [c.name for c in chans] == ["acc", "force", "rear/acc"]
    got = by_name(chans)
    np.testing.assert_array_equal(got["acc"].samples, A)
    np.testing.assert_array_equal(got["force"].samples, B)
    np.testing.assert_array_equal(got["rear/acc"].samples, C)
    assert [(c.unit, c.group) for c in chans] == [("m/s^2", ""), ("N", ""), ("", "rear")]
    assert [c.rate_hz for c in chans] == pytest.approx([200.0, 200.0, 100.0])
    assert got["rear/acc"].t0 == pytest.approx(0.25)


def test_uff58_round_trip(tmp_path):
    path = tmp_path / "rec.uff"
    pyuff.UFF(str(path)).write_sets([uff58("acc", A, T1, "m/s^2"), uff58("force", B, T1, "N")], mode="overwrite")
    chans = read_recording(path)
    assert [(c.name, c.unit, c.group) for c in chans] == [("acc", "m/s^2", ""), ("force", "N", "")]
    # ASCII UFF writes 13 significant digits
    np.testing.assert_allclose(chans[0].samples, A, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(chans[1].samples, B, rtol=1e-11, atol=1e-12)
    assert chans[0].rate_hz == pytest.approx(200.0) and chans[0].t0 == 0.0


def test_rpc_and_csv_through_the_existing_readers(tmp_path):
    from dfid_fmi.io import write_timeseries_csv
    from dfid_fmi.rpc import write_rpc

    data = np.column_stack([A, B])
    rsp = read_recording(write_rpc(tmp_path / "rec.rsp", T1, data, ["acc", "force"], ["m/s^2", "N"]))
    assert [(c.name, c.unit) for c in rsp] == [("acc", "m/s^2"), ("force", "N")]
    np.testing.assert_allclose(rsp[0].samples, A.astype(np.float32))   # FLOATING_POINT is 32-bit
    assert rsp[0].rate_hz == pytest.approx(200.0, rel=1e-6)
    csv = read_recording(write_timeseries_csv(tmp_path / "rec.csv", T1, data, ["acc", "force"]), ["force"])
    assert [(c.name, c.unit, c.rate_hz) for c in csv] == [("force", "", pytest.approx(200.0))]
    np.testing.assert_array_equal(csv[0].samples, B)


# --------------------------------------------------------------------------- the frame

def test_recording_frame_aligns_groups_started_whole_steps_apart(tmp_path):
    from asammdf import Signal

    t_late = T1[20:]                                    # the second group starts 0.1 s = 20 steps later
    path = write_mdf(tmp_path / "rec.mf4", groups=[
        ("g1", [Signal(A, T1, name="x", unit="m")]), ("g2", [Signal(B[20:], t_late, name="y", unit="N")])])
    frame = recording_frame(read_recording(path))
    assert list(frame.columns) == ["x", "y"] and frame.index.name == "time"
    np.testing.assert_allclose(frame.index.to_numpy(), T1[20:], atol=1e-12)
    np.testing.assert_array_equal(frame["x"].to_numpy(), A[20:])
    np.testing.assert_array_equal(frame["y"].to_numpy(), B[20:])
    assert frame.attrs["units"] == {"x": "m", "y": "N"} and frame.attrs["groups"] == {"x": "g1", "y": "g2"}


def test_two_rate_mdf4_is_a_clear_error_from_recording_frame(tmp_path):
    chans = read_recording(write_mdf(tmp_path / "rec.mf4"))
    with pytest.raises(TimeSeriesError) as exc:
        recording_frame(chans)
    text = one_line(exc)
    assert "200 Hz: Front axle/acc, force" in text and "100 Hz: Rear axle/acc" in text
    assert "--step-size" in text
    # one rate: fine
    assert recording_frame([c for c in chans if c.rate_hz > 150]).shape == (400, 2)


def test_recording_frame_refuses_start_times_off_the_grid():
    a = Channel("a", A, 200.0, "", "")
    b = Channel("b", B, 200.0, "", "", t0=0.0021)
    with pytest.raises(TimeSeriesError) as exc:
        recording_frame([a, b])
    assert "not whole steps" in one_line(exc) and "b 0.0021 s" in str(exc.value)


# --------------------------------------------------------------------------- refusals

def test_missing_channel_names_it_and_lists_the_others(tmp_path):
    path = write_mdf(tmp_path / "rec.mf4")
    with pytest.raises(TimeSeriesError) as exc:
        read_recording(path, ["force", "brake"])
    text = one_line(exc)
    assert str(path) in text and "no channel 'brake'" in text
    assert "['Front axle/acc', 'force', 'Rear axle/acc']" in text


def test_non_uniform_time_vector_names_the_channel(tmp_path):
    from asammdf import Signal

    t = T1.copy()
    t[100:] += 0.005                                     # a dropped sample
    path = write_mdf(tmp_path / "rec.mf4", groups=[("g1", [Signal(A, T1, name="ok")]),
                                                   ("g2", [Signal(B, t, name="gappy")])])
    assert [c.name for c in read_recording(path, ["ok"])] == ["ok"]
    with pytest.raises(TimeSeriesError) as exc:
        read_recording(path, ["gappy"])
    text = one_line(exc)
    assert "channel 'gappy' is not uniformly sampled" in text and "sample" in text
    with pytest.raises(TimeSeriesError, match="'gappy' is not uniformly.*name the channels to read"):
        read_recording(path)
    # small timing jitter (well inside a step) still counts as uniform
    jitter = T1 + RNG.uniform(-1e-5, 1e-5, size=T1.size) * 0.005
    path2 = write_mdf(tmp_path / "jit.mf4", groups=[("g", [Signal(A, jitter, name="j")])])
    assert read_recording(path2)[0].rate_hz == pytest.approx(200.0, rel=1e-6)


def test_mat_vector_without_time_base_is_named(tmp_path):
    import scipy.io

    path = tmp_path / "notime.mat"
    scipy.io.savemat(path, {"acc": A})
    with pytest.raises(TimeSeriesError) as exc:
        read_recording(path)
    assert "'acc' has no time base" in one_line(exc)


def test_tdms_channel_without_timing_is_named(tmp_path):
    from nptdms import ChannelObject, TdmsWriter

    path = tmp_path / "norate.tdms"
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject("G", "x", A)])
    with pytest.raises(TimeSeriesError) as exc:
        read_recording(path, ["x"])
    assert "channel 'x' of group 'G' has no wf_increment" in one_line(exc)


def test_unknown_suffix_and_missing_file(tmp_path):
    (tmp_path / "rec.xyz").write_text("1")
    with pytest.raises(DfidConfigError) as exc:
        read_recording(tmp_path / "rec.xyz")
    assert "'.xyz'" in one_line(exc) and ".mf4" in str(exc.value)
    with pytest.raises(TimeSeriesError, match="recording not found"):
        read_recording(tmp_path / "nothere.tdms")
    assert {".mf4", ".mdf", ".dat", ".tdms", ".mat", ".uff", ".unv", ".rsp", ".tim", ".drv", ".csv"} <= set(FORMATS)


@pytest.mark.parametrize("suffix, module, package", [
    (".mf4", "asammdf", "asammdf"), (".tdms", "nptdms", "npTDMS"), (".uff", "pyuff", "pyuff"),
    (".mat", "h5py", "h5py"),
])
def test_missing_optional_library_gives_the_install_hint(tmp_path, monkeypatch, suffix, module, package):
    path = tmp_path / f"rec{suffix}"
    if suffix == ".mat":
        write_mat73(path, {"time": T1, "acc": A})       # only v7.3 needs h5py
    else:
        path.write_bytes(b"\0" * 64)
    monkeypatch.setitem(sys.modules, module, None)     # makes `import <module>` raise ImportError
    with pytest.raises(DfidConfigError) as exc:
        read_recording(path)
    text = one_line(exc)
    assert f"'{package}'" in text and "pip install 'dfid-fmi[daq]'" in text and str(path) in text
    if suffix == ".mat":                                # a v5 file needs scipy only
        import scipy.io

        scipy.io.savemat(tmp_path / "v5.mat", {"time": T1, "acc": A})
        assert [c.name for c in read_recording(tmp_path / "v5.mat")] == ["acc"]


def test_two_rate_mdf4_prepared_at_one_step_gives_the_target(tmp_path):
    """Without a step the two rates are an error; `prepare_target(..., step_size=...)` resamples each channel
    (anti-aliased) to the rig's step, which gives the samples of the recording where the rates agree."""
    from dfid_fmi.prepare import prepare_target

    path = write_mdf(tmp_path / "rec.mf4")
    with pytest.raises(TimeSeriesError, match="different sample rates"):
        prepare_target(path)
    p = prepare_target(path, channels=["Front axle/acc", "Rear axle/acc"], step_size=0.01)
    t = p.frame.index.to_numpy()
    np.testing.assert_allclose(np.diff(t), 0.01, rtol=1e-9)
    assert list(p.frame.columns) == ["Front axle/acc", "Rear axle/acc"]
    assert p.units == {"Front axle/acc": "m/s^2", "Rear axle/acc": "g"}
    # the 100 Hz channel is already at the step: its samples come through unchanged
    np.testing.assert_allclose(p.frame["Rear axle/acc"].to_numpy(), C[: len(t)], rtol=0, atol=1e-9)

"""Property-based tests of the readers of user files: whatever the bytes, only the project's errors.

The CSV and RPC III time-history readers, the campaign TOML loader, the response-file reader of
``dfid iterate next`` and the model loader get arbitrary bytes, text near their format, and
mutations of valid files. Each must return its result or raise a :class:`~dfid_fmi.errors.DfidError`
(which the ``dfid`` command prints as one line); any other exception is a bug that would surface as
a traceback.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from dfid_fmi.errors import DfidError  # noqa: E402

#: the same examples on every run (CI must not fail at random); DFID_FUZZ_RANDOM=1 draws new ones (exploring: a
#: failure found that way becomes a fix and, where it is small, an @example)
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow],
                derandomize=not os.environ.get("DFID_FUZZ_RANDOM"))

#: characters a CSV time history is made of, plus the usual suspects (other separators, quotes, NaN spellings)
CSV_ALPHABET = "time,yzF0123456789.-+eE\n\r;\t \"'nanifNIN#"


def _file(data: bytes | str, suffix: str) -> Path:
    d = Path(tempfile.mkdtemp(prefix="dfid-fuzz-"))
    p = d / f"f{suffix}"
    if isinstance(data, str):
        p.write_text(data, encoding="utf-8", errors="surrogatepass")
    else:
        p.write_bytes(data)
    return p


def _only_project_errors(call):
    """Run ``call``; a DfidError is fine (returned), anything else fails the test."""
    try:
        return call()
    except DfidError as exc:
        assert str(exc).strip(), "an error without a message"
        assert "\n" not in str(exc).strip() or type(exc).__name__ == "RemoteError", f"multi-line: {exc!r}"
        return exc


def _valid_csv(rows=200, cols=("y",)) -> str:
    t = 0.001 * np.arange(rows)
    lines = ["time," + ",".join(cols)]
    lines += [f"{a!r}," + ",".join(repr(-0.05 + 0.01 * np.sin(7 * a + j)) for j in range(len(cols))) for a in t]
    return "\n".join(lines) + "\n"


def _mutate(data: bytes, edits) -> bytes:
    b = bytearray(data)
    for pos, value in edits:
        if b:
            b[pos % len(b)] = value
    return bytes(b)


# --------------------------------------------------------------------------- CSV


@FUZZ
@given(st.binary(max_size=2000))
@example(b"")
@example(b"time\n")
@example(b"time,y\n0,1\n0,1\n")
@example("time,y\n0,nan\n0.001,1\n".encode())
@example(b"\xff\xfe\x00t\x00i\x00m\x00e")
def test_csv_reader_bytes(data):
    from dfid_fmi.io import read_timeseries_csv

    _only_project_errors(lambda: read_timeseries_csv(_file(data, ".csv")))


@FUZZ
@given(st.text(alphabet=CSV_ALPHABET, max_size=600))
@example("time;y\n0;1\n0,001;2\n")
@example("time,y\n0,0,1\n0,001,0,2\n")
@example('"time","y"\n"0","1"\n"0.001","2"\n')
def test_csv_reader_text(text):
    from dfid_fmi.io import read_timeseries_csv

    _only_project_errors(lambda: read_timeseries_csv(_file(text, ".csv"), channels=None, step_size=0.001))


@FUZZ
@given(st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)), min_size=1, max_size=8))
def test_csv_reader_mutated(edits):
    from dfid_fmi.io import read_timeseries_csv

    data = _mutate(_valid_csv().encode(), edits)
    _only_project_errors(lambda: read_timeseries_csv(_file(data, ".csv"), channels=["y"], step_size=0.001))


# --------------------------------------------------------------------------- RPC III


@pytest.fixture(scope="module")
def valid_rsp(tmp_path_factory):
    from dfid_fmi.rpc import write_rpc

    p = tmp_path_factory.mktemp("rsp") / "t.rsp"
    t = 0.001 * np.arange(300)
    write_rpc(p, t, np.column_stack([np.sin(t), np.cos(t)]), ["y", "v"])
    return p.read_bytes()


@FUZZ
@given(st.binary(max_size=3000))
@example(b"")
@example(b"FORMAT = BINARY\x00" * 8)
def test_rpc_reader_bytes(data):
    from dfid_fmi.rpc import read_rpc

    _only_project_errors(lambda: read_rpc(_file(data, ".rsp")))


@pytest.mark.slow
@FUZZ
@given(edits=st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)), min_size=1, max_size=6),
       cut=st.integers(0, 10**6))
def test_rpc_reader_mutated(valid_rsp, edits, cut):
    from dfid_fmi.rpc import read_rpc

    data = _mutate(valid_rsp, edits)
    data = data[:max(1, cut % (len(data) + 1))] if cut % 3 == 0 else data
    _only_project_errors(lambda: read_rpc(_file(data, ".rsp"), channels=["y"], step_size=0.001))


# --------------------------------------------------------------------------- response files (dfid iterate next)


@FUZZ
@given(data=st.one_of(st.binary(max_size=1500), st.text(alphabet=CSV_ALPHABET, max_size=600)),
       suffix=st.sampled_from([".csv", ".rsp", ".txt"]))
def test_response_reader(data, suffix):
    from dfid_fmi.io import read_response

    _only_project_errors(lambda: read_response(_file(data, suffix), ["y"], 0.001, 200))


@FUZZ
@given(st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)), min_size=1, max_size=8))
def test_response_reader_mutated(edits):
    from dfid_fmi.io import read_response

    data = _mutate(_valid_csv(200).encode(), edits)
    _only_project_errors(lambda: read_response(_file(data, ".csv"), ["y"], 0.001, 200))


# --------------------------------------------------------------------------- campaign TOML

_SECTIONS = {
    "campaign": ["name", "threshold_db", "threshold_on", "max_iter", "patience", "accept", "stop_rule", "slices",
                 "noise_db", "drive_format", "abort_response", "ramp", "target_shift", "damage_band", "colour"],
    "plants.s": ["fmu", "inputs", "outputs", "step_size", "start", "limits", "identification", "abort_response"],
    "targets.p": ["preset", "seed", "duration_s", "file", "resample", "options"],
    "methods.m": ["law", "step", "mu_n", "beta"],
    "identification": ["method", "rms", "band_hz", "duration_s", "n_taps", "seed"],
    "grid": ["plants", "targets", "methods"],
}

_scalar = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
                    st.booleans(), st.sampled_from(["suspension", "s", "p", "m", "pt-fxlms", "paper-like", "y", "F",
                                                    "ls", "nee", "total", "csv", "", "missing.csv"]),
                    st.text(max_size=8))
_value = st.one_of(_scalar, st.lists(_scalar, max_size=3), st.dictionaries(st.sampled_from(["y", "F", "m"]), _scalar,
                                                                            max_size=2))


def _toml_value(v) -> str:
    import json
    import math

    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"


@st.composite
def _campaign_text(draw):
    base = {"plants.s": {"fmu": "suspension"}, "targets.p": {"preset": "paper-like", "duration_s": 2.0},
            "methods.m": {"law": "pt-fxlms"}}
    for section in draw(st.lists(st.sampled_from(sorted(_SECTIONS)), max_size=4)):
        keys = draw(st.lists(st.sampled_from(_SECTIONS[section]), min_size=1, max_size=3))
        base.setdefault(section, {}).update({k: draw(_value) for k in keys})
    for section in draw(st.lists(st.sampled_from(sorted(base)), max_size=1)):
        base.pop(section)
    text = "".join(f"[{s}]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in kv.items()) for s, kv in base.items())
    if draw(st.booleans()):
        text += draw(st.sampled_from(["cases = []\n", "[[cases]]\nplant = 's'\ntarget = 'p'\nmethod = 'm'\n",
                                      "[[cases]]\nplant = 1\n", "cases = 3\n"]))
    return text


@pytest.mark.slow
@FUZZ
@given(st.one_of(st.binary(max_size=800), st.text(max_size=400)))
@example(b"")
@example(b"[campaign\n")
@example("cases = []\n")
def test_campaign_loader_anything(data):
    from dfid_fmi.campaign import load_campaign

    _only_project_errors(lambda: load_campaign(_file(data, ".toml")))


@FUZZ
@given(_campaign_text())
def test_campaign_loader_near_valid(text):
    from dfid_fmi.campaign import load_campaign

    _only_project_errors(lambda: load_campaign(_file(text, ".toml")))


# --------------------------------------------------------------------------- model files (--model)


@FUZZ
@given(st.binary(max_size=1500))
@example(b"")
@example(b"PK\x03\x04")
def test_model_loader(data):
    from dfid_fmi.identify import LinearModel

    _only_project_errors(lambda: LinearModel.load(_file(data, ".npz")))

"""FMU archives are held to size, entry-count and compression-ratio limits before anything is decompressed:
a 3.8 MB zip bomb that unpacks to 3.9 GB is refused at once (by the rig and by `dfid fmu info`), in one
line naming the entry, the limit and the environment variable that raises it; every bundled FMU (and
every tool-exported FMU the tests carry) passes the default limits."""

import os
import struct
import subprocess
import sys
import time
import zipfile
import zlib
from pathlib import Path

import pytest

import dfid_fmi
from dfid_fmi.bundled import BUNDLED_MODELS, bundled_fmu
from dfid_fmi.cli import main
from dfid_fmi.errors import DfidConfigError, FmuLoadError
from dfid_fmi.rig.archive import ArchiveLimits, check_fmu_archive, read_fmu_description

MiB = 1 << 20
BOMB_MIB = 3720                                  # 3.9 GB of zeros


# --------------------------------------------------------------------------- a real zip bomb, built in ~0.2 s

def _gf2_times(mat, vec):
    s, i = 0, 0
    while vec:
        if vec & 1:
            s ^= mat[i]
        vec >>= 1
        i += 1
    return s


def _gf2_square(mat):
    return [_gf2_times(mat, mat[n]) for n in range(32)]


def _crc32_combine(crc1, crc2, len2):
    """zlib's crc32_combine: the CRC-32 of A+B from those of A and B and the length of B."""
    odd = [0xEDB88320] + [1 << n for n in range(31)]
    even = _gf2_square(odd)
    odd = _gf2_square(even)
    while True:
        even = _gf2_square(odd)
        if len2 & 1:
            crc1 = _gf2_times(even, crc1)
        len2 >>= 1
        if not len2:
            break
        odd = _gf2_square(even)
        if len2 & 1:
            crc1 = _gf2_times(odd, crc1)
        len2 >>= 1
        if not len2:
            break
    return crc1 ^ crc2


def _crc32_of_zeros(n_chunks, chunk):
    result, power, power_len = 0, zlib.crc32(bytes(chunk)), chunk
    while n_chunks:
        if n_chunks & 1:
            result = _crc32_combine(result, power, power_len)
        n_chunks >>= 1
        if n_chunks:
            power, power_len = _crc32_combine(power, power, power_len), 2 * power_len
    return result


def _write_zip(path, entries):
    """A zip of ``entries`` = [(name, raw deflate chunks (iterable of bytes), crc, uncompressed size)], streamed."""
    central, offset = [], 0
    with open(path, "wb") as f:
        for name, chunks, crc, usize in entries:
            name_b = name.encode()
            head_at = offset
            f.write(struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, 8, 0, 0x21, crc, 0, usize, len(name_b), 0) + name_b)
            csize = 0
            for chunk in chunks:
                f.write(chunk)
                csize += len(chunk)
            end = f.tell()
            f.seek(head_at + 18)
            f.write(struct.pack("<I", csize))           # the compressed size, once known
            f.seek(end)
            central.append(struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 20, 20, 0, 8, 0, 0x21, crc, csize, usize,
                                       len(name_b), 0, 0, 0, 0, 0, head_at) + name_b)
            offset = end
        cd = b"".join(central)
        f.write(cd)
        f.write(struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, len(central), len(central), len(cd), offset, 0))
    return path


def _deflated(data: bytes):
    co = zlib.compressobj(9, zlib.DEFLATED, -15)
    return [co.compress(data) + co.flush()], zlib.crc32(data), len(data)


def _zeros(n_mib):
    """Raw deflate of ``n_mib`` MiB of zeros: one fully flushed block repeated (deflate restarts after a full
    flush, so the same input gives the same bytes), then the final block."""
    co = zlib.compressobj(9, zlib.DEFLATED, -15)
    block = co.compress(bytes(MiB)) + co.flush(zlib.Z_FULL_FLUSH)

    def chunks():
        for _ in range(n_mib):
            yield block
        yield co.flush()
    return chunks(), _crc32_of_zeros(n_mib, MiB), n_mib * MiB


@pytest.fixture(scope="module")
def model_description(tmp_path_factory):
    with zipfile.ZipFile(bundled_fmu("suspension", 2)) as zf:
        return zf.read("modelDescription.xml")


@pytest.fixture(scope="module")
def bomb(tmp_path_factory, model_description):
    path = tmp_path_factory.mktemp("bomb") / "bomb.fmu"
    _write_zip(path, [("modelDescription.xml", *_deflated(model_description)),
                      ("resources/zeros.bin", *_zeros(BOMB_MIB))])
    return path


def test_the_bomb_is_a_real_zip_that_would_unpack_to_gigabytes(bomb):
    assert 3.5e6 < bomb.stat().st_size < 4.5e6
    with zipfile.ZipFile(bomb) as zf:
        info = zf.getinfo("resources/zeros.bin")
        assert info.file_size == BOMB_MIB * MiB > 3.8e9
        with zf.open(info) as f:
            assert f.read(8 * MiB) == bytes(8 * MiB)           # a valid deflate stream of zeros
        assert zf.read("modelDescription.xml").startswith(b"<?xml")


def _no_extraction_folders():
    import tempfile

    return {p for p in Path(tempfile.gettempdir()).glob(f"dfid_fmu_{os.getpid()}_*")}


def test_the_bomb_is_refused_at_once_by_the_rig(bomb):
    before = _no_extraction_folders()
    t0 = time.perf_counter()
    with pytest.raises(FmuLoadError) as info:
        dfid_fmi.FmuRig(bomb, inputs=["F"], outputs=["y"], step_size=0.001)
    assert time.perf_counter() - t0 < 5.0
    message = str(info.value)
    assert "\n" not in message and str(bomb) in message and "'resources/zeros.bin'" in message
    assert "3.9 GB" in message and "DFID_FMU_MAX_RATIO" in message and "ratio" in message
    assert _no_extraction_folders() == before


def test_fmu_info_refuses_the_bomb_at_once_in_one_line(bomb, capsys):
    t0 = time.perf_counter()
    assert main(["fmu", "info", str(bomb)]) == 2
    assert time.perf_counter() - t0 < 5.0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("dfid: error: ") and "zeros.bin" in err[0]


@pytest.mark.slow
def test_fmu_info_of_the_bomb_in_the_console_script(bomb):
    env = dict(os.environ, PYTHONPATH=str(Path(dfid_fmi.__file__).parents[1]))
    proc = subprocess.run([sys.executable, "-m", "dfid_fmi.cli", "fmu", "info", str(bomb)], capture_output=True,
                          text=True, timeout=120, env=env)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.count("dfid: error: ") == 1 and "refused before extraction" in proc.stderr


def test_raising_the_limits_lets_the_archive_through_the_check(bomb):
    with zipfile.ZipFile(bomb) as zf:
        infos = zf.infolist()
    assert ArchiveLimits(max_bytes=float("inf"), max_ratio=float("inf")).check(bomb, infos) > 3.8e9
    with pytest.raises(FmuLoadError, match="would unpack to 3.9 GB, more than the limit of 2.0 GB"):
        ArchiveLimits(max_ratio=float("inf")).check(bomb, infos)


def test_the_defaults():
    d = ArchiveLimits()
    assert (d.max_bytes, d.max_entries, d.max_ratio, d.ratio_above) == (2e9, 100_000, 200.0, 16e6)
    assert ArchiveLimits.from_env() == d or any(k.startswith("DFID_FMU_MAX") for k in os.environ)


def test_too_many_entries(tmp_path, monkeypatch, model_description):
    path = tmp_path / "many.fmu"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("modelDescription.xml", model_description)
        for i in range(60):
            zf.writestr(f"resources/f{i}.txt", "x")
    check_fmu_archive(path)                                     # far inside the default
    monkeypatch.setenv("DFID_FMU_MAX_ENTRIES", "50")
    with pytest.raises(FmuLoadError, match=r"it has 61 entries, more than the limit of 50; .*DFID_FMU_MAX_ENTRIES"):
        check_fmu_archive(path)


def test_too_large_in_total(tmp_path, monkeypatch, model_description):
    path = tmp_path / "large.fmu"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("modelDescription.xml", model_description)
        zf.writestr("resources/table.bin", os.urandom(3 * MiB))
    read_fmu_description(path)
    monkeypatch.setenv("DFID_FMU_MAX_BYTES", "2M")
    with pytest.raises(FmuLoadError, match=r"would unpack to 3.2 MB, more than the limit of 2.0 MB.*DFID_FMU_MAX_BYTES"):
        read_fmu_description(path)


def test_many_small_well_compressed_entries_count_as_a_whole(tmp_path, model_description):
    """Entries under the per-entry threshold cannot add up to a bomb either."""
    path = _write_zip(tmp_path / "many_zeros.fmu", [("modelDescription.xml", *_deflated(model_description))]
                      + [(f"resources/z{i}.bin", *_zeros(15)) for i in range(8)])
    with pytest.raises(FmuLoadError, match=r"its 9 entries would unpack to 125.8 MB from .*DFID_FMU_MAX_RATIO"):
        check_fmu_archive(path)


@pytest.mark.parametrize("name, value", [("DFID_FMU_MAX_BYTES", "lots"), ("DFID_FMU_MAX_ENTRIES", "-1"),
                                         ("DFID_FMU_MAX_RATIO", "0")])
def test_a_bad_limit_setting_is_one_line(tmp_path, monkeypatch, capsys, name, value):
    monkeypatch.setenv(name, value)
    assert main(["fmu", "info", str(bundled_fmu("suspension", 2))]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"dfid: error: the environment variable {name}={value!r} must be a positive number")
    with pytest.raises(DfidConfigError):
        ArchiveLimits.from_env()


def test_a_limit_given_with_a_unit(monkeypatch):
    monkeypatch.setenv("DFID_FMU_MAX_BYTES", "8G")
    monkeypatch.setenv("DFID_FMU_MAX_RATIO", "inf")
    limits = ArchiveLimits.from_env()
    assert limits.max_bytes == 8e9 and limits.max_ratio == float("inf")


TOOL_FMUS = sorted((Path(__file__).parent / "tool_fmus").rglob("*.fmu"))


@pytest.mark.parametrize("name, version", [(n, v) for n, versions in BUNDLED_MODELS.items() for v in versions])
def test_every_bundled_fmu_passes(name, version):
    assert "modelDescription.xml" in check_fmu_archive(bundled_fmu(name, version), ArchiveLimits())


@pytest.mark.skipif(not TOOL_FMUS, reason="no tool-exported FMUs in tests/tool_fmus")
@pytest.mark.parametrize("path", TOOL_FMUS, ids=lambda p: p.name)
def test_every_tool_fmu_passes(path):
    assert "modelDescription.xml" in check_fmu_archive(path, ArchiveLimits())

"""Bundled plant FMUs: build them from their C sources and find them.

The sources of each bundled plant live in ``models/<folder>/`` of the source tree (C files plus one
``modelDescription*.xml`` per FMU); the generic FMI wrappers they are compiled with live in
``models/common/`` (``fmi2_cs.c``/``fmi3_cs.c`` co-simulation and ``fmi2_me.c``/``fmi3_me.c`` model
exchange on ``model_api.h`` (+ ``model_me_api.h``), ``fmi3_cs_typed.c`` for typed and array
variables on ``model_api_typed.h``). Built FMUs land in ``fmus/``. Anything that needs a
bundled FMU calls :func:`bundled_fmu`, which builds it when it is missing or older than its
sources. To describe any FMU (bundled or not) use :func:`dfid_fmi.describe.fmu_info`.

Environment variables
---------------------
DFID_FMI_MODELS
    Folder holding the model sources (default: ``models/`` of the source checkout).
DFID_FMI_FMU_DIR
    Folder where built FMUs are written (default: ``fmus/`` of the source checkout).
CC
    C compiler to use (default: the first of ``cc``, ``gcc``, ``clang`` found on PATH).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from .errors import BuildError, CompilerNotFoundError, DfidConfigError

__all__ = ["bundled_fmu", "build_fmu", "build_all", "find_compiler", "models_dir", "fmu_dir",
           "BUNDLED_MODELS"]

_REPO_ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class _FmuRecipe:
    folder: str            # folder under models/
    model_identifier: str  # also the FMU's file stem
    description_xml: str   # file under models/<folder>/
    sources: tuple         # C files under models/<folder>/sources/
    fmi_major: int
    wrapper: str = ""      # FMI wrapper in models/common/ (default fmi2_cs.c / fmi3_cs.c)
    defines: tuple = ()    # extra preprocessor macros ("NAME" or "NAME=VALUE")

    @property
    def wrapper_file(self) -> str:
        return self.wrapper or ("fmi2_cs.c" if self.fmi_major == 2 else "fmi3_cs.c")


BUNDLED_MODELS: dict[str, dict[int, _FmuRecipe]] = {
    "suspension": {
        2: _FmuRecipe("suspension", "Suspension", "modelDescription.xml", ("model.c", "api.c"), 2),
        3: _FmuRecipe("suspension", "Suspension3", "modelDescription3.xml", ("model.c", "api.c"), 3),
    },
    "halfcar": {
        2: _FmuRecipe("halfcar", "HalfCar", "modelDescription.xml", ("model.c", "api.c"), 2),
    },
    "fullcar": {
        2: _FmuRecipe("fullcar", "FullCar", "modelDescription.xml", ("model.c", "api.c"), 2),
    },
    # Conformance plants: each exercises one thing an FMU player has to get right.
    # The suspension again, as model exchange only (the importer integrates y, v).
    "suspension-me": {
        2: _FmuRecipe("suspension", "SuspensionME", "modelDescriptionME.xml", ("model.c", "api.c", "me_api.c"), 2,
                      wrapper="fmi2_me.c"),
        3: _FmuRecipe("suspension", "Suspension3ME", "modelDescription3ME.xml", ("model.c", "api.c", "me_api.c"), 3,
                      wrapper="fmi3_me.c"),
    },
    # Array variables sized by a structural parameter (set in configuration mode).
    "statespace3": {
        3: _FmuRecipe("statespace3", "StateSpace3", "modelDescription3.xml", ("model.c",), 3,
                      wrapper="fmi3_cs_typed.c"),
    },
    # No FMU state save/restore and no default step size.
    "nosave": {
        2: _FmuRecipe("nosave", "NoSave", "modelDescription.xml", ("model.c",), 2,
                      defines=("MODEL_NO_FMU_STATE",)),
    },
    # Float32, Int32 and Boolean inputs, a Float32 output.
    "float32in": {
        3: _FmuRecipe("float32in", "Float32In", "modelDescription3.xml", ("model.c",), 3,
                      wrapper="fmi3_cs_typed.c"),
    },
    # Repeatability (models/repeat): an integrator whose fmi2Reset keeps its state (and that cannot
    # save it), a backlash whose fmi2SetFMUstate does not restore its output, and a gain that drifts
    # with every initialization in the process (no importer can repeat it).
    "badreset": {
        2: _FmuRecipe("repeat", "BadReset", "modelDescriptionBadReset.xml", ("integrator.c",), 2,
                      defines=("MODEL_NO_FMU_STATE", "MODEL_RESET_KEEPS_STATE")),
    },
    # A limiter with a fast lag, linear inside its limits, whose fmi2Reset keeps its state.
    "badlimiter": {
        2: _FmuRecipe("repeat", "BadLimiter", "modelDescriptionBadLimiter.xml", ("limiter.c",), 2,
                      defines=("MODEL_NO_FMU_STATE", "MODEL_RESET_KEEPS_STATE")),
    },
    "badstate": {
        2: _FmuRecipe("repeat", "BadState", "modelDescriptionBadState.xml", ("backlash.c",), 2),
    },
    "unrepeatable": {
        2: _FmuRecipe("repeat", "Unrepeatable", "modelDescriptionUnrepeatable.xml", ("drifting.c",), 2,
                      defines=("MODEL_NO_FMU_STATE",)),
    },
    # Explicit Euler, one step per communication step: unstable at its default 10 ms step.
    "euler": {
        2: _FmuRecipe("euler", "Euler", "modelDescription.xml", ("model.c",), 2),
    },
}


def models_dir() -> Path:
    """Folder holding the bundled plants' sources."""
    env = os.environ.get("DFID_FMI_MODELS")
    path = Path(env) if env else _REPO_ROOT / "models"
    if not path.is_dir():
        raise BuildError(
            f"model sources not found in {path}: install dfid-fmi from a source checkout "
            "(pip install -e .) or set DFID_FMI_MODELS to the folder holding models/<name>/"
        )
    return path


def fmu_dir() -> Path:
    """Folder where built bundled FMUs are written."""
    env = os.environ.get("DFID_FMI_FMU_DIR")
    return Path(env) if env else _REPO_ROOT / "fmus"


def _recipe(name: str, fmi_version) -> _FmuRecipe:
    key = str(name).lower()
    if key not in BUNDLED_MODELS:
        raise DfidConfigError(f"unknown bundled model name {name!r}; "
                              f"bundled models: {sorted(BUNDLED_MODELS)}")
    try:
        major = int(float(str(fmi_version)))
    except ValueError:
        raise DfidConfigError(f"fmi_version must be a number such as 2 or 3, got {fmi_version!r}") from None
    if major not in BUNDLED_MODELS[key]:
        raise DfidConfigError(f"fmi_version={fmi_version!r}: bundled model {name!r} has no FMI "
                              f"{fmi_version} variant; available: {sorted(BUNDLED_MODELS[key])}")
    return BUNDLED_MODELS[key][major]


def find_compiler(compiler: str | None = None) -> str:
    """Return the C compiler to use, or raise :class:`CompilerNotFoundError`."""
    candidates = [compiler] if compiler else [os.environ.get("CC"), "cc", "gcc", "clang"]
    tried = []
    for cand in candidates:
        if not cand:
            continue
        tried.append(cand)
        found = shutil.which(cand)
        if found:
            return found
    raise CompilerNotFoundError(
        f"no C compiler found (tried {', '.join(tried)}): the bundled FMUs are built from C sources. "
        "Install one (e.g. `apt-get install gcc`) or set CC, or use the native-Python stand-in "
        "dfid_fmi.PythonRig('suspension'), which needs no compiler."
    )


def _fmi_header_dir() -> Path:
    import fmpy

    path = Path(fmpy.__file__).parent / "c-code"
    if not (path / "fmi2Functions.h").is_file():
        raise BuildError(f"fmpy's FMI headers were not found in {path}")
    return path


def _model_token(xml_path: Path) -> str:
    root = ET.parse(xml_path).getroot()
    token = root.get("guid") or root.get("instantiationToken")
    if not token:
        raise BuildError(f"{xml_path} has no guid / instantiationToken")
    if not re.fullmatch(r"[{}A-Za-z0-9-]+", token):
        raise BuildError(f"{xml_path}: unexpected characters in the GUID {token!r}")
    return token


def _source_files(recipe: _FmuRecipe) -> list[Path]:
    base = models_dir() / recipe.folder
    files = [base / recipe.description_xml]
    files += sorted((base / "sources").glob("*"))
    files += sorted((models_dir() / "common").glob("*"))
    return [f for f in files if f.is_file()]


def _compile_library(cc: str, recipe: _FmuRecipe, token: str, library: Path, verbose: bool) -> None:
    """Compile the FMI wrapper plus the model's C sources into the shared library ``library``."""
    src_dir = models_dir() / recipe.folder
    common = models_dir() / "common"
    wrapper = common / recipe.wrapper_file
    sources = [wrapper] + [src_dir / "sources" / s for s in recipe.sources]
    cmd = [cc, "-std=c99", "-O2", "-shared", "-fPIC", "-Wall",
           f"-I{_fmi_header_dir()}", f"-I{src_dir / 'sources'}", f"-I{common}",
           f'-DMODEL_GUID="{token}"', *(f"-D{d}" for d in recipe.defines),
           *map(str, sources), "-o", str(library), "-lm"]
    if verbose:
        print(" ".join(cmd))
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as exc:  # compiler vanished or is not executable
        raise CompilerNotFoundError(f"cannot run the C compiler {cc!r}: {exc}") from exc
    if proc.returncode != 0:
        raise BuildError(f"compiling {recipe.model_identifier}.fmu failed (exit {proc.returncode}):\n"
                         f"{' '.join(cmd)}\n{proc.stdout}{proc.stderr}")


def build_fmu(name: str = "suspension", fmi_version=2, out_dir: str | os.PathLike | None = None,
              compiler: str | None = None, verbose: bool = False) -> Path:
    """Compile one bundled FMU from its C sources and return the path of the ``.fmu``.

    Parameters
    ----------
    name : str
        Bundled model name (see ``BUNDLED_MODELS``).
    fmi_version : int or str
        2 (FMI 2.0) or 3 (FMI 3.0); the kind (co-simulation or model exchange) is the model's.
    out_dir : path, optional
        Folder to write to (default :func:`fmu_dir`).
    compiler : str, optional
        C compiler command (default ``$CC``, then ``cc``, ``gcc``, ``clang``).
    verbose : bool
        Print the compiler command.

    Raises
    ------
    CompilerNotFoundError
        No C compiler is available (use :class:`dfid_fmi.PythonRig` instead).
    BuildError
        The compiler failed; the message carries its output.
    """
    import fmpy

    recipe = _recipe(name, fmi_version)
    cc = find_compiler(compiler)
    src_dir = models_dir() / recipe.folder
    xml_path = src_dir / recipe.description_xml
    token = _model_token(xml_path)
    out = Path(out_dir) if out_dir is not None else fmu_dir()
    out.mkdir(parents=True, exist_ok=True)
    target = out / f"{recipe.model_identifier}.fmu"
    platform_dir = fmpy.platform if recipe.fmi_major == 2 else fmpy.platform_tuple

    with tempfile.TemporaryDirectory(prefix="dfid_build_") as tmp:
        root = Path(tmp) / "fmu"
        bin_dir = root / "binaries" / platform_dir
        bin_dir.mkdir(parents=True)
        library = bin_dir / (recipe.model_identifier + fmpy.sharedLibraryExtension)
        _compile_library(cc, recipe, token, library, verbose)
        shutil.copy2(xml_path, root / "modelDescription.xml")
        tmp_zip = out / f".{recipe.model_identifier}.fmu.{os.getpid()}.tmp"
        _write_zip(tmp_zip, root)
        os.replace(tmp_zip, target)
    return target


def _write_zip(path: Path, root: Path) -> None:
    """Zip the files under ``root`` reproducibly: sorted entries, a fixed timestamp (1980-01-01) and fixed
    permissions, so the same sources give the same FMU bytes (campaign and run fingerprints hash the FMU
    file: a rebuild must not make finished cases look new)."""
    import zipfile

    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for file in sorted(p for p in root.rglob("*") if p.is_file()):
            info = zipfile.ZipInfo(file.relative_to(root).as_posix(), date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if os.access(file, os.X_OK) else 0o644) << 16
            zf.writestr(info, file.read_bytes())


def build_all(out_dir=None, compiler=None, verbose=False) -> list[Path]:
    """Build every bundled FMU (all models, all FMI versions); return their paths."""
    return [build_fmu(name, major, out_dir=out_dir, compiler=compiler, verbose=verbose)
            for name, versions in BUNDLED_MODELS.items() for major in sorted(versions)]


def bundled_fmu(name: str = "suspension", fmi_version=2, *, rebuild: bool = False) -> Path:
    """Path of a bundled FMU, building it when missing or older than its sources.

    Parameters
    ----------
    name : str
        Bundled model name, e.g. ``"suspension"``.
    fmi_version : int or str
        2 or 3.
    rebuild : bool
        Build even when an up-to-date FMU exists.
    """
    recipe = _recipe(name, fmi_version)
    target = fmu_dir() / f"{recipe.model_identifier}.fmu"
    if not rebuild and target.is_file():
        try:
            newest = max(f.stat().st_mtime for f in _source_files(recipe))
        except BuildError:  # no sources around (installed elsewhere): use what is there
            return target
        if target.stat().st_mtime >= newest:
            return target
    return build_fmu(name, fmi_version)

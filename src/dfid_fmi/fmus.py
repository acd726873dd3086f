"""Bundled plant FMUs: build them from their C sources, find them, describe any FMU.

The sources of each bundled plant live in ``models/<name>/`` of the source tree (C files plus one
``modelDescription*.xml`` per FMI version); built FMUs land in ``fmus/``. Anything that needs a
bundled FMU calls :func:`bundled_fmu`, which builds it when it is missing or older than its
sources.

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
from dataclasses import dataclass, field
from pathlib import Path

from .errors import BuildError, CompilerNotFoundError

__all__ = ["bundled_fmu", "build_fmu", "build_all", "fmu_info", "FmuInfo", "BUNDLED_MODELS"]

_REPO_ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class _FmuRecipe:
    folder: str            # folder under models/
    model_identifier: str  # also the FMU's file stem
    description_xml: str   # file under models/<folder>/
    sources: tuple         # C files under models/<folder>/sources/
    fmi_major: int


BUNDLED_MODELS: dict[str, dict[int, _FmuRecipe]] = {
    "suspension": {
        2: _FmuRecipe("suspension", "Suspension", "modelDescription.xml", ("model.c", "api.c"), 2),
        3: _FmuRecipe("suspension", "Suspension3", "modelDescription3.xml", ("model.c", "api.c"), 3),
    },
    "halfcar": {
        2: _FmuRecipe("halfcar", "HalfCar", "modelDescription.xml", ("model.c", "api.c"), 2),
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
    key = name.lower()
    if key not in BUNDLED_MODELS:
        raise ValueError(f"unknown bundled model {name!r}; bundled models: {sorted(BUNDLED_MODELS)}")
    major = int(float(str(fmi_version)))
    if major not in BUNDLED_MODELS[key]:
        raise ValueError(f"bundled model {name!r} has no FMI {fmi_version} variant; "
                         f"available: {sorted(BUNDLED_MODELS[key])}")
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


def build_fmu(name: str = "suspension", fmi_version=2, out_dir: str | os.PathLike | None = None,
              compiler: str | None = None, verbose: bool = False) -> Path:
    """Compile one bundled FMU from its C sources and return the path of the ``.fmu``.

    Parameters
    ----------
    name : str
        Bundled model name (see ``BUNDLED_MODELS``).
    fmi_version : int or str
        2 (FMI 2.0 co-simulation) or 3 (FMI 3.0 co-simulation).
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
    from fmpy.util import create_zip_archive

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
        common = models_dir() / "common"
        wrapper = common / ("fmi2_cs.c" if recipe.fmi_major == 2 else "fmi3_cs.c")
        sources = [wrapper] + [src_dir / "sources" / s for s in recipe.sources]
        cmd = [cc, "-std=c99", "-O2", "-shared", "-fPIC", "-Wall",
               f"-I{_fmi_header_dir()}", f"-I{src_dir / 'sources'}", f"-I{common}",
               f'-DMODEL_GUID="{token}"',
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
        shutil.copy2(xml_path, root / "modelDescription.xml")
        tmp_zip = out / f".{recipe.model_identifier}.fmu.{os.getpid()}.tmp"
        create_zip_archive(str(tmp_zip), str(root))
        os.replace(tmp_zip, target)
    return target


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


# --------------------------------------------------------------------------- fmu info

@dataclass
class FmuInfo:
    """What an FMU declares: version, kinds, variables, default experiment."""

    path: Path
    fmi_version: str
    model_name: str
    description: str
    token: str
    generation_tool: str
    kinds: list
    platforms: list
    capabilities: dict
    default_experiment: dict
    variables: list = field(default_factory=list)

    def to_pandas(self):
        """The variables as a pandas DataFrame (one row per variable)."""
        import pandas as pd

        return pd.DataFrame(self.variables)

    def __str__(self) -> str:
        lines = [
            f"FMU              {self.path}",
            f"FMI version      {self.fmi_version}",
            f"model            {self.model_name}",
        ]
        if self.description:
            lines.append(f"description      {self.description}")
        lines += [
            f"GUID / token     {self.token}",
            f"generation tool  {self.generation_tool}",
            f"kinds            {', '.join(self.kinds) or 'none'}",
            f"platforms        {', '.join(self.platforms) or 'none'}",
        ]
        if self.capabilities:
            lines.append("capabilities     " + ", ".join(f"{k}={v}" for k, v in self.capabilities.items()))
        de = self.default_experiment
        lines.append("default experiment  " + (", ".join(f"{k}={v}" for k, v in de.items()) if de else "none"))
        lines.append("")
        cols = ["name", "causality", "variability", "type", "unit", "start", "valueReference", "description"]
        heads = ["name", "causality", "variability", "type", "unit", "start", "vr", "description"]
        rows = [[("" if v.get(c) is None else str(v.get(c))) for c in cols] for v in self.variables]
        widths = [max([len(h)] + [len(r[i]) for r in rows]) for i, h in enumerate(heads)]
        widths[-1] = 0
        fmt = "  ".join(f"{{:<{w}}}" for w in widths)
        lines.append(fmt.format(*heads).rstrip())
        for r in rows:
            lines.append(fmt.format(*r).rstrip())
        return "\n".join(lines)


def fmu_info(path: str | os.PathLike) -> FmuInfo:
    """Read what an FMU declares (no binary is loaded).

    Raises
    ------
    FmuLoadError
        The file is missing or is not a readable FMU.
    """
    from .rig.fmu import read_fmu_description

    path = Path(path)
    md = read_fmu_description(path)
    import fmpy

    kinds = [label for label, part in (("co-simulation", md.coSimulation),
                                        ("model exchange", md.modelExchange),
                                        ("scheduled execution", getattr(md, "scheduledExecution", None)))
             if part is not None]
    try:
        platforms = list(fmpy.supported_platforms(str(path)))
    except Exception:  # noqa: BLE001 - informational only
        platforms = []
    caps = {}
    if md.coSimulation is not None:
        for attr in ("canGetAndSetFMUstate", "canGetAndSetFMUState", "canSerializeFMUstate",
                     "canSerializeFMUState", "canHandleVariableCommunicationStepSize"):
            if hasattr(md.coSimulation, attr):
                caps[attr] = getattr(md.coSimulation, attr)
    de = {}
    if md.defaultExperiment is not None:
        for attr in ("startTime", "stopTime", "stepSize", "tolerance"):
            val = getattr(md.defaultExperiment, attr, None)
            if val is not None:
                de[attr] = float(val)
    variables = [dict(name=v.name, causality=v.causality, variability=v.variability, type=v.type,
                      unit=v.unit if v.unit is not None else (v.declaredType.unit if getattr(v, "declaredType", None) is not None else None),
                      start=v.start, valueReference=v.valueReference, description=v.description or "")
                 for v in md.modelVariables]
    return FmuInfo(path=path, fmi_version=md.fmiVersion, model_name=md.modelName,
                   description=md.description or "", token=md.guid or "",
                   generation_tool=md.generationTool or "", kinds=kinds, platforms=platforms,
                   capabilities=caps, default_experiment=de, variables=variables)

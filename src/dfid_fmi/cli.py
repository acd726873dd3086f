"""The ``dfid`` command."""

from __future__ import annotations

import argparse
import sys

from .errors import DfidError

__all__ = ["main"]


def _cmd_fmu_build(args) -> int:
    from .fmus import BUNDLED_MODELS, build_fmu

    names = args.model or sorted(BUNDLED_MODELS)
    for name in names:
        versions = [int(args.fmi_version)] if args.fmi_version else sorted(BUNDLED_MODELS.get(name.lower(), {2: 0}))
        for major in versions:
            path = build_fmu(name, major, out_dir=args.out, compiler=args.cc, verbose=args.verbose)
            print(f"built {path}")
    return 0


def _cmd_fmu_info(args) -> int:
    from .fmus import fmu_info

    info = fmu_info(args.path)
    print(info)
    return 0


def _cmd_fmu_validate(args) -> int:
    from fmpy.validation import validate_fmu

    from .rig.fmu import read_fmu_description

    read_fmu_description(args.path)
    problems = validate_fmu(str(args.path))
    for p in problems:
        print(p)
    print(f"{args.path}: {'valid' if not problems else f'{len(problems)} problem(s)'}")
    return 0 if not problems else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dfid", description="Drive file identification for FMU test-rig plants.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    fmu = sub.add_parser("fmu", help="build, inspect and validate FMUs")
    fsub = fmu.add_subparsers(dest="fmu_command", metavar="SUBCOMMAND")
    fsub.required = True

    b = fsub.add_parser("build", help="compile the bundled plant FMUs from their C sources into fmus/")
    b.add_argument("model", nargs="*", help="bundled model names (default: all)")
    b.add_argument("--fmi-version", choices=["2", "3"], help="build only this FMI version (default: all)")
    b.add_argument("--out", help="output folder (default: fmus/ of the source tree, or $DFID_FMI_FMU_DIR)")
    b.add_argument("--cc", help="C compiler (default: $CC, cc, gcc, clang)")
    b.add_argument("-v", "--verbose", action="store_true", help="print the compiler commands")
    b.set_defaults(func=_cmd_fmu_build)

    i = fsub.add_parser("info", help="print an FMU's version, kinds, variables and default experiment")
    i.add_argument("path", help="the .fmu file")
    i.set_defaults(func=_cmd_fmu_info)

    v = fsub.add_parser("validate", help="validate an FMU with fmpy")
    v.add_argument("path", help="the .fmu file")
    v.set_defaults(func=_cmd_fmu_validate)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (DfidError, ValueError, FileNotFoundError) as exc:
        print(f"dfid: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

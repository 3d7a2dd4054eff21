"""The FMU commands: build the FMUs, export them (an SSP package, FMI cross-check artefacts) and
validate them."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .args import add_build_dir, add_fmi, add_native, input_file, number, output_file, output_folder
from .exits import ERROR, OK


def add_parsers(sub) -> None:
    """Add build, export-ssp, export-crosscheck and validate to the subparsers `sub`, in that order."""
    _add_build(sub)
    _add_export_ssp(sub)
    _add_export_crosscheck(sub)
    _add_validate(sub)


def _cmd_build(args: argparse.Namespace) -> int:
    from ..analysis.builtin import fmu_folder
    from ..fmu.build import build_fmus

    if args.native:
        from ..fmu.cbuild import build_natives

        for model, path in build_natives(args.build_dir, quiet=False, fmi=args.fmi).items():
            print(f"{model}: {path}")
        return OK

    for model, path in build_fmus(
        fmu_folder(args.build_dir, args.fmi),
        force=args.force,
        quiet=False,
        fmi=args.fmi,
        host_python=True if args.host_python else None,
    ).items():
        print(f"{model}: {path}")
    return OK


def _cmd_export_ssp(args: argparse.Namespace) -> int:
    from ..analysis.builtin import fmu_folder
    from ..analysis.interop import export_scenario_ssp, left_out

    out = Path(args.out) if args.out else None
    if out is None and args.scenario:  # named after its scenario, beside the FMUs: a copied scenario has its own
        out = fmu_folder(Path(args.build_dir), args.fmi, args.native) / f"{Path(args.scenario).stem}.ssp"
    ssp = export_scenario_ssp(args.scenario, Path(args.build_dir), out, args.fmi, args.native)
    print(f"ssp: {ssp}")
    note = left_out(ssp)
    if note:  # FMI 3.0 arrays: those inputs keep their start values in an SSP tool
        print(f"note: {note}", file=sys.stderr)
    return OK


def _cmd_export_crosscheck(args: argparse.Namespace) -> int:
    from ..analysis.builtin import built_in_fmus
    from ..analysis.crosscheck import export_crosscheck

    fmus = built_in_fmus(Path(args.build_dir), args.fmi, args.native)
    length = {} if args.stop_time is None else {"stop_time": args.stop_time}
    for model, folder in export_crosscheck(args.dir, fmus, fmi=args.fmi, **length).items():
        print(f"{model}: {folder}")
    return OK


def _cmd_validate(args: argparse.Namespace) -> int:
    from ..analysis.builtin import built_in_fmus
    from ..analysis.interop import export_scenario_ssp, validate

    build_dir = Path(args.build_dir)
    fmus = [Path(f) for f in args.fmus] if args.fmus else []
    ssps = [Path(f) for f in args.ssp] if args.ssp else []
    if not args.fmus and not args.ssp:  # nothing named: our FMUs (built when stale) and the SSP of them
        fmus = list(built_in_fmus(build_dir, args.fmi, args.native).values())
        ssps = [export_scenario_ssp(None, build_dir, fmi=args.fmi, native=args.native)]
    n_problems = 0
    for path, problems in validate(fmus, ssps):
        print(f"{path}: {'ok' if not problems else f'{len(problems)} problem(s)'}")
        for p in problems:
            print(f"  {p}")
        n_problems += len(problems)
    return OK if n_problems == 0 else ERROR


def _add_build(sub) -> None:
    p = sub.add_parser(
        "build",
        help="build BallPlatePlant.fmu and TimeStateController.fmu (only when stale)",
        description="Build both FMUs with pythonfmu, bundling what runs inside them (ballplate.model "
        "and the adapter base). By default they are self-contained: each carries its "
        "Python runtime and needs no Python on the host (x86_64 Linux with the glibc "
        "named in its documentation/externalDependencies.txt). An FMU is rebuilt only "
        "when what goes into it changed; other commands keep the kind that is built.",
    )
    add_build_dir(p, "--dest")  # --dest: the older spelling
    add_fmi(p)
    p.add_argument("--force", action="store_true", help="rebuild even when up to date")
    p.add_argument(
        "--host-python",
        action="store_true",
        help="make FMUs that run in a Python 3.11+ of the host instead (smaller; needsExecutionTool=true); "
        "also what the build makes, with a warning, when its Python has no shared libpython",
    )
    p.add_argument(
        "--native",
        action="store_true",
        help="build the native FMUs instead (the model in C, no Python): BUILD_DIR/native/MODEL.fmu (--fmi 3: "
        "BUILD_DIR/native/fmi3/MODEL.fmu), of each model whose C adapter exists; needs the ziglang package (or "
        "BALLPLATE_CC)",
    )
    p.set_defaults(func=_cmd_build)


def _add_export_ssp(sub) -> None:
    p = sub.add_parser(
        "export-ssp",
        help="write an SSP 1.0 package of the coupled system (both FMUs inside)",
        description="Write SystemStructure.ssd (components, connectors with units, connections, "
        "the scenario's start values, default experiment with the step) and both FMUs "
        "into one .ssp, for SSP importers such as libcosim and fmpy.ssp (these step "
        "Jacobi-style; the controller detects that its command acts one step late).",
    )
    p.add_argument("scenario", nargs="?", type=input_file, help="scenario TOML file (default: the built-in paper case)")
    p.add_argument(
        "--out",
        type=output_file(".ssp"),
        help="SSP file (default beside the FMUs, BUILD_DIR/ or "
        "BUILD_DIR/fmi3/ with --fmi 3: BallPlate.ssp for the paper case, NAME.ssp for a scenario file "
        "NAME.toml; with --native BUILD_DIR/native/)",
    )
    add_fmi(p)
    add_native(p)
    add_build_dir(p)
    p.set_defaults(func=_cmd_export_ssp)


def _add_export_crosscheck(sub) -> None:
    p = sub.add_parser(
        "export-crosscheck",
        help="write FMI cross-check artefacts (_in.csv, _ref.csv, _ref.opt) per FMU",
        description="Write DIR/fmus/{2.0|3.0}/cs/{platform}/ballplate/{version}/{Model}/ with "
        "{Model}.fmu, {Model}_in.csv, {Model}_ref.csv, {Model}_ref.opt and ReadMe.md for "
        "both FMUs, per the FMI cross-check rules (every file but the FMU under 1 MB; "
        "python -m fmpy.cross_check.validate_vendor_repo DIR finds no problem). The "
        "signals come from the paper case run by the library at the FMUs' step of 1 ms; "
        "the references hold a row every 10 ms or more, at most 1000.",
    )
    p.add_argument("dir", type=output_folder, help="output folder")
    add_fmi(p)
    p.add_argument(
        "--stop-time",
        type=number(0, 1000, unit="s"),
        default=None,
        help="length of the signals, s (default 12: the paper case settles at 9.524 s)",
    )
    add_native(p)
    add_build_dir(p)
    p.set_defaults(func=_cmd_export_crosscheck)


def _add_validate(sub) -> None:
    p = sub.add_parser(
        "validate",
        help="run fmpy's validation on the FMUs and the SSP schema check on the SSP",
        description="Validate FMUs with fmpy.validation.validate_fmu and SSPs against the SSP 1.0 "
        "schema (fmpy.ssp); print every problem. Default: both built-in FMUs and "
        "BUILD_DIR/BallPlate.ssp (written first from those FMUs). Exit 1 if any problem.",
    )
    p.add_argument("--fmu", dest="fmus", action="append", type=input_file, help="an FMU to validate (repeatable)")
    p.add_argument("--ssp", action="append", type=input_file, help="an SSP to validate (repeatable)")
    add_fmi(p)
    add_native(p)
    add_build_dir(p)
    p.set_defaults(func=_cmd_validate)

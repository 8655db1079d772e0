"""``wheelrail export-ssp SCENARIO --out FILE.ssp``: write a scenario as an SSP 1.0 archive
(:mod:`wheelrail.io.ssp`).  ``wheelrail run FILE.ssp`` reads one back."""
from __future__ import annotations

import argparse
from typing import Callable


def register(subparsers: argparse._SubParsersAction) -> dict[str, Callable[[argparse.Namespace], int]]:
    """Add ``export-ssp``; the handler by command name."""
    from ..model.choices import FmiVersion, FmuKind

    p = subparsers.add_parser(
        "export-ssp",
        help="write an SSP 1.0 archive: both FMUs, their connections, the scenario's parameters",
        description="Write SCENARIO as an SSP 1.0 archive (SystemStructure.ssd, resources/Track.fmu, "
        "resources/Vehicle.fmu) that libcosim and `wheelrail run FILE.ssp` read.",
    )
    p.add_argument("scenario", help="built-in name, TOML file or .ssp file")
    p.add_argument("--out", required=True, help="the .ssp file to write")
    p.add_argument("--fmu-dir", default=None, help="folder holding Track.fmu and Vehicle.fmu (default: build/cache)")
    p.add_argument("--fmus", choices=[k.value for k in FmuKind], default=FmuKind.PYTHON.value,
                   help="the kind of FMUs in the archive: python (pythonfmu) or standalone (C99, no Python at run "
                        "time); default %(default)s")
    p.add_argument("--fmi", choices=[k.value for k in FmiVersion], default=None,
                   help="the standalone FMUs' FMI version (default: the scenario's `fmi`, 2); SSP 1.0 cannot connect "
                        "FMI 3.0 arrays, so 3 is refused for FMUs whose per-contact variables are arrays")
    return {"export-ssp": _cmd_export_ssp}


def _cmd_export_ssp(args: argparse.Namespace) -> int:
    from ..io.destinations import check_output_file
    from ..io.resolve import load_scenario
    from ..io.ssp import export_ssp

    out = check_output_file(args.out, suffix=".ssp")
    scenario = load_scenario(args.scenario)
    if args.fmi is not None:
        scenario = scenario.replace(fmi=args.fmi, fmus=args.fmus)
    path = export_ssp(scenario, out, args.fmu_dir, args.fmus)
    print(path)
    return 0

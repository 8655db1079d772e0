"""``wheelrail build --standalone SCENARIO [--fmi 2|3] [--out DIR]``: the standalone (C) Track.fmu,
Vehicle.fmu and WheelRail.fmu of a scenario, FMI 2.0 or 3.0 (default: the scenario's ``fmi``)
(Track.fmu alone for one with another tool's `vehicle_fmu`; :mod:`fmu_src.standalone_build`,
:mod:`fmu_src.standalone_coupled`; docs/fmus.md, "Standalone FMUs (C)")."""
from __future__ import annotations

import argparse


def build_standalone(args: argparse.Namespace) -> int:
    from fmu_src.standalone_build import build_standalone_fmus
    from fmu_src.standalone_coupled import build_standalone_wheelrail

    from ..errors import ScenarioError
    from ..io.destinations import check_output_folder
    from ..io.resolve import load_scenario

    for flag, value in (("--masses", args.masses), ("--vehicle", args.vehicle), ("--contacts", args.contacts),
                        ("--coupled", args.coupled)):
        if value is not None:
            raise ScenarioError(f"{flag} does not apply to --standalone (its scenario sets the vehicle and contacts)")
    scenario = load_scenario(args.standalone)
    fmi = args.fmi if getattr(args, "fmi", None) is not None else scenario.run.fmi
    out = check_output_folder(args.out)
    paths = build_standalone_fmus(scenario, out, fmi)
    if not scenario.vehicle.vehicle_fmu:  # WheelRail.fmu carries wheelrail's own vehicle
        paths = (*paths, build_standalone_wheelrail(scenario, out / "WheelRail.fmu", fmi))
    for path in paths:
        print(path)
    return 0  # success: EXIT_OK of wheelrail.cli.main (not imported: cli.commands imports this module)

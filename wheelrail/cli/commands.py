"""``wheelrail build | list | run``."""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Callable

from .options import integer_at_least, positive_float

EXIT_OK = 0
#: When the command began (this module loads before the arguments are parsed): the origin of
#: the total wait that ``run`` reports.
COMMAND_START = time.perf_counter()


def register(sub) -> dict[str, Callable[[argparse.Namespace], int]]:  # noqa: ANN001
    """Add ``build``, ``list`` and ``run``; the handler by command name."""
    from ..model.choices import Backend, FmiVersion, FmuKind
    from ..model.fmu_variables import MAX_CHAIN_MASSES, MAX_CONTACTS

    b = sub.add_parser("build", help="build Track.fmu and Vehicle.fmu, or WheelRail.fmu (--coupled)")
    b.add_argument("--out", default=".", help="output folder (default: .)")
    b.add_argument("--masses", type=integer_at_least("--masses", 1, MAX_CHAIN_MASSES), default=None,
                   help=f"number of vehicle masses N (1..{MAX_CHAIN_MASSES}, default 3)")
    b.add_argument("--vehicle", metavar="FILE.toml", default=None,
                   help="Vehicle.fmu of this general linear vehicle (docs/vehicles.md) instead of the chain")
    b.add_argument("--contacts", type=integer_at_least("--contacts", 1, MAX_CONTACTS), default=None,
                   help=f"wheel-rail contacts of Track.fmu (1..{MAX_CONTACTS}; default: the vehicle's wheels, 1 for "
                        "the chain); without --vehicle and above 1, Track.fmu alone (for a vehicle of another tool)")
    b.add_argument("--coupled", nargs="?", const="paper-fig8c", default=None, metavar="SCENARIO",
                   help="build WheelRail.fmu, track and vehicle coupled inside one FMU, "
                        "parameter defaults from SCENARIO (default paper-fig8c)")

    b.add_argument("--standalone", default=None, metavar="SCENARIO",
                   help="build the standalone (C, no Python at run time) Track.fmu and Vehicle.fmu of SCENARIO")
    b.add_argument("--fmi", choices=[v.value for v in FmiVersion], default=None,
                   help="with --standalone: the FMUs' FMI version, 2 or 3 (default: the scenario's `fmi`, 2)")

    sub.add_parser("list", help="list the built-in scenarios")

    r = sub.add_parser("run", help="run a scenario (built-in name, TOML file or SSP)")
    r.add_argument("scenario")
    r.add_argument("--out", default=None, help="output folder (default: out/SCENARIO)")
    r.add_argument("--backend", choices=[b.value for b in Backend], default=None,
                   help="fmu (Track.fmu and Vehicle.fmu), direct (the same physics in-process) or batch "
                        "(the lockstep engine, one case; the same numbers as direct)")
    r.add_argument("--coupling", choices=("iterate", "loop-solve"), default=None)
    r.add_argument("--step", type=positive_float("--step"), default=None, help="communication step [s]")
    r.add_argument("--tend", type=positive_float("--tend"), default=None, help="end time [s]")
    r.add_argument("--fmu-dir", default=None,
                   help="folder holding Track.fmu and Vehicle.fmu (checked against the scenario)")
    r.add_argument("--fmus", choices=[k.value for k in FmuKind], default=None,
                   help="the kind of FMU of the fmu backend (default: the scenario's `fmus`, auto: the kind "
                        "in --fmu-dir, else standalone where a C compiler is, else python)")
    r.add_argument("--fmi", choices=[v.value for v in FmiVersion], default=None,
                   help="the standalone FMUs' FMI version, 2.0 or 3.0 (3: the standalone FMUs; default: the "
                        "scenario's `fmi`, 2)")
    r.add_argument("--no-plot", action="store_true", help="skip plot.png")
    r.add_argument("--estimate-coupling-error", nargs="?", type=positive_float("--estimate-coupling-error"), const=0.0,
                   default=None, metavar="TARGET",
                   help="run again at half the step and estimate the coupling error in w0_bar and P/P0 (Richardson), "
                        "naming the step for TARGET (default: the accuracy target 1e-3, docs/accuracy.md)")
    return {"build": _cmd_build, "list": _cmd_list, "run": _cmd_run}


def _cmd_build(args: argparse.Namespace) -> int:
    from fmu_src.build import build_coupled_fmu, build_fmus, build_track_fmu

    from ..errors import ScenarioError
    from ..io.destinations import check_output_folder
    from ..io.resolve import load_scenario
    from ..io.scenario_files import load_vehicle_toml, replaced

    if args.standalone is not None:
        from .standalone import build_standalone

        return build_standalone(args)
    if args.fmi is not None:
        raise ScenarioError("--fmi applies to --standalone only (the Python FMUs are FMI 2.0)")
    if args.masses is not None and (args.vehicle or args.coupled):
        raise ScenarioError("--masses applies to the chain only, not to --vehicle or --coupled")
    if args.contacts is not None and args.coupled is not None:
        raise ScenarioError("--contacts applies to Track.fmu, not to --coupled (its scenario's vehicle sets them)")
    out = check_output_folder(args.out)
    if args.coupled is not None:
        scenario = load_scenario(args.coupled)
        if args.vehicle:
            scenario = replaced(scenario, vehicle_file=args.vehicle)
        print(build_coupled_fmu(scenario, out))
        return EXIT_OK
    spec = load_vehicle_toml(args.vehicle) if args.vehicle else None
    if spec is not None and args.contacts not in (None, spec.n_contacts):
        raise ScenarioError(f"--contacts {args.contacts} does not match the vehicle file, which has "
                            f"{spec.n_contacts} wheel(s) in contact")
    if spec is None and (args.contacts or 1) > 1:
        if args.masses is not None:
            raise ScenarioError("--masses builds the chain's Vehicle.fmu, which has one wheel: not with --contacts > 1")
        print(build_track_fmu(Path(out) / "Track.fmu", args.contacts))
        return EXIT_OK
    for path in build_fmus(out, n_masses=args.masses or 3, vehicle=spec):
        print(path)
    return EXIT_OK


def _cmd_list(args: argparse.Namespace) -> int:
    from ..io.scenario_files import builtin, builtin_names

    for name in builtin_names():
        print(f"{name:28s} {builtin(name).description}")
    return EXIT_OK


def _cmd_run(args: argparse.Namespace) -> int:
    from ..cosim.master import step_count
    from ..errors import ScenarioError
    from ..io.destinations import check_output_folder
    from ..io.progress import progress_bar
    from ..io.resolve import load_scenario
    from ..io.results import default_out_dir, write_run
    from ..model.choices import FmiVersion, FmuKind
    from ..run import run_scenario

    started = COMMAND_START
    scenario = load_scenario(args.scenario)
    changes = {
        k: v
        for k, v in (("backend", args.backend), ("coupling", args.coupling), ("step", args.step), ("tend", args.tend),
                     ("fmus", args.fmus), ("fmi", args.fmi))
        if v is not None
    }
    if args.fmi == FmiVersion.FMI3.value and (args.fmus or scenario.run.fmus.value) == FmuKind.PYTHON.value:
        raise ScenarioError("--fmi 3 needs --fmus standalone (the Python FMUs are FMI 2.0)", key="fmi")
    if changes:
        scenario = scenario.replace(**changes)
    out = check_output_folder(Path(args.out) if args.out else default_out_dir(scenario))
    resolved = time.perf_counter()
    n_steps = step_count(0.0, scenario.run.tend, scenario.run.step)
    with progress_bar(n_steps, scenario.name) as bar:
        run = run_scenario(scenario, fmu_dir=args.fmu_dir, progress=bar)
    ran = time.perf_counter()
    wall = run.result.wall_s
    timings = {"resolve_s": resolved - started, "setup_s": ran - resolved - wall, "simulate_s": wall}
    estimate = None
    if args.estimate_coupling_error is not None:  # 0.0: the default target
        from ..run.coupling_error import estimate_coupling_error

        with progress_bar(2 * n_steps, f"{scenario.name}: the run at half the step") as bar:
            estimate = estimate_coupling_error(run, args.estimate_coupling_error or None, args.fmu_dir, bar)
        timings["estimate_s"] = time.perf_counter() - ran
    with progress_bar(n_steps, f"{scenario.name}: rail gauges", enabled=bool(scenario.run.x_obs)) as bar:
        summ = write_run(out, run.scenario, run.result, plot=not args.no_plot, notes=run.notes, timings=timings,
                         started=started, progress=bar,
                         coupling_error=None if estimate is None else estimate.to_dict())
    keys = ("w0_bar_max", "P_max", "contact_loss", "iterations_mean", "steps", "wall_s")
    print(json.dumps({k: summ[k] for k in keys}))
    if estimate is not None:
        print(estimate.line())
    t = summ["timings"]
    print(f"wrote {out}/timeseries.csv, summary.json" + ("" if args.no_plot else ", plot.png")
          + f" in {t['total_s']:.2f} s: set-up {t['resolve_s'] + t['setup_s']:.2f}, "
          f"simulation {t['simulate_s']:.2f}, gauges {t['postprocess_s']:.2f}, writing {t['write_s']:.2f}")
    return EXIT_OK

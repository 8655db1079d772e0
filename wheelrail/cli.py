"""Command line: ``wheelrail build | list | run``.

A thin layer over the Python API: parse into a scenario, call one function, map errors
to exit codes (2 for bad input, with a one-line message and no traceback).
"""
from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Sequence

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2

#: Modules adding sub-commands: each has ``register(subparsers) -> {name: handler}``,
#: a handler taking the parsed arguments and returning an exit code.
COMMAND_MODULES: tuple[str, ...] = ("wheelrail.sweep_cli", "wheelrail.ssp_cli", "wheelrail.report_cli")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(EXIT_USAGE, f"wheelrail: error: {message}\n")


def _positive_float(name: str):
    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number > 0, got {text!r}") from None
        if not x > 0:
            raise argparse.ArgumentTypeError(f"{name} must be > 0, got {text!r}")
        return x

    return parse


def positive_int(name: str):
    """An argparse type: an integer >= 1, the error naming the option ``name``."""

    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer >= 1, got {text!r}") from None
        if n < 1:
            raise argparse.ArgumentTypeError(f"{name} must be an integer >= 1, got {text!r}")
        return n

    return parse


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="wheelrail", description="FMI co-simulation of railway vehicle-track interaction")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    b = sub.add_parser("build", help="build Track.fmu and Vehicle.fmu, or WheelRail.fmu (--coupled)")
    b.add_argument("--out", default=".", help="output folder (default: .)")
    b.add_argument("--masses", type=positive_int("--masses"), default=None, help="number of vehicle masses N (default 3)")
    b.add_argument("--vehicle", metavar="FILE.toml", default=None,
                   help="Vehicle.fmu of this general linear vehicle (docs/vehicles.md) instead of the chain")
    b.add_argument("--coupled", nargs="?", const="paper-fig8c", default=None, metavar="SCENARIO",
                   help="build WheelRail.fmu, track and vehicle coupled inside one FMU, "
                        "parameter defaults from SCENARIO (default paper-fig8c)")

    sub.add_parser("list", help="list the built-in scenarios")

    r = sub.add_parser("run", help="run a scenario (built-in name or TOML file)")
    r.add_argument("scenario")
    r.add_argument("--out", default=None, help="output folder (default: out/SCENARIO)")
    r.add_argument("--backend", choices=("fmu", "direct"), default=None)
    r.add_argument("--coupling", choices=("iterate", "loop-solve"), default=None)
    r.add_argument("--step", type=_positive_float("--step"), default=None, help="communication step [s]")
    r.add_argument("--tend", type=_positive_float("--tend"), default=None, help="end time [s]")
    r.add_argument("--fmu-dir", default=None, help="folder holding Track.fmu and Vehicle.fmu")
    r.add_argument("--no-plot", action="store_true", help="skip plot.png")
    return p


def _extra_commands(sub) -> dict:  # noqa: ANN001
    import importlib

    handlers: dict = {}
    for mod in COMMAND_MODULES:
        handlers.update(importlib.import_module(mod).register(sub))
    return handlers


def _cmd_build(args: argparse.Namespace) -> int:
    from fmu_src.build import build_coupled_fmu, build_fmus

    if args.masses is not None and (args.vehicle or args.coupled):
        raise ValueError("--masses applies to the chain only, not to --vehicle or --coupled")
    if args.coupled is not None:
        from .scenario import resolve

        scenario = resolve(args.coupled)
        if args.vehicle:
            scenario = scenario.replace(vehicle_file=args.vehicle)
        print(build_coupled_fmu(scenario, Path(args.out)))
        return EXIT_OK
    spec = None
    if args.vehicle:
        from .vehicle_file import load_vehicle_toml

        spec = load_vehicle_toml(args.vehicle).to_config()
    track, vehicle = build_fmus(Path(args.out), n_masses=args.masses or 3, vehicle=spec)
    print(track)
    print(vehicle)
    return EXIT_OK


def _cmd_list(args: argparse.Namespace) -> int:
    from .scenario import builtin, builtin_names

    for name in builtin_names():
        print(f"{name:28s} {builtin(name).description}")
    return EXIT_OK


def _cmd_run(args: argparse.Namespace) -> int:
    import json

    from .output import write_run
    from .progress import progress_bar
    from .runner import run_scenario
    from .scenario import resolve

    scenario = resolve(args.scenario)
    changes = {
        k: v
        for k, v in (
            ("backend", args.backend),
            ("coupling", args.coupling),
            ("step", args.step),
            ("tend", args.tend),
        )
        if v is not None
    }
    if changes:
        scenario = scenario.replace(**changes)
    out = Path(args.out) if args.out else Path("out") / scenario.name
    from .master import step_count

    with progress_bar(step_count(0.0, scenario.tend, scenario.step), scenario.name) as bar:
        run = run_scenario(scenario, fmu_dir=args.fmu_dir, progress=bar)
    summ = write_run(out, scenario, run.result, plot=not args.no_plot)
    keys = ("w0_bar_max", "P_max", "contact_loss", "iterations_mean", "steps", "wall_s")
    print(json.dumps({k: summ[k] for k in keys}))
    print(f"wrote {out}/timeseries.csv, summary.json" + ("" if args.no_plot else ", plot.png"))
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    extra = _extra_commands(sub)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    commands = {"build": _cmd_build, "list": _cmd_list, "run": _cmd_run, **extra}
    from .coupling.schemes import ConvergenceError

    try:
        return commands[args.command](args)
    except ValueError as exc:
        print(f"wheelrail: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except ConvergenceError as exc:
        print(f"wheelrail: error: {exc}", file=sys.stderr)
        return EXIT_FAIL
    except KeyboardInterrupt:
        print("wheelrail: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # FMU failures and the like: one line, not a traceback
        if args.verbose:
            raise
        print(f"wheelrail: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_FAIL


if __name__ == "__main__":
    sys.exit(main())

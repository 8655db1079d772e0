"""``wheelrail receptance SCENARIO --s S [S ...]``: the stationary point receptance alpha(f; s)
of the scenario's track (wheelrail.io.receptance)."""
from __future__ import annotations

import argparse
from typing import Callable

EXIT_OK = 0


def register(sub) -> dict[str, Callable[[argparse.Namespace], int]]:  # noqa: ANN001
    from ..io.receptance import F_MAX, F_MIN, POINTS

    r = sub.add_parser("receptance", help="stationary point receptance alpha(f; s) of the scenario's track "
                                          "(writes receptance.csv and receptance.png)")
    r.add_argument("scenario", metavar="SCENARIO", help="a built-in, a .toml scenario file or an .ssp")
    r.add_argument("--s", nargs="+", type=float, required=True, metavar="S",
                   help="load positions [m] past a sleeper (any s; the continuous tracks: the same at every s)")
    r.add_argument("--f-min", type=float, default=F_MIN, metavar="F",
                   help=f"lowest frequency [Hz] (default {F_MIN:g})")
    r.add_argument("--f-max", type=float, default=F_MAX, metavar="F",
                   help=f"highest frequency [Hz] (default {F_MAX:g})")
    r.add_argument("--points", type=int, default=POINTS, metavar="N", help=f"log-spaced points (default {POINTS})")
    r.add_argument("--out", required=True, metavar="DIR", help="output folder")
    return {"receptance": _cmd_receptance}


def _cmd_receptance(args: argparse.Namespace) -> int:
    from ..io.destinations import check_output_folder
    from ..io.receptance import frequencies, write_receptance
    from ..io.resolve import load_scenario

    scenario = load_scenario(args.scenario)
    frequencies(args.f_min, args.f_max, args.points)  # bad input refused before the folder is made
    out = check_output_folder(args.out)
    paths = write_receptance(out, scenario, args.s, args.f_min, args.f_max, args.points)
    print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK

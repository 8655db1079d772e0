"""``wheelrail stats DIR``: Monte Carlo statistics of a sweep (wheelrail.sweep.stats)."""
from __future__ import annotations

import argparse
from typing import Callable

EXIT_OK = 0


def register(sub) -> dict[str, Callable[[argparse.Namespace], int]]:  # noqa: ANN001
    s = sub.add_parser("stats", help="statistics over the realisations of a sweep: P_max/P0, min P/P0, "
                                     "probability of loss of contact (writes stats.csv, stats.md, exceedance.png)")
    s.add_argument("dir", metavar="DIR", help="a sweep's results folder")
    s.add_argument("--by", nargs="+", default=None, metavar="KEY",
                   help="group by these swept keys (default: every swept key but seed)")
    s.add_argument("--no-plot", action="store_true", help="skip exceedance.png")
    return {"stats": _cmd_stats}


def _cmd_stats(args: argparse.Namespace) -> int:
    from ..sweep.stats import sweep_stats, stats_table

    stats = sweep_stats(args.dir, args.by, plot=not args.no_plot)
    print(stats_table(stats), end="")
    return EXIT_OK

"""``wheelrail sweep`` and ``wheelrail plot-sweep``: a thin layer over wheelrail.sweep."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable

from .options import integer_at_least

EXIT_OK, EXIT_FAIL = 0, 1


def register(sub) -> dict[str, Callable[[argparse.Namespace], int]]:  # noqa: ANN001
    s = sub.add_parser("sweep", help="run a parameter study (SWEEP.toml) on Dask distributed; resumes")
    s.add_argument("sweep_file", metavar="SWEEP.toml")
    s.add_argument("--scheduler", default=None, metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    s.add_argument("--workers", type=integer_at_least("--workers", 1), default=None, metavar="N",
                   help="local worker processes (default: one per core)")
    s.add_argument("--out", default=None, metavar="DIR", help="results folder (default: out/sweep-NAME)")
    s.add_argument("--backend", choices=("fmu", "direct", "batch"), default=None,
                   help="override every case's backend (batch: compatible cases in lockstep, one task per batch)")
    s.add_argument("--batch-size", type=integer_at_least("--batch-size", 1), default=None, metavar="N",
                   help="--backend batch: cases per batch (default: chosen from memory and the workers)")
    s.add_argument("--device", choices=("cpu", "gpu"), default="cpu",
                   help="--backend batch: numpy on the CPU (default) or CuPy on a GPU")
    s.add_argument("--format", choices=("parquet", "csv"), default="parquet", help="results format (default parquet)")
    s.add_argument("--retries", type=integer_at_least("--retries", 0), default=2,
                   help="extra attempts per case (default 2)")
    s.add_argument("--fmu-dir", default=None, help="folder holding Track.fmu and Vehicle.fmu")
    s.add_argument("--retry-errors", action="store_true", help="run the cases recorded as errors again")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("plot-sweep", help="heat map of a metric over two keys of a sweep (PNG)")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--x", required=True, metavar="KEY")
    p.add_argument("--y", required=True, metavar="KEY")
    p.add_argument("--metric", required=True, metavar="NAME", help="e.g. P_max, contact_loss_s, w0_bar_max")
    p.add_argument("--agg", choices=("max", "min", "mean"), default="max",
                   help="several cases in one cell (default max)")
    p.add_argument("--where", action="append", default=[], metavar="KEY=VALUE",
                   help="only the rows with this value of a key (repeatable), e.g. --where e=0.00035")
    p.add_argument("--out", default=None, metavar="FILE.png", help="default: DIR/METRIC_X_Y.png")
    return {"sweep": _cmd_sweep, "plot-sweep": _cmd_plot_sweep}


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ..sweep.executor import quiet_dask
    from ..sweep.run import SweepOptions, StoreFormat, load_sweep, run_sweep

    from ..io.destinations import check_output_folder
    from ..io.results import safe_name

    spec = load_sweep(args.sweep_file)
    options = SweepOptions(
        out_dir=check_output_folder(Path(args.out) if args.out else Path("out") / f"sweep-{safe_name(spec.name)}"),
        fmt=StoreFormat(args.format),
        backend=args.backend,
        scheduler=args.scheduler,
        workers=args.workers,
        retries=args.retries,
        fmu_dir=args.fmu_dir,
        progress=not args.no_progress,
        retry_errors=args.retry_errors,
        batch_size=args.batch_size,
        device=args.device,
    )
    quiet_dask(getattr(args, "verbose", False))
    report = run_sweep(spec, options)  # Ctrl-C and SIGTERM: KeyboardInterrupt, exit 130
    print(report.line())
    if report.all_failed:
        print(f"wheelrail: error: every case run failed ({report.errors}); see the status and error columns "
              f"of {report.results}", file=sys.stderr)
        return EXIT_FAIL
    if report.errors:
        print(f"{report.errors} case(s) failed: see the status and error columns", file=sys.stderr)
    return EXIT_OK


def _cmd_plot_sweep(args: argparse.Namespace) -> int:
    from ..sweep.plot import parse_where, plot_sweep

    print(plot_sweep(args.dir, args.x, args.y, args.metric, args.out, args.agg, parse_where(args.where)))
    return EXIT_OK

"""``wheelrail report [--out DIR] [--quick] [--workers N]``: the paper-reproduction report.

Without ``--out`` it writes into a new folder in the working directory (:func:`new_report_folder`),
never into an existing one: an earlier report, or a checkout's tracked docs/paper, is never
overwritten unless ``--out`` names it.
"""
from __future__ import annotations

import argparse
import itertools
from pathlib import Path

from .options import positive_int

#: The folder a report goes to without --out, in the working directory; when it exists, the
#: first free of DEFAULT_OUT-2, DEFAULT_OUT-3, ...
DEFAULT_OUT = "wheelrail-report"


def register(subparsers) -> dict:  # noqa: ANN001
    p = subparsers.add_parser(
        "report",
        help="reproduce the paper's Figs. 5, 7, 8 with both track models; write the claims table",
    )
    p.add_argument("--out", default=None,
                   help=f"output folder (default: a new ./{DEFAULT_OUT}, or ./{DEFAULT_OUT}-2, ... if it exists; "
                        "`--out docs/paper` regenerates the checkout's copy)")
    p.add_argument("--quick", action="store_true", help="coarser steps (2e-4 s), every case")
    p.add_argument("--workers", type=positive_int("--workers"), default=2, help="worker processes (default 2)")
    return {"report": _cmd_report}


def new_report_folder(parent: Path) -> Path:
    """Create and return the first of ``parent/DEFAULT_OUT``, ``parent/DEFAULT_OUT-2``, ... that
    does not exist yet (``mkdir`` decides, so two reports started together get two folders)."""
    from ..errors import ScenarioError
    from ..io.destinations import check_output_folder

    check_output_folder(parent, "the working directory")
    for path in (parent / (DEFAULT_OUT if n == 1 else f"{DEFAULT_OUT}-{n}") for n in itertools.count(1)):
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue
        except OSError as exc:
            raise ScenarioError(f"cannot create the report folder {str(path)!r}: {exc.strerror}; pass --out") from None
    raise AssertionError("itertools.count does not end")


def _cmd_report(args: argparse.Namespace) -> int:
    from ..io.destinations import check_output_folder
    from ..report.generate import ReportConfig, generate_report
    from ..sweep.executor import quiet_dask

    quiet_dask(getattr(args, "verbose", False))
    if args.out is not None:
        out = check_output_folder(args.out)
        made = None
    else:
        out = made = new_report_folder(Path.cwd())
    try:
        claims = generate_report(ReportConfig(out, quick=args.quick, workers=args.workers))
    except BaseException:
        if made is not None and not any(made.iterdir()):  # nothing written: leave no empty folder behind
            made.rmdir()
        raise
    lost = {f"{t}/{d}": claims[t][d]["corrugation_contact_loss"]
            for t in ("quasi-static", "dynamic") for d in ("undamped", "damped")}
    print(f"contact lost on the corrugation: {lost}")
    wall = claims["settings"]["report_wall_s"]
    print(f"fig7c through the FMUs: {claims['fig7c_wall_s']:.1f} s; report: {wall:.0f} s")
    print(f"wrote {out}/paper-reproduction.md, claims.json and {len(claims['figures'])} figure files")
    return 0

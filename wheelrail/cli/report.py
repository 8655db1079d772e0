"""``wheelrail report [--out DIR] [--quick] [--workers N]``: the paper-reproduction report."""
from __future__ import annotations

import argparse


from .options import positive_int


def register(subparsers) -> dict:  # noqa: ANN001
    p = subparsers.add_parser(
        "report",
        help="reproduce the paper's Figs. 5, 7, 8 with both track models; write the claims table",
    )
    p.add_argument("--out", default="docs/paper", help="output folder (default: docs/paper)")
    p.add_argument("--quick", action="store_true", help="coarser steps (2e-4 s), every case")
    p.add_argument("--workers", type=positive_int("--workers"), default=2, help="worker processes (default 2)")
    return {"report": _cmd_report}


def _cmd_report(args: argparse.Namespace) -> int:
    from ..report.generate import ReportConfig, generate_report

    from ..io.destinations import check_output_folder
    from ..sweep.executor import quiet_dask

    quiet_dask(getattr(args, "verbose", False))

    out = check_output_folder(args.out)
    claims = generate_report(ReportConfig(out, quick=args.quick, workers=args.workers))
    lost = {f"{t}/{d}": claims[t][d]["corrugation_contact_loss"]
            for t in ("quasi-static", "dynamic") for d in ("undamped", "damped")}
    print(f"contact lost on the corrugation: {lost}")
    print(f"fig7c through the FMUs: {claims['fig7c_wall_s']:.1f} s; report: {claims['settings']['report_wall_s']:.0f} s")
    print(f"wrote {out}/paper-reproduction.md, claims.json and {len(claims['figures'])} figure files")
    return 0

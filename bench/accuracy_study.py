"""Accuracy of the coupled quasi-static model against the independent monolithic reference.

Prints, for each built-in and communication step, the max error of the normalised
deflections (w0_bar, w1_bar..w3_bar) over the run, and the observed order.

    python bench/accuracy_study.py [--steps 2e-4 1e-4 8e-5 5e-5]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from reference.monolithic import paper_case, reference_run  # noqa: E402

from wheelrail.run import run_scenario  # noqa: E402
from wheelrail.io.scenario_files import builtin  # noqa: E402


def error(name: str, h: float) -> float:
    s = builtin(f"paper-{name}").replace(step=h)
    res = run_scenario(s, backend="direct").result
    ref = reference_run(**{**paper_case(name), "t_end": float(res.t[-1])}, t_eval=res.t)
    ws = s.w_static
    errs = [np.max(np.abs(res.w0 - ref["w0"]))] + [np.max(np.abs(res.w[i] - ref["x"][i])) for i in range(3)]
    return float(max(errs) / ws)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=float, nargs="+", default=[2e-4, 1e-4, 8e-5, 5e-5])
    args = ap.parse_args()
    print("case    " + "".join(f"  h={h:<9.3g}" for h in args.steps) + "  order")
    for name in ("fig7a", "fig7b", "fig7c", "fig8a", "fig8b", "fig8c"):
        errs = [error(name, h) for h in args.steps]
        order = np.polyfit(np.log(args.steps), np.log(errs), 1)[0]
        print(f"{name:8s}" + "".join(f"  {e:<11.3e}" for e in errs) + f"  {order:.2f}")


if __name__ == "__main__":
    main()

"""The C vehicle FMU (tests/c_vehicle) against Track.fmu, converging to paper-fig8c (issue 15).

Compiles tests/c_vehicle/chain_vehicle.c with the system C compiler, runs paper-fig8c with it as
the scenario's vehicle_fmu through Track.fmu (`--backend fmu`, the FMU cache) at each step, and
prints the max |w0_bar - w0_bar_ref| over 0.6 s against the independent monolithic solve
(tests/reference/monolithic.py), the max error of the vehicle's three displacements, and the
observed order between successive steps.

    python bench/vehicle_fmu_convergence.py [--steps 8e-5 4e-5 2e-5 1e-5] [--backend fmu|direct]
"""
from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from reference.monolithic import paper_case, reference_run  # noqa: E402
from vehicle_fmu_support import C_VEHICLE_MAP, chain_vehicle_fmu, compile_chain_vehicle  # noqa: E402

from wheelrail.run import run_scenario  # noqa: E402
from wheelrail.io.scenario_files import builtin, replaced  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=float, nargs="+", default=[8e-5, 4e-5, 2e-5, 1e-5])
    ap.add_argument("--backend", default="fmu", choices=("fmu", "direct"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        fmu = chain_vehicle_fmu(compile_chain_vehicle(Path(tmp)), Path(tmp) / "Their.fmu")
        base = replaced(builtin("paper-fig8c"), vehicle_fmu=str(fmu), vehicle_fmu_map=C_VEHICLE_MAP,
                        vehicle_fmu_P0=98100.0)
        print(f"{'h [s]':>8}  {'w0_bar error':>12}  {'w1..3 error':>12}  {'order':>6}  {'iter/step':>9}  "
              f"{'wall [s]':>8}")
        previous = None
        for h in args.steps:
            s = base.replace(step=h)
            start = time.perf_counter()
            r = run_scenario(s, backend=args.backend).result
            wall = time.perf_counter() - start
            ref = reference_run(**paper_case("fig8c"), t_eval=r.t)
            e0 = float(np.max(np.abs(r.w0 - ref["w0"]))) / s.w_static
            ew = max(float(np.max(np.abs(r.w[i] - ref["x"][i]))) for i in range(3)) / s.w_static
            order = f"{math.log(previous[1] / e0) / math.log(previous[0] / h):6.3f}" if previous else f"{'':6}"
            print(f"{h:8.0e}  {e0:12.3e}  {ew:12.3e}  {order}  {r.iterations[1:].mean():9.2f}  {wall:8.1f}")
            previous = (h, e0)


if __name__ == "__main__":
    main()

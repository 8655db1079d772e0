"""A vehicle FMU that holds its rail input over a step against one that takes its rate (issue 23).

Compiles tests/c_vehicle/chain_vehicle.c with -DHONOUR_DERIVATIVES (its Hertz contact evaluated
at every RK4 stage on the linear input z_rail + (t' - t) dz_rail/dt) and packs it twice: without
canInterpolateInputs (the master gives no rate: the input is held) and with it (the master sets
the rate by fmi2SetRealInputDerivatives, wheelrail/host/input_derivatives.py).  Runs paper-fig8c
with each as the scenario's vehicle_fmu (held: loop-solve; interpolated: loop-solve, whose rate is
extrapolated, and iterate, whose rate goes to the step-end iterate), through Track.fmu
(`--backend fmu`) or in-process, and
prints at each step the max |w0_bar - w0_bar_ref| against the independent monolithic solve
(tests/reference/monolithic.py), the observed order, and the Richardson estimate of
--estimate-coupling-error (from the run at h/2) with the step it names for 1e-3.

With ``--fmi 3`` the vehicle is the FMI 3.0 one, tests/c_vehicle3/wheel_chains3.c built with
-DINTERMEDIATE_UPDATE (the rail height at each RK4 sub-step's midpoint from
fmi3IntermediateUpdateCallback, the contact at every stage), packed without and with
providesIntermediateUpdate and intermediateUpdate inputs.

    python bench/bench_held_inputs.py [--steps 8e-5 4e-5 2e-5] [--tend 0.6] [--backend fmu|direct] [--fmi 2|3]
"""
from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from reference.monolithic import paper_case, reference_run  # noqa: E402
import fmi3_vehicle_support as fmi3  # noqa: E402
from vehicle_fmu_support import C_VEHICLE_MAP, Variant, chain_vehicle_fmu, compile_chain_vehicle  # noqa: E402

from wheelrail.host.input_derivatives import HELD, INTERPOLATED  # noqa: E402
from wheelrail.io.scenario_files import builtin, replaced  # noqa: E402
from wheelrail.run import run_scenario  # noqa: E402
from wheelrail.run.coupling_error import estimate_coupling_error  # noqa: E402

P0 = 98100.0  # the paper's static load [N]


def vehicle_fmus(folder: Path, fmi: str) -> tuple[dict[str, Path], dict]:
    """The held and the interpolating vehicle FMU (one binary, packed twice), and their map."""
    if fmi == "3":
        lib = fmi3.compile_wheel_chains(folder, intermediate_update=True)
        return ({kind: fmi3.wheel_chains_fmu(lib, folder / f"{kind}.fmu",
                                              variant=fmi3.Variant(intermediate_update=kind == INTERPOLATED))
                 for kind in (HELD, INTERPOLATED)}, fmi3.vehicle_map())
    lib = compile_chain_vehicle(folder, honour_derivatives=True)
    return ({kind: chain_vehicle_fmu(lib, folder / f"{kind}.fmu", Variant(interpolate=kind == INTERPOLATED))
             for kind in (HELD, INTERPOLATED)}, C_VEHICLE_MAP)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=float, nargs="+", default=[8e-5, 4e-5, 2e-5])
    ap.add_argument("--tend", type=float, default=0.6)
    ap.add_argument("--backend", default="fmu", choices=("fmu", "direct"))
    ap.add_argument("--fmi", default="2", choices=("2", "3"), help="the vehicle FMU's FMI version")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        fmus, vmap = vehicle_fmus(Path(tmp), args.fmi)
        print(f"paper-fig8c over {args.tend} s, FMI {args.fmi}.0 vehicle, backend {args.backend}: max |w0_bar error| "
              "against the monolithic reference; the estimate from a run at h/2 and the step it names for 1e-3")
        print(f"{'inputs':>12}  {'coupling':>10}  {'h [s]':>8}  {'error':>10}  {'order':>6}  {'estimate':>10}  "
              f"{'step for 1e-3':>13}")
        for kind, coupling in ((HELD, "loop-solve"), (INTERPOLATED, "loop-solve"), (INTERPOLATED, "iterate")):
            base = replaced(builtin("paper-fig8c"), vehicle_fmu=str(fmus[kind]), vehicle_fmu_map=vmap, x_obs=[],
                            vehicle_file="", coupling=coupling, vehicle_fmu_P0=P0,
                            tend=args.tend, backend=args.backend)
            previous = None
            for h in args.steps:
                run = run_scenario(base.replace(step=h))
                ref = reference_run(**{**paper_case("fig8c"), "t_end": args.tend}, t_eval=run.result.t)
                error = float(np.max(np.abs(run.result.w0[0] / run.scenario.w_static - ref["w_bar"])))
                est = estimate_coupling_error(run)
                order = f"{math.log(previous[1] / error) / math.log(previous[0] / h):6.2f}" if previous else " " * 6
                print(f"{kind:>12}  {coupling:>10}  {h:8.0e}  {error:10.3e}  {order}  {est.w0_bar:10.3e}  "
                      f"{est.suggested_step:13.3g}")
                previous = (h, error)


if __name__ == "__main__":
    main()

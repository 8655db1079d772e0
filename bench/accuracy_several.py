"""Step study of the several-contact dynamic built-ins against the long finite beam.

    python bench/accuracy_several.py [--names two-wheel-fig8c-dynamic ...] [--steps 8e-5 4e-5 3.2e-5 2.5e-5]
                                     [--reference 2.5e-5 1.25e-5]

For each built-in: the finite beam of tests/reference/finite_beam_multi.py with the built-in's
vehicle (matrices, wheels, trailing distances), Richardson of the two ``--reference`` steps (the
default pair has an error of 2.0e-4 in P/P0; 1.25e-5 and 6.25e-6 s, ~4e-5, cost about 3x more),
then the package's direct backend at each ``--steps``: the max over wheels and time of
|P_i - P_i,ref|/P0 and |w0_i - w0_i,ref|/w_static, and the wall time.  docs/accuracy.md
("Several contacts on the dynamic track") reports it.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from reference.finite_beam_multi import MovingVehicle, corrugation, reference_run, richardson  # noqa: E402

from wheelrail.io.scenario_files import builtin  # noqa: E402
from wheelrail.run import run_scenario  # noqa: E402

NAMES = ("two-wheel-fig8c-dynamic", "bogie-fig8c-dynamic", "car-fig8c-dynamic")


def reference(s, steps: tuple[float, float]):
    """Richardson of the finite beam at the two steps [s], the scenario's vehicle from rest."""
    veh = s.vehicle.linear
    vehicle = MovingVehicle(veh.M, veh.C, veh.K, veh.G, tuple(veh.wheels), tuple(s.trailing))
    coarse, fine = (reference_run(s.track.params, s.track.v, vehicle, s.run.tend, dt, contact="hertz",
                                  C_H=s.contact.C_H, irregularity=corrugation(), initial="rest")[0] for dt in steps)
    return richardson(coarse, fine)


def errors(s, ref) -> tuple[float, float, float]:
    """(max |dP|/P0, max |dw0|/w_static, wall [s]) of the direct backend's run of ``s``."""
    start = time.perf_counter()
    run = run_scenario(s, backend="direct")
    wall = time.perf_counter() - start
    r, sc = run.result, run.scenario
    dP = max(np.max(np.abs(np.interp(r.t, ref.t, ref.P[i]) - r.P[i])) for i in range(r.P.shape[0])) / sc.P0
    dw = max(np.max(np.abs(np.interp(r.t, ref.t, ref.w0[i]) - r.w0[i])) for i in range(r.P.shape[0])) / sc.w_static
    return float(dP), float(dw), wall


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--names", nargs="+", default=list(NAMES))
    ap.add_argument("--steps", nargs="+", type=float, default=[8e-5, 4e-5, 3.2e-5, 2.5e-5])
    ap.add_argument("--reference", nargs=2, type=float, default=[2.5e-5, 1.25e-5])
    args = ap.parse_args(argv)
    print("| scenario | step [s] | max abs(P_i - ref)/P0 | max abs(w0_i - ref)/w_static | wall [s] |")
    print("|---|---|---|---|---|")
    for name in args.names:
        s = builtin(name).replace(x_obs=[])
        ref = reference(s, tuple(args.reference))
        for h in args.steps:
            dP, dw, wall = errors(s.replace(step=h), ref)
            mark = " (default)" if h == s.run.step else ""
            print(f"| {name} | {h:.3g}{mark} | {dP:.2e} | {dw:.2e} | {wall:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

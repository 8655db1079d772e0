"""Cost of the dynamic track (moving Green's function realised as a state-space model).

    python bench/bench_dynamic.py [--repeat 3]

Prints, measured side by side in one run (FMUs built once beforehand, not timed):
* paper-fig7c-dynamic vs paper-fig7c through the FMUs at the same step (target <= 2x);
* doubling the simulated time (0.6 s -> 1.2 s) of paper-fig7c-dynamic (target <= 2.2x);
* peak Python memory (tracemalloc) of direct runs of 0.3, 0.6 and 1.2 s, with the size of
  the output arrays subtracted: flat in the simulated time means O(1) state per step.
"""
from __future__ import annotations

import argparse
import tempfile
import tracemalloc

from fmu_src.build import build_fmus
from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import builtin


def best(scenario, backend, fmu_dir, repeat):
    return min(run_scenario(scenario, backend=backend, fmu_dir=fmu_dir).result.wall_s for _ in range(repeat))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    fmu_dir = tempfile.mkdtemp(prefix="wheelrail-bench-")
    build_fmus(fmu_dir, n_masses=3)
    qs, dyn = builtin("paper-fig7c"), builtin("paper-fig7c-dynamic")
    for coupling in ("iterate", "loop-solve"):
        t_qs = best(qs.replace(coupling=coupling), "fmu", fmu_dir, args.repeat)
        t_dyn = best(dyn.replace(coupling=coupling), "fmu", fmu_dir, args.repeat)
        t_dyn2 = best(dyn.replace(coupling=coupling, tend=1.2), "fmu", fmu_dir, args.repeat)
        print(f"[{coupling}] fig7c {t_qs:.2f} s, fig7c-dynamic {t_dyn:.2f} s: ratio {t_dyn / t_qs:.2f} (target <= 2)")
        print(f"[{coupling}] fig7c-dynamic 0.6 s {t_dyn:.2f} s, 1.2 s {t_dyn2:.2f} s: ratio {t_dyn2 / t_dyn:.2f} "
              f"(target <= 2.2)")
    print("peak memory of direct runs (tracemalloc) against the number of output points:")
    for tend in (0.3, 0.6, 1.2):
        tracemalloc.start()
        res = run_scenario(dyn.replace(tend=tend), backend="direct").result
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        print(f"  tend {tend:.1f} s: {len(res.t):6d} points, peak {peak / 1e6:6.2f} MB, "
              f"{peak / len(res.t):6.1f} B per point (the recorded outputs: t, w0, z, u_rail, P, w1..w3, "
              f"iterations, plus the master's record buffers)")
    from track_model.realisation import dynamic_response

    resp = dynamic_response(dyn.track.params, dyn.track.v)
    print(f"  track state: {resp.n_states} floats, independent of the simulated time")


if __name__ == "__main__":
    main()

"""Cost of several contacts (issue 12): bogie and car against the single wheel, through the FMUs.

    python bench/bench_multi_contact.py [--repeat 3] [--couplings loop-solve iterate]

Prints, measured side by side in one run (each scenario's FMUs built once beforehand, not
timed; one untimed warm-up run each, so the per-offset fits of the dynamic track are in the
process's cache and what is timed is the stepping; the timed runs interleaved, best of
``--repeat``):
* bogie-fig8c-dynamic / paper-fig8c-dynamic (target <= 2) and car-fig8c-dynamic (4 contacts,
  0.8 s) / paper-fig8c-dynamic per simulated second (target <= 4);
* the cost per step as the simulated time doubles (bogie 0.3 s -> 0.6 s; flat: ratio ~2);
* mean iterations per step of each, at the same tolerance;
* the one-off set-up: the dynamic track's rational fits per distinct offset, in a cold process.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from fmu_src.build import build_scenario_fmus
from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import builtin

COLD_FIT = """
import time
from track_model.multi_contact import dynamic_multi_response
from wheelrail.io.scenario_files import builtin
s = builtin({name!r})
t = time.perf_counter()
r = dynamic_multi_response(s.track.params, s.track.v, s.trailing)
print(f"{{time.perf_counter() - t:.1f}} s for {{len(set(round(c[2].xi, 9) for c in r.couplings))}} offsets, "
      f"{{r.n_states}} floats of state")
"""


def timed_interleaved(runs: dict[str, tuple], repeat: int) -> dict[str, tuple[float, float]]:
    """Best wall time [s] and mean iterations per step of each (scenario, fmu_dir), the runs
    interleaved ``repeat`` times so that a change of the machine's load hits them alike."""
    walls: dict[str, list[float]] = {name: [] for name in runs}
    iters: dict[str, float] = {}
    for _ in range(repeat):
        for name, (scenario, fmu_dir) in runs.items():
            res = run_scenario(scenario, backend="fmu", fmu_dir=fmu_dir).result
            walls[name].append(res.wall_s)
            iters[name] = float(np.mean(res.iterations[1:]))
    return {name: (min(walls[name]), iters[name]) for name in runs}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--couplings", nargs="+", default=["loop-solve", "iterate"])
    args = ap.parse_args()
    names = ("paper-fig8c-dynamic", "bogie-fig8c-dynamic", "car-fig8c-dynamic")
    dirs = {}
    for name in names:
        dirs[name] = tempfile.mkdtemp(prefix=f"wheelrail-bench-{name}-")
        build_scenario_fmus(builtin(name), dirs[name])
    for coupling in args.couplings:
        cases = {name: builtin(name).replace(coupling=coupling, x_obs=[]) for name in names}
        for name, s in cases.items():  # warm-up: fits into the cache, imports, page cache
            run_scenario(s.replace(tend=0.01), backend="fmu", fmu_dir=dirs[name])
        got = timed_interleaved({
            "single": (cases["paper-fig8c-dynamic"], dirs["paper-fig8c-dynamic"]),
            "bogie": (cases["bogie-fig8c-dynamic"], dirs["bogie-fig8c-dynamic"]),
            "car": (cases["car-fig8c-dynamic"], dirs["car-fig8c-dynamic"]),
            "half": (cases["bogie-fig8c-dynamic"].replace(tend=0.3), dirs["bogie-fig8c-dynamic"]),
        }, args.repeat)
        (single, single_it), (bogie, bogie_it), (car, car_it), (half, _) = (
            got["single"], got["bogie"], got["car"], got["half"])
        t_single, t_car = cases["paper-fig8c-dynamic"].run.tend, cases["car-fig8c-dynamic"].run.tend
        print(f"[{coupling}] paper-fig8c-dynamic {single:.2f} s ({single_it:.2f} iterations/step)")
        print(f"[{coupling}] bogie-fig8c-dynamic {bogie:.2f} s ({bogie_it:.2f}): ratio {bogie / single:.2f} "
              f"(target <= 2)")
        ratio = (car / t_car) / (single / t_single)
        print(f"[{coupling}] car-fig8c-dynamic {car:.2f} s for {t_car} s ({car_it:.2f}): ratio per simulated "
              f"second {ratio:.2f} (target <= 4)")
        print(f"[{coupling}] bogie 0.3 s {half:.2f} s, 0.6 s {bogie:.2f} s: ratio {bogie / half:.2f} "
              f"(flat cost per step: 2)")
    print("one-off set-up, the rational fits of the dynamic track per distinct offset (cold process):")
    for name in ("bogie-fig8c-dynamic", "car-fig8c-dynamic"):
        out = subprocess.run([sys.executable, "-c", COLD_FIT.format(name=name)], capture_output=True, text=True,
                             cwd=Path(__file__).resolve().parent.parent, check=True)
        print(f"  {name}: {out.stdout.strip()}")


if __name__ == "__main__":
    main()

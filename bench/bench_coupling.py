"""Wall time of paper-fig7c (and friends) through the FMUs and in-process, side by side,
and iterations per step for each interface update.

    python bench/bench_coupling.py [--repeat 3] [--cases paper-fig7c paper-fig8c]

Prints the best of --repeat runs; FMUs are built once beforehand (not timed).  Tests never
assert wall times; docs/performance.md reports what this prints.
"""
from __future__ import annotations

import argparse
import tempfile

from fmu_src.build import build_fmus
from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import builtin


def best_wall(scenario, backend: str, fmu_dir, repeat: int) -> tuple[float, float, int]:
    walls = []
    for _ in range(repeat):
        res = run_scenario(scenario, backend=backend, fmu_dir=fmu_dir).result
        walls.append(res.wall_s)
    return min(walls), float(res.iterations[1:].mean()), int(res.iterations[1:].max())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cases", nargs="+", default=["paper-fig7c", "paper-fig8c"])
    args = ap.parse_args()
    fmu_dir = tempfile.mkdtemp(prefix="wheelrail-bench-")
    build_fmus(fmu_dir, n_masses=3)
    print(f"{'case':22s} {'coupling':10s} {'update':8s} {'steps':>6s} {'fmu [s]':>8s} {'direct [s]':>10s} "
          f"{'fmu/direct':>10s} {'it mean':>8s} {'it max':>6s}")
    for name in args.cases:
        base = builtin(name)
        for coupling in ("iterate", "loop-solve"):
            for update in ("iqn-ils", "aitken"):
                s = base.replace(coupling=coupling, update=update)
                t_fmu, it_mean, it_max = best_wall(s, "fmu", fmu_dir, args.repeat)
                t_dir, _, _ = best_wall(s, "direct", None, args.repeat)
                steps = round(s.run.tend / s.run.step)
                print(f"{name:22s} {coupling:10s} {update:8s} {steps:6d} {t_fmu:8.2f} {t_dir:10.2f} "
                      f"{t_fmu / t_dir:10.2f} {it_mean:8.2f} {it_max:6d}")


if __name__ == "__main__":
    main()

"""Mean and max coupling iterations per step of the one-wheel and the several-wheel built-ins,
at the same tolerance (direct backend), with each wheel's force extremes.

    python bench/iterations_multi_contact.py

Reported in docs/several-wheels.md ("The master with several contacts").
"""
from __future__ import annotations

import numpy as np

from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import builtin

NAMES = ("paper-fig8c", "two-wheel-fig8c", "bogie-fig8c", "paper-fig8c-dynamic", "two-wheel-fig8c-dynamic",
         "bogie-fig8c-dynamic", "car-fig8c-dynamic")


def main() -> None:
    print(f"{'scenario':26s} {'mean':>5s} {'max':>4s}  P_max/P0 per wheel; min P/P0 after 0.05 s")
    for name in NAMES:
        s = builtin(name)
        r = run_scenario(s, backend="direct").result
        P = r.P  # one row per wheel
        late = r.t > 0.05
        print(f"{name:26s} {np.mean(r.iterations[1:]):5.2f} {int(r.iterations.max()):4d}  "
              f"{[round(float(p.max() / s.P0), 4) for p in P]}; {[round(float(p[late].min() / s.P0), 4) for p in P]}")


if __name__ == "__main__":
    main()

"""The sleeper-passing contact force over a bay at 30, 50 and 100 m/s (docs/discrete-track.md).

    python bench/plot_sleeper_passing.py [--out docs/figures/discrete/sleeper-passing.png]

Runs sleepers-wheel-v30, -v50, -v100 and -v50-eb (direct backend, their default settings) and
plots P/P0 over the wheel's position in its bay for the last two bays of each run (the steady
state), with the mean, the extremes and the peak-to-peak printed.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from wheelrail.io.scenario_files import builtin  # noqa: E402
from wheelrail.run import run_scenario  # noqa: E402

NAMES = ("sleepers-wheel-v30", "sleepers-wheel-v50", "sleepers-wheel-v100", "sleepers-wheel-v50-eb")
P_APPLIED = 100e3  # [N] the wheel's constant load (single_wheel_100kN.toml)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/figures/discrete/sleeper-passing.png")
    args = ap.parse_args(argv)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for name in NAMES:
        s = builtin(name)
        r = run_scenario(s, backend="direct").result
        d, v = s.track.sleeper_spacing, s.track.v
        x = s.track.bay_x0 + v * r.t  # wheel 1's position past the first sleeper [m]
        end = np.floor(x[-1] / d) * d  # the last sleeper passed
        last = (x >= end - 2 * d) & (x < end)  # the last two whole bays
        P = r.P[0][last] / P_APPLIED
        s_bay = np.mod(x[last], d) / d
        order = np.argsort(s_bay, kind="stable")
        ax.plot(s_bay[order], P[order], ".", ms=1.5, label=f"{name} ({v:g} m/s)")
        print(f"{name}: mean P/P0 {P.mean():.6f}, min {P.min():.4f}, max {P.max():.4f}, "
              f"peak-to-peak {100 * (P.max() - P.min()):.2f} %")
    ax.set_xlabel("position in the bay s/d (0: above a sleeper)")
    ax.set_ylabel("P / 100 kN")
    ax.set_title("Sleeper-passing contact force, steady state (last two bays)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, markerscale=6)
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

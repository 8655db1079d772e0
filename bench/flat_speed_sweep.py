"""Peak contact force of the wheel-flat-dynamic built-in against speed (issue 13).

    python bench/flat_speed_sweep.py [--out docs/figures/flat-speed-sweep.png]

For each speed the first passage of the flat (x0 = 5 m) is simulated on the dynamic track
(tend = (x0 + 1 m)/v), with the step refined where the default 8e-5 s would give fewer than
20 steps over the flat.  Prints the table of docs/wheel-flats.md and writes its plot.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from track_model.wheel_flat import WheelFlat, impact_threshold_speed
from wheelrail.atomic import atomic_write_bytes
from wheelrail.run import run_scenario
from wheelrail.io.results import contact_loss_intervals
from wheelrail.io.scenario_files import builtin

SPEEDS = (5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 80.0, 100.0, 120.0)


def case(v: float):
    base = builtin("wheel-flat-dynamic")
    step = min(base.run.step, base.irregularity.flat_length[0] / (20.0 * v))
    step = 1e-5 * math.floor(step / 1e-5) if step >= 1e-5 else step
    tend = step * math.ceil((base.irregularity.flat_x0[0] + 1.0) / v / step)
    s = base.replace(v=v, step=step, tend=tend)
    r = run_scenario(s, backend="direct").result
    late = r.t >= base.irregularity.flat_x0[0] / v - 1e-9
    (P,) = r.P  # one wheel
    loss = contact_loss_intervals(r.t, P)
    return s, float(P[late].max() / s.P0), float(P[late].min() / s.P0), sum(b - a for a, b in loss)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs/figures/flat-speed-sweep.png")
    args = ap.parse_args()
    base = builtin("wheel-flat-dynamic")
    irr = base.irregularity
    flat = WheelFlat(irr.flat_length[0], irr.wheel_radius, None, irr.flat_x0[0])
    vc = impact_threshold_speed(flat, base.P0, base.vehicle.m[0])
    print(f"flat L = {flat.length * 1e3:g} mm, d = {flat.depth * 1e3:.3f} mm, R = {flat.radius} m; rigid-rail "
          f"loss-of-contact speed of the wheel alone v_c = {vc:.2f} m/s "
          f"(P0/m1 = {base.P0 / base.vehicle.m[0]:.1f} m/s2)")
    print("| v [m/s] | step [s] | P_max/P0 | P_min/P0 | time off the rail [ms] |")
    print("|---|---|---|---|---|")
    rows = []
    for v in SPEEDS:
        s, pmax, pmin, off = case(v)
        rows.append((v, pmax, pmin, off))
        print(f"| {v:g} | {s.run.step:.3g} | {pmax:.3f} | {pmin:.3f} | {off * 1e3:.2f} |", flush=True)
    import matplotlib

    matplotlib.use("Agg")
    import io

    import matplotlib.pyplot as plt

    v, pmax, pmin, _ = (np.array(c) for c in zip(*rows))
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(v, pmax, "o-", label=r"$P_{max}/P_0$ (impact)")
    ax.plot(v, pmin, "s--", label=r"$P_{min}/P_0$ (0: loss of contact)")
    ax.axvline(vc, color="0.6", ls=":", label=f"rigid-rail $v_c$ = {vc:.1f} m/s")
    ax.set_xlabel("v [m/s]")
    ax.set_ylabel("contact force / static load")
    ax.set_title("wheel-flat-dynamic: 60 mm flat, R = 0.46 m, dynamic track, first passage", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    atomic_write_bytes(Path(args.out), buf.getvalue())
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

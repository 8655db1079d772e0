"""The discrete track's built-ins against the independent finite-element track: every target of
issue 22's "Accuracy and speed to reach" for the sleeper-passing steady state and the transient.

    python bench/bench_discrete_builtins.py [NAME ...] [--fe-step H] [--no-step-check] [--markdown]

Each built-in runs as shipped (``run_scenario(builtin(name), backend="direct")``: its vehicle
file single_wheel_100kN.toml or two_wheels_100kN.toml, its step 2e-5 s and duration, the ring
at its defaults: 200 bays, 48 elements per bay, modes to 60 kHz).  The reference is
tests/reference/discrete_fe_newmark.py with the same track parameters and the same 48 elements
per bay (the comparison checks the formulation, not the mesh): a 96 m beam, 24 m absorbing ends,
Newmark at H (default 1e-5 s), the same wheels; tests/discrete_builtin_support.py places them.
Unless --no-step-check, the FE also runs at H/2: the column "FE H/2 - H" is each measure between
the two FE runs, the size of the reference's own error (4/3 of it for a second-order error).

The steady state is the run's last 6 bays: P's mean against the applied 100 kN (target 1e-4 P),
the amplitudes of the harmonics at n v/d, n = 1..3 (1 %), max and min (0.3 % of P), the
peak-to-peak (3 % Timoshenko, 1 % Euler-Bernoulli); for sleepers-wheel-v50 and -v50-midspan the
transient over the first 0.06 s: P's extremes (0.2 % of P) and their times (0.2 ms).  One BLAS
thread; the FE takes about 1.1 ms a step at 48 elements (banded Cholesky once, one solve a step):
about 20 s a built-in at H and 40 s at H/2, 6 min in all (2.5 min with --no-step-check).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from threadpoolctl import threadpool_limits

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]  # this checkout's packages (not an installed copy), the helpers

from discrete_builtin_support import FE_STEP, NAMES, Check, checks, run_builtin, run_fe  # noqa: E402


def _value(c: Check, x: float) -> str:
    if c.unit == "s":
        return f"{x * 1e3:.2f} ms"
    return f"{x:.1f} N" if abs(x) >= 1.0 or x == 0.0 else f"{x:.3f} N"


def _measure(c: Check, x: float | None) -> str:
    if x is None:
        return ""
    if c.unit == "s":
        return f"{x * 1e3:+.2f} ms"
    return f"{x:+.1e}" + (" P" if c.unit == "P" else "")


def _target(c: Check) -> str:
    if c.unit == "s":
        return f"{c.target * 1e3:.1f} ms"
    return f"{c.target:.0e} P" if c.unit == "P" else f"{c.target:.0%}"


def table(rows: list[Check], markdown: bool) -> str:
    head = ("built-in", "wheel", "quantity", "model", "FE", "measured", "target", "met", "FE H/2 - H")
    body = [(c.name, str(c.wheel), c.quantity, _value(c, c.model), _value(c, c.fe), _measure(c, c.measured),
             _target(c), "yes" if c.met else "NO", _measure(c, c.fe_step)) for c in rows]
    if markdown:
        return "\n".join("| " + " | ".join(r) + " |" for r in [head, ("---",) * len(head), *body])
    widths = [max(len(r[i]) for r in [head, *body]) for i in range(len(head))]
    return "\n".join("  ".join(x.ljust(w) for x, w in zip(r, widths)) for r in [head, *body])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n\n".join(__doc__.split("\n\n")[2:]))
    ap.add_argument("names", nargs="*", metavar="NAME", help=f"built-ins (default: {', '.join(NAMES)})")
    ap.add_argument("--fe-step", type=float, default=FE_STEP, metavar="H", help="the FE's Newmark step [s]")
    ap.add_argument("--no-step-check", action="store_true", help="skip the FE run at H/2")
    ap.add_argument("--markdown", action="store_true", help="print the table in Markdown")
    args = ap.parse_args(argv)
    rows: list[Check] = []
    for name in args.names or NAMES:
        t0 = time.perf_counter()
        with threadpool_limits(1):
            s, model = run_builtin(name)
            t1 = time.perf_counter()
            fe = (run_fe(s, args.fe_step), args.fe_step)
            t2 = time.perf_counter()
            half = None if args.no_step_check else (run_fe(s, 0.5 * args.fe_step), 0.5 * args.fe_step)
        print(f"{name}: model {t1 - t0:.1f} s, FE {t2 - t1:.1f} s"
              + ("" if half is None else f", FE at H/2 {time.perf_counter() - t2:.1f} s"), flush=True)
        rows += checks(s, model, fe, half)
    print(table(rows, args.markdown))
    missed = [c for c in rows if not c.met]
    print(f"{len(rows) - len(missed)} of {len(rows)} targets met" + (":" if missed else ""))
    for c in missed:
        print(f"  not met: {c.name} wheel {c.wheel} {c.quantity}: {_measure(c, c.measured)} (target {_target(c)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

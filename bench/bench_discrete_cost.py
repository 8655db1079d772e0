"""The discrete track's cost per step, against the run's length and against the continuous track.

    python bench/bench_discrete_cost.py [--steps 1000] [--repeat 3]

The rail response alone (``advance`` with a constant force, one contact, 2e-5 s, 50 m/s), one
BLAS thread, best of ``--repeat``: the discrete track at its defaults (Timoshenko and
Euler-Bernoulli: the modes kept are printed) for ``--steps`` and twice as many steps (the
per-step cost must not grow with the run: issue 22, point 3), and the continuous dynamic
track's response (track_model.realisation) over the same steps; ratios side by side.  The ring
set-up is not timed.  Run on a quiet machine.
"""
from __future__ import annotations

import argparse
import time

from threadpoolctl import threadpool_limits

from track_model.discrete.modal import ring_modes
from track_model.discrete.moving import DiscreteMovingResponse
from track_model.discrete.params import DiscreteTrackParams, RailKind
from track_model.params import TrackParams
from track_model.realisation import dynamic_response

P0, H, V = 1.0e5, 2e-5, 50.0


def per_step(response, steps: int, repeat: int) -> float:
    """Best wall time per ``advance`` [s] over ``steps`` steps."""
    best = float("inf")
    for _ in range(repeat):
        r = response.initial(P0)
        start = time.perf_counter()
        for _ in range(steps):
            r = response.advance(r, P0, P0, H)
        best = min(best, (time.perf_counter() - start) / steps)
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    with threadpool_limits(limits=1, user_api="blas"):
        continuous = per_step(dynamic_response(TrackParams(), V, preload=True), args.steps, args.repeat)
        print(f"continuous dynamic track: {1e6 * continuous:.1f} us/step")
        for rail in (RailKind.TIMOSHENKO, RailKind.EULER_BERNOULLI):
            response = DiscreteMovingResponse(ring_modes(DiscreteTrackParams(rail=rail)), V, 0.0)
            short = per_step(response, args.steps, args.repeat)
            long_ = per_step(response, 2 * args.steps, args.repeat)
            print(f"discrete, {rail.value}: {response.n_states} states, {1e6 * short:.1f} us/step over "
                  f"{args.steps} steps, {1e6 * long_:.1f} over {2 * args.steps} (ratio {long_ / short:.2f}); "
                  f"{short / continuous:.1f}x the continuous track")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The discrete track's cost per step, against the run's length and against the continuous track.

    python bench/bench_discrete_cost.py [--steps 1000] [--repeat 3]

The rail response alone (``advance`` with a constant force, one contact, 2e-5 s, 50 m/s), one
BLAS thread, best of ``--repeat``: the discrete track at its defaults (Timoshenko and
Euler-Bernoulli: the modes kept are printed) for ``--steps`` and twice as many steps (the
per-step cost must not grow with the run: issue 22, point 3), and the continuous dynamic
track's response (track_model.realisation) over the same steps; ratios side by side.  The ring
set-up is not timed.  Then the whole coupled step (``--coupled``, the default): the built-ins
sleepers-wheel-v50 (Timoshenko) and sleepers-wheel-v50-eb against paper-fig8c-dynamic (the
continuous dynamic track, one wheel), each at its default step, in-process (direct backend) and
through the Python FMUs: the simulation's wall time (``wall_s``, without set-up) per step, best of
``--repeat`` runs of ``--tend`` s.  Run on a quiet machine.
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


COUPLED = ("sleepers-wheel-v50", "sleepers-wheel-v50-eb")
CONTINUOUS = "paper-fig8c-dynamic"


def coupled_per_step(name: str, backend: str, tend: float, repeat: int) -> float:
    """Best simulation wall time per step [s] of built-in ``name`` run to ``tend`` [s]."""
    from wheelrail import run_scenario
    from wheelrail.io.scenario_files import builtin

    s = builtin(name).replace(tend=tend)
    best = float("inf")
    for _ in range(repeat + 1):  # the first run builds / reads the caches
        result = run_scenario(s, backend=backend, fmus="python" if backend == "fmu" else None).result
        best = min(best, result.wall_s / (result.t.size - 1))
    return best


def coupled(tend: float, repeat: int) -> None:
    for backend in ("direct", "fmu"):
        base = coupled_per_step(CONTINUOUS, backend, tend, repeat)
        print(f"{backend}: {CONTINUOUS} {1e6 * base:.1f} us/step", end="")
        for name in COUPLED:
            cost = coupled_per_step(name, backend, tend, repeat)
            print(f"; {name} {1e6 * cost:.1f} us/step ({cost / base:.1f}x)", end="")
        print()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--tend", type=float, default=0.04, help="[s] the coupled runs' length")
    ap.add_argument("--no-coupled", action="store_true", help="the rail response alone")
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
        if not args.no_coupled:
            coupled(args.tend, args.repeat)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

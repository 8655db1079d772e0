"""The rail gauge's cost: ``track_model.observation.observe`` on a two-wheel history.

    python bench/bench_gauges.py [--steps 7500] [--repeat 3] [--h 8e-5]

A 0.6 s history at 8e-5 s (bogie-fig8c-dynamic's grid: two wheels 2.5 m apart at 100 m/s, a
gauge at 30 m, the default 2000 m ring of ~5000 modes), forces with a 100 Hz and a 789 Hz
part.  Times the best of ``--repeat`` of the numpy loop with BLAS held to one thread (as
wheelrail.io.gauges ran it before the compiled loop) and with BLAS's own thread count, and of
the compiled loop (wheelrail.io.ring_recurrence, as wheelrail.io.gauges runs it now), side by
side, and the largest difference between the two loops' w and M.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from threadpoolctl import threadpool_limits

from track_model.observation import RingGrid, observe
from track_model.params import TrackParams
from wheelrail.io.ring_recurrence import compiled_recurrence


def history(steps: int, h: float = 8e-5) -> tuple[np.ndarray, np.ndarray]:
    t = h * np.arange(steps + 1)
    shape = 1 + 0.1 * np.sin(2 * np.pi * 100 * t) + 0.05 * np.sin(2 * np.pi * 789 * t)
    return t, 98.1e3 * shape[:, None] * np.ones(2)


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=7500)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--h", type=float, default=8e-5, help="the step [s] (the several-contact built-ins: 3.2e-5)")
    args = ap.parse_args(argv)
    t, P = history(args.steps, args.h)
    compiled = compiled_recurrence()
    if compiled is None:
        raise SystemExit("the compiled loop is unavailable here (no C compiler?)")
    results = {}

    def run(recurrence=None):  # noqa: ANN001, ANN202
        return observe(TrackParams(), 100.0, [0.0, 2.5], t, P, [30.0], grid=RingGrid(), recurrence=recurrence)

    def one_thread(recurrence=None, key="numpy") -> None:  # noqa: ANN001
        with threadpool_limits(limits=1, user_api="blas"):
            results[key] = run(recurrence)

    single, default = best(one_thread, args.repeat), best(run, args.repeat)
    fast = best(lambda: one_thread(compiled, "compiled"), args.repeat)
    per = 1e6 / args.steps
    print(f"{args.steps} steps: numpy loop, one BLAS thread {single:.3f} s ({per * single:.0f} us/step), "
          f"BLAS's own threads {default:.3f} s ({per * default:.0f} us/step); compiled loop {fast:.3f} s "
          f"({per * fast:.0f} us/step); numpy one thread / compiled = {single / fast:.2f}")
    for name in ("w", "M"):
        ref, got = getattr(results["numpy"], name), getattr(results["compiled"], name)
        print(f"  {name}: largest difference {abs(got - ref).max() / abs(ref).max():.1e} of its largest value")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Where a coupling evaluation's time goes, single wheel against several (issue 12).

    python bench/evaluation_costs.py [SCENARIO ...]   # default: paper-fig8c-dynamic bogie-fig8c-dynamic

Runs each built-in with the direct backend once untimed (fits, factorisations), once timed,
then once more with a timer around each part of the coupling (the scheme's exchange of
track and vehicle, the convergence measure, the interface update and, for several wheels,
the vector safeguard and its track-model observation) and prints the mean cost per call.
The timers add about a microsecond per call; the first, untimed-by-part run is the total.
"""
from __future__ import annotations

import argparse
import functools
import time
from collections import defaultdict

import wheelrail.cosim.coupling.convergence as convergence
import wheelrail.cosim.coupling.predictors as predictors
import wheelrail.cosim.coupling.safeguards as safeguards
import wheelrail.cosim.coupling.schemes as schemes
import wheelrail.cosim.coupling.updates as updates
from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import builtin

PARTS = ((schemes.CouplingScheme, "_exchange", "exchange (track + vehicle)"),
         (convergence.ConvergenceMeasure, "measure", "convergence measure"),
         (updates.IQNILS, "update", "IQN-ILS update"),
         (safeguards.Bracketed, "update", "bracket (incl. IQN-ILS)"),
         (safeguards.Safeguarded, "update", "vector safeguard (incl. IQN-ILS)"),
         (safeguards.Safeguarded, "observe", "safeguard's track observation"),
         (predictors.PolynomialPredictor, "predict", "polynomial prediction"),
         (predictors.LinearPredictor, "predict", "linear prediction (incl. polynomial)"),
         (predictors.LinearPredictor, "remember", "linear predictor's remember (incl. fits)"))


def timed(totals: dict, counts: dict, cls: type, name: str, label: str) -> None:
    f = getattr(cls, name)

    @functools.wraps(f)
    def wrapper(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        start = time.perf_counter()
        try:
            return f(*args, **kwargs)
        finally:
            totals[label] += time.perf_counter() - start
            counts[label] += 1

    setattr(cls, name, wrapper)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", default=["paper-fig8c-dynamic", "bogie-fig8c-dynamic"])
    names = ap.parse_args().scenarios
    for name in names:
        s = builtin(name)
        run_scenario(s.replace(tend=20 * s.run.step), backend="direct")
        start = time.perf_counter()
        r = run_scenario(s, backend="direct").result
        total = time.perf_counter() - start
        evaluations = int(r.iterations.sum())
        print(f"{name}: {total:.2f} s for {evaluations} evaluations = {1e6 * total / evaluations:.0f} us each "
              f"({r.iterations[1:].mean():.2f} per step)")
    totals: dict = defaultdict(float)
    counts: dict = defaultdict(int)
    for cls, attr, label in PARTS:
        timed(totals, counts, cls, attr, label)
    for name in names:
        totals.clear()
        counts.clear()
        run_scenario(builtin(name), backend="direct")
        print(f"{name}, per call:")
        for label, seconds in totals.items():
            print(f"  {label:36s} {1e6 * seconds / counts[label]:7.1f} us  ({counts[label]} calls)")


if __name__ == "__main__":
    main()

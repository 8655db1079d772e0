"""First runs of the dynamic track with several contacts: the offset fits against the simulation.

    python bench/bench_fits.py [--speeds 10]

Prints, measured in one run (run it on a quiet machine; under load compare the ratios only):
* for bogie-fig8c-dynamic and car-fig8c-dynamic: the cold fit time (what a first run does
  before simulating: :func:`track_model.multi_contact.check_offsets` and every per-offset fit
  of :func:`track_model.multi_contact.dynamic_multi_response` through the package's
  :func:`wheelrail.model.fit_cache.cached_fit`, one BLAS thread, the in-process caches cleared,
  no disk cache), the warm simulation (``run_scenario(s, backend="direct")`` with
  the fits cached: its ``wall_s``) and their ratio (target <= 1);
* the fit share of a sweep of the car over ``--speeds`` speeds v = 60..105 m/s: cold fits at
  every speed against the same fits plus one warm simulation per speed (the 100 m/s one
  standing for all), target < 50 %.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from track_model import multi_contact, realisation
from wheelrail.run import run_scenario
from wheelrail.model.fit_cache import FIT_CACHE_ENV, cached_fit
from wheelrail.io.scenario_files import builtin

SCENARIOS = ("bogie-fig8c-dynamic", "car-fig8c-dynamic")


def cold_fits(scenario) -> tuple[float, int]:
    """Seconds to fit every offset of ``scenario`` from nothing, and the pole count."""
    for cached in (multi_contact.fit_offset_receptance, multi_contact._check_offsets,
                   multi_contact._offset_size, realisation.fit_receptance):
        cached.cache_clear()
    t0 = time.perf_counter()
    multi_contact.check_offsets(scenario.track.params, scenario.track.v, scenario.trailing, scenario.track.coupling_tol)
    response = multi_contact.dynamic_multi_response(  # the package's fit: cached_fit, one BLAS thread
        scenario.track.params, scenario.track.v, scenario.trailing, coupling_tol=scenario.track.coupling_tol,
        fit=cached_fit)
    return time.perf_counter() - t0, int(response.poles.size)


def warm_simulation(scenario) -> float:
    """wall_s of a direct run with the fits already made (one untimed run first)."""
    run_scenario(scenario, backend="direct")
    return run_scenario(scenario, backend="direct").result.wall_s


def main() -> None:
    os.environ[FIT_CACHE_ENV] = "off"  # cold: no fit from the disk cache
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", type=int, default=10, help="speeds of the car sweep")
    args = ap.parse_args()
    print(f"{'scenario':<22}{'cold fits [s]':>14}{'poles':>7}{'warm sim [s]':>14}{'fits/sim':>10}")
    sim = {}
    for name in SCENARIOS:
        s = builtin(name)
        fit_s, poles = cold_fits(s)
        sim[name] = warm_simulation(s)
        print(f"{name:<22}{fit_s:>14.2f}{poles:>7d}{sim[name]:>14.2f}{fit_s / sim[name]:>10.2f}", flush=True)
    car = builtin("car-fig8c-dynamic")
    total = 0.0
    for v in np.linspace(60.0, 105.0, args.speeds):
        fit_s, _ = cold_fits(car.replace(v=float(v)))
        total += fit_s
        print(f"  car sweep v = {v:5.1f} m/s: cold fits {fit_s:6.2f} s", flush=True)
    sweep_sim = args.speeds * sim["car-fig8c-dynamic"]
    print(f"car sweep, {args.speeds} speeds: fits {total:.1f} s, simulations ~{sweep_sim:.1f} s "
          f"({args.speeds} x the warm 100 m/s run): fit share {total / (total + sweep_sim):.0%}")


if __name__ == "__main__":
    main()

"""The coupling error of a run, estimated from one extra run at the half step (Richardson).

With an error C h^p in the communication step h, the runs at h and h/2 differ by
C h^p (1 - 2^-p), so the run at h is off by about (y_h - y_{h/2}) / (1 - 2^-p): twice the
difference for first order (a vehicle FMU that holds its input), 4/3 of it for second order
(inputs interpolated, or wheelrail's own vehicle: the converged coupling is the trapezoidal rule,
docs/accuracy.md).  The step for a target error is h (SAFETY target / e)^(1/p), shortened so
that tend is a whole number of steps.  The measures are those of docs/accuracy.md: the max over
the run of |w0_bar error| (w0 / w_static) and of |P error| / P0.
"""
from __future__ import annotations

import contextlib
import logging
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from ..cosim.master import SimulationResult
from ..model.scenario import Scenario
from .scenario import RunOutput, run_scenario

#: The project's accuracy target: max error of w0_bar over a run (docs/accuracy.md).
DEFAULT_TARGET = 1e-3
#: The suggested step aims at this fraction of the target.  Richardson with the nominal order is
#: only as good as the run is in its asymptotic range: a held-input FMU's error still grows
#: slower than h at 8e-5 s (observed order 0.85 over 0.05 s, 0.6 over 0.6 s, as its error
#: saturates), so the p = 1 estimate is low there by 1.1 to 1.2 x (tests/test_held_inputs.py,
#: bench/bench_held_inputs.py).
SAFETY = 0.5
#: The order of wheelrail's own converged coupling (the trapezoidal rule, docs/accuracy.md).
BUILTIN_ORDER = 2


@dataclass(frozen=True)
class CouplingErrorEstimate:
    """The estimated max error over the run at ``step`` [s] of w0_bar and of P / P0 (Richardson
    with ``order`` from the run at ``step`` / 2), the ``target`` and the step that meets it."""

    order: int
    step: float
    w0_bar: float
    P: float
    target: float
    suggested_step: float

    @property
    def meets_target(self) -> bool:
        return max(self.w0_bar, self.P) <= self.target

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "half_step": self.step / 2, "meets_target": self.meets_target}

    def line(self) -> str:
        """One line for the CLI."""
        verdict = "meets it" if self.meets_target else f"use step = {self.suggested_step:.3g} s"
        return (f"coupling error (Richardson, order {self.order}, from a run at {self.step / 2:.3g} s): "
                f"w0_bar {self.w0_bar:.3g}, P {self.P:.3g} P0 at step = {self.step:.3g} s; "
                f"target {self.target:.3g}: {verdict}")


def coupling_order(run: RunOutput) -> int:
    """p of the run's coupling: a vehicle FMU's by how it takes its input (explicit: 1), else 2."""
    if "inputs" not in run.notes:
        return BUILTIN_ORDER
    from ..host.input_derivatives import COUPLING_ORDER  # a vehicle FMU ran: the host side is loaded

    return 1 if run.notes["coupling"].startswith("explicit") else COUPLING_ORDER[run.notes["inputs"]]


def richardson(coarse: np.ndarray, fine: np.ndarray, order: int) -> float:
    """max |error| of ``coarse`` (points at t0 + k h) from ``fine`` (at t0 + k h/2), order p."""
    return float(np.max(np.abs(coarse - fine[..., ::2]))) / (1.0 - 2.0 ** -order)


def suggested_step(h: float, error: float, target: float, order: int, tend: float) -> float:
    """The step [s] whose estimated error is SAFETY x target, tend a whole number of them."""
    if not error > 0:
        return h
    raw = h * (SAFETY * target / error) ** (1.0 / order)
    return tend / math.ceil(tend / raw * (1.0 - 1e-12))


def estimate(coarse: SimulationResult, fine: SimulationResult, scenario: Scenario, order: int,
             target: float) -> CouplingErrorEstimate:
    """The estimate from the runs of ``scenario`` at its step h (``coarse``) and h/2 (``fine``)."""
    h, tend = scenario.run.step, scenario.run.tend
    e_w = richardson(coarse.w0, fine.w0, order) / scenario.w_static
    e_P = richardson(coarse.P, fine.P, order) / scenario.P0
    return CouplingErrorEstimate(order, h, e_w, e_P, target, suggested_step(h, max(e_w, e_P), target, order, tend))


@contextlib.contextmanager
def _said_once(run: RunOutput) -> Iterator[None]:
    """The extra run prepares the same vehicle FMU again: its warnings, said by the first run,
    are not repeated."""
    if "inputs" not in run.notes:
        yield
        return
    from ..host import foreign_vehicle

    def drop(record: logging.LogRecord) -> bool:
        return record.levelno < logging.WARNING

    foreign_vehicle.log.addFilter(drop)
    try:
        yield
    finally:
        foreign_vehicle.log.removeFilter(drop)


def estimate_coupling_error(
    run: RunOutput, target: float | None = None, fmu_dir: str | Path | None = None,
    progress: Callable[[int], None] | None = None,
) -> CouplingErrorEstimate:
    """Run ``run``'s scenario as it ran (its backend, P0 fixed) again at half its step and
    estimate the coupling error of ``run`` (module docstring); ``target`` default DEFAULT_TARGET."""
    s = run.scenario
    with _said_once(run):
        fine = run_scenario(s.replace(step=s.run.step / 2), fmu_dir=fmu_dir, progress=progress).result
    return estimate(run.result, fine, s, coupling_order(run), target or DEFAULT_TARGET)

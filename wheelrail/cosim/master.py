"""The co-simulation master: fixed communication steps over a coupling scheme."""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import ConvergenceError, FMUError, ScenarioError, SimulationError
from .coupling.config import CouplingConfig
from .coupling.schemes import StepStats, make_scheme
from .interface import TRACK_OUTPUTS, track_output_names, vehicle_output_names
from .subsystem import Subsystem

#: At most this fraction of the machine's memory may go to the recorded time series: a run
#: that would need more is refused before it starts, not killed by a MemoryError at the end.
MEMORY_FRACTION = 0.5


@dataclass
class SimulationResult:
    """Time series at the communication points and run statistics.

    t [s]; w0, z, u_rail [m] (track) and P [N] (vehicle), n_contacts x n_points, row i
    wheel i (one row for one wheel); w (n_dofs x n_points) [m] (vehicle); iterations per
    point; flagged: points accepted without convergence (WARN mode).  wall_s [s] is the
    stepping alone; init_s [s] the subsystems' initialisation before it (an FMU's fits).
    """

    t: np.ndarray
    w0: np.ndarray
    z: np.ndarray
    u_rail: np.ndarray
    P: np.ndarray
    w: np.ndarray
    iterations: np.ndarray
    flagged: np.ndarray
    wall_s: float
    status: str = "ok"
    message: str = ""
    init_s: float = 0.0

    @property
    def n_contacts(self) -> int:
        return self.P.shape[0]


def run_status(flagged: int) -> tuple[str, str]:
    """(status, message) of a run with ``flagged`` points accepted without convergence."""
    return ("ok", "") if not flagged else ("warning", f"{flagged} steps not converged")


@dataclass(frozen=True)
class RunPlan:
    """What to run: ``n_dofs`` vehicle outputs w[1..n_dofs], the coupling, the time grid
    t0 + k h up to t_end [s], and the interface scales P_scale [N], u_scale [m] (typical
    magnitudes for the update of quantities of different units)."""

    n_dofs: int
    config: CouplingConfig
    t0: float
    t_end: float
    h: float
    P_scale: float
    u_scale: float
    n_contacts: int = 1

    @property
    def n_steps(self) -> int:
        return step_count(self.t0, self.t_end, self.h)


def step_count(t0: float, t_end: float, h: float) -> int:
    """Number of steps of h from t0 to t_end; t_end - t0 must be a multiple of h."""
    if not (math.isfinite(h) and h > 0):
        raise ScenarioError(f"`step` must be > 0 s, got {h!r}", key="step")
    if not (math.isfinite(t_end) and t_end > t0):
        raise ScenarioError(f"`tend` must be > t0 = {t0} s, got {t_end!r}", key="tend")
    n = round((t_end - t0) / h)
    if n < 1 or not math.isclose(t0 + n * h, t_end, rel_tol=1e-9, abs_tol=1e-12):
        raise ScenarioError(f"`tend` - t0 = {t_end - t0} s must be a whole number of steps of {h} s", key="tend")
    return n


def result_bytes(n_steps: int, n_dofs: int, n_contacts: int = 1) -> int:
    """Memory [bytes] of the recorded series of a run (float64 columns, int and bool flags)."""
    columns = (len(TRACK_OUTPUTS) + 1) * n_contacts + n_dofs  # track outputs and P per contact, w[1..n]
    return (n_steps + 1) * (8 * (columns + 2) + 8 + 1)  # + t, a copy of w, iterations, flags


def physical_memory() -> int | None:
    """Installed memory [bytes], or None where the OS does not say."""
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(n_steps: int, n_dofs: int, n_contacts: int = 1) -> None:
    """Refuse (ScenarioError) a run whose series would not fit in memory (see MEMORY_FRACTION)."""
    need, have = result_bytes(n_steps, n_dofs, n_contacts), physical_memory()
    if have is not None and need > MEMORY_FRACTION * have:
        raise ScenarioError(
            f"`tend`/`step` = {n_steps} steps would need {need / 2**30:.3g} GiB for the time series; "
            f"this machine has {have / 2**30:.3g} GiB: use a longer `step` or a shorter `tend`",
            key="tend",
        )


def simulate(
    track: Subsystem, vehicle: Subsystem, plan: RunPlan, progress: Callable[[int], None] | None = None
) -> SimulationResult:
    """Run the coupled simulation of ``plan`` (``progress(1)`` after every step).

    Raises ConvergenceError on a non-converged step unless the config says WARN; any other
    failure while stepping becomes a :class:`SimulationError` carrying the simulated time.
    """
    n, h, t0, nc = plan.n_steps, plan.h, plan.t0, plan.n_contacts
    check_memory(n, plan.n_dofs, nc)
    scheme = make_scheme(track, vehicle, plan.config, plan.P_scale, plan.u_scale)
    t_names = track_output_names(nc)
    w_names = vehicle_output_names(plan.n_dofs, nc)
    T = np.empty((len(t_names), n + 1))  # rows: w0, z, u_rail of each contact
    V = np.empty((len(w_names), n + 1))  # rows: P of each contact, w[1..n_dofs]
    iters = np.zeros(n + 1, dtype=int)
    flagged = np.zeros(n + 1, dtype=bool)

    def record(k: int, stats: StepStats) -> None:
        T[:, k] = track.get_outputs(t_names)
        V[:, k] = vehicle.get_outputs(w_names)
        iters[k] = stats.iterations
        flagged[k] = not stats.converged

    init_start = time.perf_counter()
    k = 0
    try:
        record(0, scheme.initialize(t0))  # an FMU's initialisation (its fits) is set-up, not simulation
        start = time.perf_counter()
        for k in range(n):
            record(k + 1, scheme.advance(t0 + k * h, h))
            if progress is not None:
                progress(1)
    except (ConvergenceError, FMUError, ScenarioError, SimulationError):
        raise
    except (ArithmeticError, ValueError, RuntimeError) as exc:
        t = t0 + k * h
        raise SimulationError(f"the run failed at t = {t:.6g} s: {type(exc).__name__}: {exc}", t) from exc
    wall = time.perf_counter() - start
    t = t0 + h * np.arange(n + 1)
    status, message = run_status(int(flagged.sum()))
    return SimulationResult(
        t=t, w0=T[:nc], z=T[nc:2 * nc], u_rail=T[2 * nc:], P=V[:nc], w=V[nc:], iterations=iters, flagged=flagged,
        wall_s=wall, status=status, message=message, init_s=start - init_start,
    )

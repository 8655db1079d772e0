"""The co-simulation master: fixed communication steps over a coupling scheme."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from .coupling.config import CouplingConfig
from .coupling.schemes import StepStats, make_scheme
from .subsystem import Subsystem

TRACK_OUTPUTS = ("w0", "z", "u_rail")


@dataclass
class SimulationResult:
    """Time series at the communication points and run statistics.

    t [s]; w0, z, u_rail [m] (track); P [N] and w (n_masses x n_points) [m] (vehicle);
    iterations per point; flagged: points accepted without convergence (WARN mode).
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
    stats: dict = field(default_factory=dict)


def step_count(t0: float, t_end: float, h: float) -> int:
    """Number of steps of h from t0 to t_end; t_end - t0 must be a multiple of h."""
    if not (math.isfinite(h) and h > 0):
        raise ValueError(f"`step` must be > 0 s, got {h!r}")
    if not (math.isfinite(t_end) and t_end > t0):
        raise ValueError(f"`tend` must be > t0 = {t0} s, got {t_end!r}")
    n = round((t_end - t0) / h)
    if n < 1 or not math.isclose(t0 + n * h, t_end, rel_tol=1e-9, abs_tol=1e-12):
        raise ValueError(f"`tend` - t0 = {t_end - t0} s must be a whole number of steps of {h} s")
    return n


def simulate(
    track: Subsystem,
    vehicle: Subsystem,
    n_masses: int,
    config: CouplingConfig,
    t0: float,
    t_end: float,
    h: float,
    P_scale: float,
    u_scale: float,
    progress: Callable[[int], None] | None = None,
) -> SimulationResult:
    """Run the coupled simulation from t0 to t_end with communication step h [s].

    P_scale [N] and u_scale [m] are typical magnitudes used to scale the interface update.
    Raises ConvergenceError on a non-converged step unless the config says WARN.
    """
    n = step_count(t0, t_end, h)
    scheme = make_scheme(track, vehicle, config, P_scale, u_scale)
    w_names: Sequence[str] = ("P",) + tuple(f"w[{i}]" for i in range(1, n_masses + 1))
    T = np.empty((n + 1, 3))
    V = np.empty((n + 1, len(w_names)))
    iters = np.zeros(n + 1, dtype=int)
    flagged = np.zeros(n + 1, dtype=bool)

    def record(k: int, stats: StepStats) -> None:
        T[k] = track.get_outputs(TRACK_OUTPUTS)
        V[k] = vehicle.get_outputs(w_names)
        iters[k] = stats.iterations
        flagged[k] = not stats.converged

    start = time.perf_counter()
    record(0, scheme.initialize(t0))
    for k in range(n):
        record(k + 1, scheme.advance(t0 + k * h, h))
        if progress is not None:
            progress(1)
    wall = time.perf_counter() - start
    t = t0 + h * np.arange(n + 1)
    return SimulationResult(
        t=t,
        w0=T[:, 0],
        z=T[:, 1],
        u_rail=T[:, 2],
        P=V[:, 0],
        w=V[:, 1:].T.copy(),
        iterations=iters,
        flagged=flagged,
        wall_s=wall,
        status="ok" if not flagged.any() else "warning",
        message="" if not flagged.any() else f"{int(flagged.sum())} steps not converged",
    )

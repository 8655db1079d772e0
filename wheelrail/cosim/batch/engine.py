"""The lockstep master: one time loop t0 + k h for B cases (:func:`run_lockstep`).

It does for B cases what :func:`wheelrail.cosim.master.simulate` does for one: solve the
loop at the start, then at every communication point step both components and solve the
loop there (:class:`~.loop.BatchLoop`), recording each point (:class:`~.record.Recorder`).
A case that fails (a step not converged under ``on_nonconvergence = "error"``) leaves the
batch with a :class:`~wheelrail.errors.ConvergenceError` carrying its time; the others go on.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from ...errors import ConvergenceError, ScenarioError
from ..master import MEMORY_FRACTION, SimulationResult, physical_memory, result_bytes
from .loop import ALL, BatchConfig, BatchLoop, StepOutcome
from .pair import BatchCases, BatchPair
from .record import Recorder

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BatchPlan:
    """The shared time grid t0 + k h, k = 0..n_steps [s], and each case's coupling."""

    config: BatchConfig
    t0: float
    h: float
    n_steps: int

    @property
    def times(self) -> np.ndarray:
        """The communication points as the master computes them: t0 + h k."""
        return self.t0 + self.h * np.arange(self.n_steps + 1)

    @property
    def step_ends(self) -> np.ndarray:
        """Each point's time as the components see it: (t0 + k h) + h for the step ending there."""
        t = [self.t0] + [(self.t0 + k * self.h) + self.h for k in range(self.n_steps)]
        return np.array(t)


@dataclass
class BatchResult:
    """Per case (arrays over the case axis, host memory): the running metrics of
    :meth:`Recorder.metrics`, each case's error (None when it ran to the end), the full
    results of the selected cases (in the order asked for; wall time and status not yet
    set), and the wall time of the whole batch [s]."""

    metrics: dict[str, np.ndarray]
    errors: list[ConvergenceError | None]
    series: list[SimulationResult]
    wall_s: float
    n_steps: int
    warnings: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))


#: Bytes of state per case beyond the vehicle and track arrays (metrics, loop, update and
#: bracket state, the last evaluation, recorder): about 75 float64 numbers.
CASE_OVERHEAD_BYTES = 600


def case_bytes(n_dofs: int, n_poles: int) -> int:
    """Memory [bytes] one case of a batch holds while it runs, without series: the
    vehicle's T and the 3N-vectors of its step and states (3N x 3N + 6 x 3N floats), the
    track's coefficients, states and work buffers (16 complex arrays of n_poles), the rest."""
    m = 3 * n_dofs
    return 8 * (m * m + 6 * m) + 16 * 16 * n_poles + CASE_OVERHEAD_BYTES


def check_batch_memory(B: int, n_dofs: int, n_poles: int, n_series: int, n_steps: int) -> None:
    """Refuse (ScenarioError) a batch whose state and series would not fit in memory."""
    need = B * case_bytes(n_dofs, n_poles) + n_series * result_bytes(n_steps, n_dofs)
    have = physical_memory()
    if have is not None and need > MEMORY_FRACTION * have:
        raise ScenarioError(
            f"a batch of {B} cases with {n_series} full series would need {need / 2**30:.3g} GiB; this machine has "
            f"{have / 2**30:.3g} GiB: ask for fewer series or a smaller `batch_size`", key="batch_size")


def run_lockstep(
    cases: BatchCases, plan: BatchPlan, series: Sequence[int] = (), xp: Any = np,
    progress: Callable[[int], None] | None = None,
) -> BatchResult:
    """Run B cases in lockstep over the plan's time grid (``progress(1)`` after every step)."""
    B = cases.B
    n_poles = cases.track.n if hasattr(cases.track, "E") else 0
    check_batch_memory(B, cases.n_dofs, n_poles, len(series), plan.n_steps)
    pair, loop = BatchPair(cases, xp), BatchLoop(plan.config, xp)
    rec = Recorder(B, plan.times, cases.n_dofs, series, xp)
    alive = xp.ones(B, dtype=bool)
    errors: list[ConvergenceError | None] = [None] * B
    t_end = plan.step_ends
    start = time.perf_counter()
    with np.errstate(all="ignore"):
        pair.begin_initial(0)
        out = loop.solve(pair.evaluate_initial, ALL)
        alive = _drop(xp, alive, out, errors, float(t_end[0]))
        pair.accept_initial(_indices(xp, alive))
        _record(rec, 0, alive, pair, out)
        for k in range(1, plan.n_steps + 1):
            if not bool(alive.any()):
                break
            pair.begin_step(k)
            out = loop.solve(pair.evaluate, _indices(xp, alive))
            alive = _drop(xp, alive, out, errors, float(t_end[k]))
            pair.accept()
            _record(rec, k, alive, pair, out)
            if progress is not None:
                progress(1)
        rec.finish(alive)
    wall = time.perf_counter() - start
    metrics = rec.metrics(plan.h)
    warned = metrics["flagged"] > 0
    for i in np.nonzero(warned & np.array([e is None for e in errors]))[0]:
        log.warning("case %d of the batch: %d coupling steps not converged", i, int(metrics["flagged"][i]))
    return BatchResult(metrics, errors, rec.results, wall, plan.n_steps, warned)


def _indices(xp: Any, alive: Any) -> Any:
    """ALL while every case runs (no gathers), else the running cases' indices."""
    return ALL if bool(alive.all()) else xp.nonzero(alive)[0]


def _drop(xp: Any, alive: Any, out: StepOutcome, errors: list, t: float) -> Any:
    """Cases that failed in this solve leave the batch with their ConvergenceError."""
    if not out.failed:
        return alive
    alive = alive.copy()
    for case, residuals in out.failed:
        errors[case] = ConvergenceError(t, len(residuals), residuals)
        alive[case] = False
    return alive


def _record(rec: Recorder, k: int, alive: Any, pair: BatchPair, out: StepOutcome) -> None:
    rec.point(k, alive, pair.last_w0, pair.z, pair.last_u, pair.last_P, pair.w, out.iterations, out.converged)

"""Scenarios run as lockstep batches (``backend = "batch"``): :func:`run_batch` runs compatible
cases as one batch, :func:`run_single` one case with its full series.  Each case is assembled
as ``--backend direct`` assembles it (:mod:`wheelrail.model.batch`, :mod:`wheelrail.model.assemble`)
and run by the lockstep engine (:mod:`wheelrail.cosim.batch`)."""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Callable, Sequence

from vehicle_model.contact_laws import LAWS

from ..cosim.batch.device import array_module
from ..cosim.batch.engine import BatchResult, run_lockstep
from ..cosim.master import SimulationResult, run_status
from ..model.batch import Builder, Built, assemble
from ..model.scenario import Scenario


@dataclass
class CaseOutcome:
    """One case of a batch: status ("ok" | "warning" | "error"), message (the error or
    warning, one line; "" when ok), the sweep's metrics (None for an error), the full series
    when asked for, and the error itself."""

    status: str
    message: str
    metrics: dict[str, float | int] | None = None
    result: SimulationResult | None = None
    error: BaseException | None = None


def run_batch(
    scenarios: Sequence[Scenario], series: Sequence[int] = (), device: str = "cpu",
    progress: Callable[[int], None] | None = None, xp: Any = None,
) -> list[CaseOutcome]:
    """Run compatible scenarios as one lockstep batch; one outcome per scenario, in order.

    ``series``: indices of the scenarios whose full time series to keep.  A case that
    cannot be assembled or fails while running is an "error" outcome; the others run on.
    ``xp``: an array module to use instead of the device's (any numpy-compatible one).
    """
    xp = array_module(device) if xp is None else xp
    outcomes: list[CaseOutcome | None] = [None] * len(scenarios)
    built: list[Built] = []
    builder = Builder()
    for i in sorted(range(len(scenarios)), key=lambda j: scenarios[j].track.v):  # one fit per speed
        try:
            built.append(builder.build(i, scenarios[i]))
        except Exception as exc:  # noqa: BLE001 -- a case that cannot be built is its own result
            outcomes[i] = _error(exc)
    built.sort(key=lambda b: b.index)
    if built:
        pos = {b.index: j for j, b in enumerate(built)}
        cases, plan = assemble(built, xp)
        wanted = [pos[i] for i in series if i in pos]
        res = run_lockstep(cases, plan, wanted, xp, progress)
        for j, b in enumerate(built):
            outcomes[b.index] = _outcome(b, res, j, wanted)
    return outcomes  # type: ignore[return-value]


def run_single(scenario: Scenario, device: str = "cpu", progress: Callable[[int], None] | None = None
               ) -> SimulationResult:
    """One scenario through the batch engine (a batch of one), with its full series; raises
    its error like ``--backend direct`` would."""
    out = run_batch([scenario], [0], device, progress)[0]
    if out.error is not None:
        raise out.error
    return out.result


def _error(exc: BaseException) -> CaseOutcome:
    return CaseOutcome("error", " ".join(f"{type(exc).__name__}: {exc}".split()), error=exc)


def _outcome(b: Built, res: BatchResult, j: int, wanted: Sequence[int]) -> CaseOutcome:
    s = b.scenario
    if res.errors[j] is not None:
        return _error(res.errors[j])
    m = res.metrics
    n, flagged = res.n_steps, int(m["flagged"][j])
    metrics = {
        "w0_bar_max": float(m["w0_max"][j] / b.w_static),
        "P_max": float(m["P_max"][j]), "P_min": float(m["P_min"][j]),
        "contact_loss_s": float(m["contact_loss_s"][j]) if LAWS[s.contact.law].unilateral else 0.0,
        "iterations_mean": float(m["iterations_sum"][j]) / n if n else 0.0,
        "iterations_max": int(m["iterations_max"][j]), "steps": n, "flagged_steps": flagged,
        "wall_s": res.wall_s / len(res.errors),
    }
    status, message = run_status(flagged)
    result = replace(res.series[list(wanted).index(j)], wall_s=metrics["wall_s"], status=status, message=message) \
        if j in wanted else None
    return CaseOutcome(status, message, metrics, result)



"""Scenarios run as batches (``backend = "batch"``): which cases can share a lockstep batch,
how a batch's physics is assembled, and what each case gets back.

Cases share a batch when they have the same *structure* (:func:`batch_key`): track model and
hold, step and end time, coupling update, and vehicle size (the chain's number of masses, or
the same vehicle file).  Everything else may differ per case: speed, irregularity, track
and vehicle parameters, contact law and constants, initial state, tolerances.  Each case is
assembled exactly as ``--backend direct`` assembles it (:mod:`wheelrail.model.assemble`),
then stacked (:mod:`track_model.batch`, :mod:`vehicle_model.batch`) and run by the lockstep
engine (:mod:`wheelrail.cosim.batch`).  Vehicles with several wheels are refused.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from track_model.batch import BatchDynamic, BatchIrregularity, BatchQuasiStatic
from track_model.track import Hold
from vehicle_model.batch import BatchContact, BatchNewmark
from vehicle_model.newmark import NewmarkStepper

from ..cosim.batch.device import array_module
from ..cosim.batch.engine import BatchPlan, BatchResult, case_bytes, run_lockstep
from ..cosim.batch.loop import BatchConfig
from ..cosim.batch.pair import BatchCases
from ..cosim.coupling.config import Ordering
from ..cosim.master import SimulationResult, physical_memory, run_status, step_count
from ..errors import ScenarioError
from .assemble import track_setup, vehicle_setup
from .choices import ContactLaw, TrackModel
from .scenario import Scenario

log = logging.getLogger(__name__)

#: Memory a worker may give one batch by default [bytes] (its state; see default_batch_size).
BATCH_MEMORY = 256 * 2**20
#: No default batch is larger: beyond this the cost per case-step hardly falls
#: (docs/performance.md), and smaller batches keep the workers busy and the progress fine.
MAX_DEFAULT_BATCH = 5000
#: Nor smaller, where there are enough cases: each step costs ~1.2 ms of numpy calls whatever
#: the batch's size, which 1000 cases share at ~1 us each (the cost per case-step of B = 1000
#: is twice that of B = 10 000).
MIN_DEFAULT_BATCH = 1000
#: Batches per worker thread by default: two, so a worker has the next one as it finishes.
BATCHES_PER_WORKER = 2


def batch_key(scenario: Mapping[str, Any] | Scenario) -> tuple:
    """What cases of one batch share, from a scenario dict (as Scenario.to_dict gives it) or
    a Scenario."""
    if isinstance(scenario, Mapping):
        get = scenario.get
    else:
        def get(key: str) -> Any:
            return getattr(scenario, key, None)
    vehicle = get("vehicle_file") or len(get("m") or ())
    return tuple(str(get(k)) for k in ("track_model", "track_hold", "step", "tend", "update")) + (vehicle,)


def check_batchable(scenario: Scenario) -> None:
    """Refuse (ScenarioError naming the key) what the batch engine does not run."""
    if scenario.n_contacts != 1:
        raise ScenarioError(
            f"scenario key `vehicle_file`: the batch backend runs vehicles with one wheel; {scenario.vehicle_file} "
            f"has {scenario.n_contacts} (use backend = \"direct\")", key="vehicle_file")
    if getattr(scenario, "vehicle_fmu", ""):
        raise ScenarioError("scenario key `vehicle_fmu`: the batch backend runs the package's own vehicles; "
                            'use backend = "direct" or "fmu" with a vehicle FMU', key="vehicle_fmu")
    if scenario.ordering != Ordering.GAUSS_SEIDEL:
        raise ScenarioError('scenario key `ordering` must be "gauss-seidel" for the batch backend, '
                            f'got "{scenario.ordering}"', key="ordering")


def default_batch_size(n_cases: int, workers: int = 1, n_dofs: int = 3, n_poles: int = 14) -> int:
    """Cases per batch when none is given: :data:`BATCHES_PER_WORKER` batches per worker, but
    at least :data:`MIN_DEFAULT_BATCH` cases (or one batch per worker, if there are fewer),
    at most :data:`MAX_DEFAULT_BATCH`, and never more than :data:`BATCH_MEMORY` (at most a
    quarter of this machine's memory per worker) holds."""
    workers = max(1, workers)
    budget = BATCH_MEMORY
    have = physical_memory()
    if have is not None:
        budget = min(budget, have // (4 * workers))
    by_memory = max(1, budget // case_bytes(n_dofs, n_poles))
    share = max(math.ceil(n_cases / (BATCHES_PER_WORKER * workers)),
                min(MIN_DEFAULT_BATCH, math.ceil(n_cases / workers)))
    return int(max(1, min(by_memory, MAX_DEFAULT_BATCH, share)))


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


@dataclass(frozen=True)
class _Built:
    index: int
    scenario: Scenario
    setup: Any
    stepper: NewmarkStepper
    w_static: float


class _Builder:
    """Assembles each case as ``--backend direct`` does (:mod:`wheelrail.model.assemble`),
    sharing what equal inputs give: one chain vehicle and its step factorisation per distinct
    set of masses, springs, dashpots and gravity (the same object, so the same numbers)."""

    def __init__(self) -> None:
        self._vehicles: dict[tuple, Any] = {}
        self._steppers: dict[int, NewmarkStepper] = {}

    def _vehicle(self, s: Scenario) -> Any:
        if s.vehicle_file:
            return s.vehicle()
        key = (s.m, s.k, s.c_vehicle, s.g, s.gravity.value)
        if key not in self._vehicles:
            self._vehicles[key] = s.vehicle()
        return self._vehicles[key]

    def build(self, i: int, s: Scenario) -> _Built:
        check_batchable(s)
        vehicle = self._vehicle(s)
        ts, vs = track_setup(s), vehicle_setup(s, vehicle=vehicle)
        stepper = self._steppers.get(id(vehicle))
        if stepper is None:
            stepper = self._steppers[id(vehicle)] = NewmarkStepper(vehicle, vs.contact, vs.extra)
        response = ts.response
        a0 = response.fit.alpha0 if hasattr(response, "fit") else response.alpha0  # alpha(0; v) [m/N]
        return _Built(i, s, (ts, vs), stepper, s.P0 * a0)  # Scenario.w_static, without a second alpha0


def assemble(built: Sequence[_Built], xp: Any = np) -> tuple[BatchCases, BatchPlan]:
    """The stacked physics and the plan of compatible assembled cases."""
    first = built[0].scenario
    h, n = first.step, step_count(0.0, first.tend, first.step)
    if len({batch_key(b.scenario) for b in built}) != 1:
        raise ValueError("cases of one batch must share their batch_key")
    tracks = [b.setup[0] for b in built]
    vehicles = [b.setup[1] for b in built]
    plan = BatchPlan(BatchConfig.of([b.scenario.coupling_config() for b in built]), 0.0, h, n)
    if first.track_model == TrackModel.DYNAMIC:
        track = BatchDynamic.from_responses([t.response for t in tracks], h, tracks[0].hold is Hold.END, xp)
    else:
        track = BatchQuasiStatic(xp.asarray(np.array([t.response.alpha0 for t in tracks])))
    vehicle = BatchNewmark.from_steppers([b.stepper for b in built], h, xp)
    cases = BatchCases(
        track=track,
        vehicle=vehicle,
        contact=BatchContact([v.contact for v in vehicles], vehicle.s, xp),
        irregularity=BatchIrregularity([t.irregularity for t in tracks], [t.v for t in tracks], plan.step_ends, xp,
                                       [_wheel_irregularity(t) for t in tracks]),
        vehicles=[v.vehicle for v in vehicles], contacts=[v.contact for v in vehicles],
        initial=[v.initial for v in vehicles],
    )
    return cases, plan


def _wheel_irregularity(setup: Any) -> Any:
    """The irregularity that moves with the (one) wheel, e.g. a flat; None if none."""
    wheel = getattr(setup, "wheel_irregularities", ())
    return wheel[0] if wheel else None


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
    built: list[_Built] = []
    builder = _Builder()
    for i in sorted(range(len(scenarios)), key=lambda j: scenarios[j].v):  # one fit per speed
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


def _outcome(b: _Built, res: BatchResult, j: int, wanted: Sequence[int]) -> CaseOutcome:
    s = b.scenario
    if res.errors[j] is not None:
        return _error(res.errors[j])
    m = res.metrics
    n, flagged = res.n_steps, int(m["flagged"][j])
    metrics = {
        "w0_bar_max": float(m["w0_max"][j] / b.w_static),
        "P_max": float(m["P_max"][j]), "P_min": float(m["P_min"][j]),
        "contact_loss_s": float(m["contact_loss_s"][j]) if s.contact == ContactLaw.HERTZ else 0.0,
        "iterations_mean": float(m["iterations_sum"][j]) / n if n else 0.0,
        "iterations_max": int(m["iterations_max"][j]), "steps": n, "flagged_steps": flagged,
        "wall_s": res.wall_s / len(res.errors),
    }
    status, message = run_status(flagged)
    result = replace(res.series[list(wanted).index(j)], wall_s=metrics["wall_s"], status=status, message=message) \
        if j in wanted else None
    return CaseOutcome(status, message, metrics, result)

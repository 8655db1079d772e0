"""Scenarios as batches (``backend = "batch"``): which cases can share a lockstep batch, and
how a batch's physics is assembled (the runner, :func:`wheelrail.run.batch.run_batch`, is in the
run layer).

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
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from track_model.batch import BatchDynamic, BatchIrregularity, BatchQuasiStatic
from track_model.track import Hold
from vehicle_model.batch import BatchContact, BatchNewmark
from vehicle_model.newmark import NewmarkStepper

from ..cosim.batch.engine import BatchPlan, case_bytes
from ..cosim.batch.loop import BatchConfig
from ..cosim.batch.pair import BatchCases
from ..cosim.coupling.config import Ordering
from ..cosim.master import physical_memory, step_count
from ..errors import ScenarioError
from .assemble import track_setup, vehicle_setup
from .choices import TrackModel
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
    get = scenario.get  # a dict's keys, or a Scenario's flat keys
    vehicle = get("vehicle_file") or len(get("m") or ())
    return tuple(str(get(k)) for k in ("track_model", "track_hold", "step", "tend", "update")) + (vehicle,)


def check_batchable(scenario: Scenario) -> None:
    """Refuse (ScenarioError naming the key) what the batch engine does not run."""
    if scenario.n_contacts != 1:
        raise ScenarioError(
            "scenario key `vehicle_file`: the batch backend runs vehicles with one wheel; "
            f"{scenario.vehicle.vehicle_file} "
            f"has {scenario.n_contacts} (use backend = \"direct\")", key="vehicle_file")
    if scenario.track.track_model == TrackModel.DISCRETE:
        raise ScenarioError('scenario key `track_model`: the batch backend runs the continuous tracks, not "discrete" '
                            '(use backend = "direct" or "fmu")', key="track_model")
    if scenario.vehicle.vehicle_fmu:
        raise ScenarioError("scenario key `vehicle_fmu`: the batch backend runs the package's own vehicles; "
                            'use backend = "direct" or "fmu" with a vehicle FMU', key="vehicle_fmu")
    if scenario.coupling.ordering != Ordering.GAUSS_SEIDEL:
        raise ScenarioError('scenario key `ordering` must be "gauss-seidel" for the batch backend, '
                            f'got "{scenario.coupling.ordering}"', key="ordering")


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


@dataclass(frozen=True)
class Built:
    """One case assembled: its index in the batch, scenario, (track, vehicle) setups, Newmark
    stepper and static deflection P0 alpha(0; v) [m]."""

    index: int
    scenario: Scenario
    setup: Any
    stepper: NewmarkStepper
    w_static: float


class Builder:
    """Assembles each case as ``--backend direct`` does (:mod:`wheelrail.model.assemble`),
    sharing what equal inputs give: one chain vehicle and its step factorisation per distinct
    set of masses, springs, dashpots and gravity (the same object, so the same numbers)."""

    def __init__(self) -> None:
        self._vehicles: dict[tuple, Any] = {}
        self._steppers: dict[int, NewmarkStepper] = {}

    def _vehicle(self, s: Scenario) -> Any:
        if s.vehicle.vehicle_file:
            return s.vehicle.linear
        key = (s.vehicle.m, s.vehicle.k, s.vehicle.c, s.vehicle.g, s.vehicle.gravity.value)
        if key not in self._vehicles:
            self._vehicles[key] = s.vehicle.linear
        return self._vehicles[key]

    def build(self, i: int, s: Scenario) -> Built:
        check_batchable(s)
        vehicle = self._vehicle(s)
        ts, vs = track_setup(s), vehicle_setup(s, vehicle=vehicle)
        stepper = self._steppers.get(id(vehicle))
        if stepper is None:
            stepper = self._steppers[id(vehicle)] = NewmarkStepper(vehicle, vs.contact, vs.extra)
        response = ts.response
        a0 = response.fit.alpha0 if hasattr(response, "fit") else response.alpha0  # alpha(0; v) [m/N]
        return Built(i, s, (ts, vs), stepper, s.P0 * a0)  # Scenario.w_static, without a second alpha0


def assemble(built: Sequence[Built], xp: Any = np) -> tuple[BatchCases, BatchPlan]:
    """The stacked physics and the plan of compatible assembled cases."""
    first = built[0].scenario
    h, n = first.run.step, step_count(0.0, first.run.tend, first.run.step)
    if len({batch_key(b.scenario) for b in built}) != 1:
        raise ValueError("cases of one batch must share their batch_key")
    tracks = [b.setup[0] for b in built]
    vehicles = [b.setup[1] for b in built]
    plan = BatchPlan(BatchConfig.of([b.scenario.coupling.config for b in built]), 0.0, h, n)
    if first.track.track_model == TrackModel.DYNAMIC:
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

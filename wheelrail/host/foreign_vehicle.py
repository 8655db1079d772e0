"""A vehicle FMU exported by another tool (FMI 2.0 or 3.0 co-simulation), coupled with wheelrail's
track by wheelrail's master.

:class:`ForeignVehicle` puts their FMU behind the coupling's Subsystem interface in
wheelrail's names and conventions (P, u_rail, w[i]; N and m; compression and downward
positive), converting signs and declared units on every exchange.  :func:`prepare` checks the
FMU against its map and the coupling before anything runs (:mod:`wheelrail.host.interface`),
and fixes the static load P0: the ``vehicle_fmu_P0`` key, or the FMU's contact force after
initialisation on a rigid rail (u_rail = 0), measured on an instance of its own.  An FMU that
can take its inputs' rate over each step (FMI 2.0 canInterpolateInputs, FMI 3.0 intermediate
update: :mod:`wheelrail.host.input_derivatives`) gets it; one that holds them is warned as first
order.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from fmpy import read_model_description

from ..cosim.interface import rail_names
from ..cosim.master import SimulationResult
from ..errors import InterfaceError, SimulationError
from ..model.choices import CouplingMode
from ..model.scenario import Scenario
from ..model.vehicle_fmu import IGNORED_KEYS, InputSemantics
from .fmi_instance import FMIInstance, is_fmi3
from .input_derivatives import (
    HELD,
    INTERPOLATED,
    InputRate,
    StepEndRate,
    input_rate,
    input_treatment,
    interpolates_inputs,
)
from .interface import ForeignInterface, check_vehicle_fmu_coupling, check_vehicle_fmu_interface
from .subsystems import open_subsystem

log = logging.getLogger(__name__)

#: An explicit coupling whose contact force changes direction at more than this fraction of the
#: communication points oscillates at the step itself (a loop gain above 1, e.g. the quasi-static
#: Hertz loop, gain ~70): the run is refused as unstable.  A resolved physical response changes
#: direction twice per period, i.e. at 2 h f of the points (0.2 % for 100 Hz at 1e-5 s).
CHATTER_FRACTION = 0.25
CHATTER_RUN = 8  # consecutive changes of direction that mark where the chatter starts

P0_FROM_KEY = "scenario key vehicle_fmu_P0"
P0_FROM_FMU = "the FMU's contact force after initialisation on a rigid rail (u_rail = 0)"


class ForeignVehicle:
    """Their vehicle FMU as a :class:`~wheelrail.cosim.subsystem.Subsystem` with wheelrail's
    variable names: inputs u_rail (u_rail[i]), outputs P (P[i]) and w[1..n].  With a ``rate``
    each step starts by giving the FMU the inputs' rate over it (``set_input_derivatives``:
    fmi2SetRealInputDerivatives, or FMI 3.0's intermediate update;
    :mod:`wheelrail.host.input_derivatives`)."""

    def __init__(self, fmu: FMIInstance, interface: ForeignInterface, n_contacts: int,
                 rate: InputRate | StepEndRate | None = None) -> None:
        self.fmu, self.interface = fmu, interface
        self.name = fmu.name
        self.input_names = rail_names(n_contacts)
        self._inputs = [interface.variables[n] for n in self.input_names]
        self._outputs: dict[tuple[str, ...], tuple[list[str], list[float], list[float]]] = {}
        self._rate = rate
        self._theirs: list[float] = [0.0] * n_contacts  # the inputs last set, in their units

    def set_inputs(self, values: Sequence[float]) -> None:
        self._theirs = [(v - c.shift) / c.scale for v, c in zip(values, self._inputs)]
        self.fmu.set_inputs(self._theirs)

    def get_outputs(self, names: Sequence[str]) -> list[float]:
        key = tuple(names)
        plan = self._outputs.get(key)
        if plan is None:
            conv = [self.interface.variables[n] for n in key]
            plan = ([c.theirs for c in conv], [c.scale for c in conv], [c.shift for c in conv])
            self._outputs[key] = plan
        theirs, scale, shift = plan
        return [a * x + b for x, a, b in zip(self.fmu.get_outputs(theirs), scale, shift)]

    def start(self) -> None:
        if self._rate is not None:
            self._rate.start(self._theirs)
        self.fmu.start()

    def do_step(self, t: float, h: float) -> None:
        if self._rate is None:
            self.fmu.do_step(t, h)
            return
        begin, rate = self._rate.step(t, h, self._theirs)
        restart = list(begin) != self._theirs  # iterate: the step starts from u(t), the inputs set are u(t + h)
        if restart:
            self.fmu.set_inputs(begin)
        self.fmu.set_input_derivatives(rate)
        self.fmu.do_step(t, h)
        if restart:  # its outputs at t + h with u(t + h)
            self.fmu.set_inputs(self._theirs)

    def get_state(self) -> Any:
        """The FMU's state and the inputs' rate memory."""
        return self.fmu.get_state(), None if self._rate is None else self._rate.memory()

    def set_state(self, state: Any) -> None:
        self.fmu.set_state(state[0])
        if self._rate is not None:
            self._rate.restore(state[1])

    def free_state(self, state: Any) -> None:
        self.fmu.free_state(state[0])

    def terminate(self) -> None:
        self.fmu.terminate()


@dataclass(frozen=True)
class Prepared:
    """A checked vehicle FMU: the scenario as it runs (P0 fixed), the interface, whether the
    coupling is the explicit first-order one, how it takes its input over a step
    (:func:`~wheelrail.host.input_derivatives.input_treatment`), and what the run's summary reports."""

    scenario: Scenario
    interface: ForeignInterface
    explicit: bool
    notes: dict[str, Any] = field(default_factory=dict)
    inputs: str = HELD

    def vehicle(self, stop_time: float | None = None) -> ForeignVehicle:
        """A new instance of their FMU (in initialisation mode, start values set)."""
        s = self.scenario
        theirs = [self.interface.variables[n].theirs for n in rail_names(s.n_contacts)]
        fmu = open_subsystem(s.vehicle.vehicle_fmu, theirs, s.vehicle.vehicle_fmu_parameters, "Vehicle", stop_time)
        iterate = s.coupling.mode == CouplingMode.ITERATE
        rate = input_rate(s.n_contacts, iterate) if self.inputs == INTERPOLATED else None
        return ForeignVehicle(fmu, self.interface, s.n_contacts, rate)


def static_load(prepared: Prepared) -> float:
    """P0 [N]: the mean contact force per wheel of a fresh instance after
    ``fmi2ExitInitializationMode`` with u_rail = 0 (a rigid, smooth rail)."""
    probe = prepared.vehicle()
    try:
        probe.set_inputs([0.0] * len(probe.input_names))
        probe.start()
        forces = probe.get_outputs([n.replace("u_rail", "P") for n in probe.input_names])
    finally:
        probe.terminate()
    P0 = sum(forces) / len(forces)
    if not (math.isfinite(P0) and P0 > 0):
        raise InterfaceError(
            f"{prepared.interface.label}: its contact force after initialisation on a rigid rail is {P0!r} N (does "
            "it start from rest?): set scenario key `vehicle_fmu_P0` to the static load per wheel [N]",
            key="vehicle_fmu_P0")
    return P0


def check_explicit_run(label: str, result: SimulationResult) -> None:
    """Refuse the result of an explicit coupling that chatters at the step (see
    :data:`CHATTER_FRACTION`) with a SimulationError at the time the chatter starts."""
    d = np.diff(result.P, axis=1)
    flips = d[:, 1:] * d[:, :-1] < 0
    fraction = float(flips.mean(axis=1).max()) if flips.size else 0.0
    if fraction <= CHATTER_FRACTION:
        return
    runs = np.convolve(flips.any(axis=0).astype(int), np.ones(CHATTER_RUN, dtype=int), "valid")
    k = int(np.argmax(runs >= CHATTER_RUN)) + 1
    t = float(result.t[min(k, result.t.size - 1)])
    raise SimulationError(
        f"{label}: the explicit first-order coupling is unstable: the contact force changes direction at "
        f"{100 * fraction:.0f} % of the steps from t = {t:.4g} s (the loop is too stiff for one exchange per step; "
        "the FMU needs direct feedthrough for loop-solve, or a state save and step-end inputs for iterate)", t)


def _ignored(scenario: Scenario) -> list[str]:
    """The vehicle keys the scenario sets to other values than the defaults (warned)."""
    default = Scenario().to_dict()
    values = scenario.to_dict()
    return [k for k in IGNORED_KEYS if values[k] != default[k]]


def prepare(scenario: Scenario) -> Prepared:
    """Check the vehicle FMU of ``scenario`` (variables, units, start values, the coupling)
    and fix P0; InterfaceError in one line naming the FMU and the variable."""
    path = Path(scenario.vehicle.vehicle_fmu)
    vmap = scenario.vehicle.fmu_spec
    md = read_model_description(str(path))
    fi = check_vehicle_fmu_interface(md, path.name, vmap, scenario.vehicle.vehicle_fmu_parameters)
    theirs = [fi.variables[n].theirs for n in rail_names(vmap.n_contacts)]
    inputs = input_treatment(interpolates_inputs(md, path, theirs), vmap.input_semantics is InputSemantics.SAMPLE)
    # with its input's rate, the master gives an interpolating FMU the linear input to the step-end
    # value, what the step iteration needs (wheelrail.host.input_derivatives): checked as such
    as_checked = replace(vmap, input_semantics=InputSemantics.STEP_END) if inputs == INTERPOLATED and \
        scenario.coupling.mode == CouplingMode.ITERATE else vmap
    explicit = check_vehicle_fmu_coupling(fi, as_checked, scenario.coupling.mode == CouplingMode.ITERATE)
    prepared = Prepared(scenario, fi, explicit, inputs=inputs)
    source = P0_FROM_KEY
    if not scenario.vehicle.vehicle_fmu_P0 > 0:
        scenario, source = scenario.replace(vehicle_fmu_P0=static_load(prepared)), P0_FROM_FMU
    set_keys = _ignored(scenario)
    if set_keys:
        log.warning("%s replaces the vehicle: scenario keys %s are ignored", path.name, ", ".join(set_keys))
    coupling = "explicit (one exchange per step, first order)" if explicit else scenario.coupling.mode.value
    notes = {
        "fmu": str(path), "P0_source": source, "coupling": coupling,
        "input_semantics": vmap.input_semantics.value, "inputs": inputs,
        "feedthrough": fi.feedthrough, "state_save": fi.state_save,
        "variables": {ours: c.theirs for ours, c in fi.variables.items()},
        "ignored_keys": list(IGNORED_KEYS),
    }
    if explicit:
        log.warning("%s: %s: explicit first-order coupling; stable only for a weak loop (check by halving `step`)",
                    path.name, fi.no_feedthrough)
    if inputs == HELD and not explicit:  # the explicit coupling is warned as first order already
        offers = "intermediate update of its rail inputs" if is_fmi3(md) else "canInterpolateInputs"
        log.warning("%s holds its rail input over each step (no %s): the coupling is first order in `step`; "
                    "estimate its error with --estimate-coupling-error (a second run at half the step)",
                    path.name, offers)
    return Prepared(scenario, fi, explicit, notes, inputs)

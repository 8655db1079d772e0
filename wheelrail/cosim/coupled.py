"""The coupled track-vehicle system as one component: what WheelRail.fmu runs.

:class:`CoupledSystem` runs wheelrail's own master (the in-process subsystems and
:func:`wheelrail.cosim.coupling.schemes.make_scheme`) with the internal step ``h`` inside
every host communication step H.  It has the component protocol
:class:`fmu_src.component_slave.ComponentSlave` drives (``set_input``, ``start``,
``outputs``, ``do_step``, ``get_state``, ``set_state``):

* input ``F_ext`` [N]: an external vertical force on the car body (positive down), held
  over each host step at the value set at its start (zero-order hold, standard FMI
  semantics); the initial state is computed with the value set at the start time;
* outputs: the track's w0, z, u_rail [m], the vehicle's P [N] and w[1..n] [m] (w0[i], z[i],
  u_rail[i] and P[i] for several contacts), and the
  coupling statistics ``iterations_last`` (iterations of the last internal step),
  ``iterations_total`` (of all internal steps), ``steps`` (internal steps taken) and
  ``unconverged_steps`` (accepted without convergence, on_nonconvergence = "warn");
* any host step H: it is taken in n = ceil(H/h) equal internal steps of H/n <= h, so a
  multiple of h gives exactly the steps of ``wheelrail run`` (bit for bit).

With F_ext = 0 and H = h the results are those of ``run_scenario(scenario, backend="direct")``.
The model layer builds it from a scenario (:func:`wheelrail.model.assemble.coupled_system`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from vehicle_model.load import ExtraLoad

from ..errors import ConvergenceError, StepRefused
from .coupling.config import CouplingConfig
from .coupling.schemes import StepStats, make_scheme
from .interface import (
    displacement_names,
    force_names,
    track_output_names,
    vehicle_output_names,
)
from .subsystem import Subsystem

#: Names of the coupling statistics outputs (integers).
STATS_OUTPUTS = ("iterations_last", "iterations_total", "steps", "unconverged_steps")
#: Relative slack when deciding that H is a whole multiple of h (round-off of the host's H).
_MULTIPLE_RTOL = 1e-9
#: At most this many internal steps in one communication step: a longer one (a host's
#: doStep(t, 1e300), say) is refused with StepRefused (fmi2Discard: retry with a smaller H)
#: instead of running for ever.  10**6 steps of the built-ins' 8e-5 s are 80 s of simulated
#: time, minutes of computation in one call.
MAX_SUBSTEPS = 10**6


def output_names(n_dofs: int, n_contacts: int = 1) -> tuple[str, ...]:
    """All outputs of a coupled system with ``n_dofs`` vehicle degrees of freedom: P (P[i]),
    the track's w0, z, u_rail (w0[i], z[i], u_rail[i]), w[1..n_dofs], the statistics."""
    return (*force_names(n_contacts), *track_output_names(n_contacts), *displacement_names(n_dofs), *STATS_OUTPUTS)


@dataclass(frozen=True, eq=False)
class CoupledSetup:
    """How to build the coupled system.

    subsystems  load -> (track, vehicle): the in-process pair, the vehicle loaded on its body
                DOF by the external force ``load`` (F_ext)
    config      the coupling; h the internal step [s] (> 0)
    P_scale, u_scale  typical contact force [N] and rail displacement [m] (interface scaling)
    n_dofs      vehicle degrees of freedom; body_dof the 0-based DOF F_ext loads
    n_contacts  wheel-rail contacts (outputs P[i], w0[i], z[i], u_rail[i] for several)
    """

    subsystems: Callable[[ExtraLoad | None], tuple[Subsystem, Subsystem]]
    config: CouplingConfig
    h: float
    P_scale: float
    u_scale: float
    n_dofs: int
    body_dof: int
    n_contacts: int = 1


class CoupledSystem:
    """Track and vehicle coupled by wheelrail's master (module docstring)."""

    def __init__(self, setup: CoupledSetup, t0: float = 0.0) -> None:
        self.t0, self.h = float(t0), setup.h
        self._F = 0.0  # latest F_ext set [N]
        self._F_held = 0.0  # F_ext over the current step [N]
        load = ExtraLoad(setup.body_dof, lambda t: self._F_held, self.t0)
        self._track, self._vehicle = setup.subsystems(load)
        self._scheme = make_scheme(self._track, self._vehicle, setup.config, setup.P_scale, setup.u_scale)
        self._w_names = vehicle_output_names(setup.n_dofs, setup.n_contacts)
        self._track_names = track_output_names(setup.n_contacts)
        self._counts = {name: 0 for name in STATS_OUTPUTS}
        # time grid: the system is at anchor_t + k * anchor_dt [s]; a change of the internal
        # step starts a new grid, so a run in steps of h keeps t0 + k h exactly
        self._anchor_t, self._anchor_dt, self._k = self.t0, self.h, 0
        self._started = False
        self._outputs: dict[str, float | int] | None = None

    # -- component protocol ----------------------------------------------------------
    def set_input(self, value: float) -> None:
        """F_ext [N]: used from the next step on (and for the start state before start)."""
        self._F = float(value)

    def start(self) -> None:
        """Solve the coupling at the start time with the F_ext set so far."""
        if self._started:
            return
        self._F_held = self._F
        self._record(self._scheme.initialize(self.t0), count=False)
        self._started = True

    def outputs(self) -> dict[str, float | int]:
        if not self._started:
            self.start()
        if self._outputs is None:
            track = self._track.get_outputs(self._track_names)
            vehicle = self._vehicle.get_outputs(self._w_names)
            values: dict[str, float | int] = dict(zip(self._track_names, track))
            values.update(zip(self._w_names, vehicle))
            values.update(self._counts)
            self._outputs = values
        return self._outputs

    def substeps(self, H: float) -> tuple[int, float]:
        """(n, dt): H in n equal internal steps dt <= h; dt = h exactly when H = n h."""
        if not (math.isfinite(H) and H > 0):
            raise StepRefused(f"the communication step must be finite and > 0 s, got {H!r}")
        if H / self.h > MAX_SUBSTEPS * (1.0 + _MULTIPLE_RTOL):
            raise StepRefused(f"the communication step {H!r} s would take more than {MAX_SUBSTEPS} internal "
                              f"steps of {self.h!r} s; take shorter communication steps")
        n = round(H / self.h)
        if n >= 1 and math.isclose(n * self.h, H, rel_tol=_MULTIPLE_RTOL, abs_tol=0.0):
            return n, self.h
        n = math.ceil(H / self.h)
        return n, H / n

    def do_step(self, t: float, H: float) -> None:
        """Advance from t to t + H in internal steps (see :meth:`substeps`); StepRefused
        (state unchanged) if t is not the system's time or the coupling fails."""
        n, dt = self.substeps(H)
        now = self.time
        if not math.isclose(t, now, rel_tol=1e-9, abs_tol=1e-12):
            raise StepRefused(f"doStep from t = {t!r} s, but the system is at t = {now!r} s")
        if not self._started:
            self.start()
        saved = self.get_state()
        if dt != self._anchor_dt:
            self._anchor_t, self._anchor_dt, self._k = now, dt, 0
        self._F_held = self._F
        try:
            for j in range(n):
                self._record(self._scheme.advance(self._anchor_t + (self._k + j) * dt, dt), count=True)
        except ConvergenceError as exc:
            self.set_state(saved)
            raise StepRefused(str(exc)) from None
        self._k += n

    @property
    def time(self) -> float:
        """The system's time [s]."""
        return self._anchor_t + self._k * self._anchor_dt

    def _record(self, stats: StepStats, count: bool) -> None:
        self._outputs = None
        self._counts["iterations_last"] = stats.iterations
        if count:
            self._counts["steps"] += 1
            self._counts["iterations_total"] += stats.iterations
            self._counts["unconverged_steps"] += 0 if stats.converged else 1

    # -- state -----------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """Everything the continuation depends on (deep copies)."""
        return {
            "track": self._track.get_state(),
            "vehicle": self._vehicle.get_state(),
            "scheme": self._scheme.memory(),
            "counts": dict(self._counts),
            "F": self._F,
            "F_held": self._F_held,
            "grid": (self._anchor_t, self._anchor_dt, self._k),
            "started": self._started,
        }

    checkpoint = get_state  # what undoes a refused step: here the full state (the scheme's memory changes in place)

    def set_state(self, state: Mapping[str, Any]) -> None:
        self._track.set_state(state["track"])
        self._vehicle.set_state(state["vehicle"])
        self._scheme.restore_memory(state["scheme"])
        self._counts = dict(state["counts"])
        self._F, self._F_held, self._started = state["F"], state["F_held"], state["started"]
        self._anchor_t, self._anchor_dt, self._k = state["grid"]
        self._outputs = None

    restore = set_state

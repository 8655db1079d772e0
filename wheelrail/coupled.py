"""The coupled track-vehicle system as one component: what WheelRail.fmu runs.

:class:`CoupledSystem` runs wheelrail's own master (the in-process backend,
:func:`wheelrail.runner.direct_subsystems`, and :func:`wheelrail.coupling.schemes.make_scheme`)
with the scenario's step ``h`` inside every host communication step ``H = n h``.  It has
the component protocol :class:`fmu_src.component_slave.ComponentSlave` drives
(``set_input``, ``start``, ``outputs``, ``do_step``, ``get_state``, ``set_state``):

* input ``F_ext`` [N]: an external vertical force on the car body (positive down), held
  over each host step at the value set at its start (zero-order hold, standard FMI
  semantics); the initial state is computed with the value set at the start time;
* outputs: the track's w0, z, u_rail [m], the vehicle's P [N] and w[1..n] [m], and the
  coupling statistics ``iterations_last`` (iterations of the last internal step),
  ``iterations_total`` (of all internal steps), ``steps`` (internal steps taken) and
  ``unconverged_steps`` (accepted without convergence, on_nonconvergence = "warn").

With F_ext = 0 the results are those of ``run_scenario(scenario, backend="direct")``.
This module must not import fmpy: it is shipped inside WheelRail.fmu.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

from cosim_component import StepRefused
from vehicle_model.load import ExtraLoad

from .coupling.schemes import ConvergenceError, StepStats, make_scheme
from .master import TRACK_OUTPUTS
from .runner import direct_subsystems
from .scenario import Scenario

#: Names of the coupling statistics outputs (integers).
STATS_OUTPUTS = ("iterations_last", "iterations_total", "steps", "unconverged_steps")


def output_names(n_dofs: int) -> tuple[str, ...]:
    """All outputs of a coupled system with ``n_dofs`` vehicle degrees of freedom."""
    return ("P", *TRACK_OUTPUTS, *(f"w[{i}]" for i in range(1, n_dofs + 1)), *STATS_OUTPUTS)


class CoupledSystem:
    """Track and vehicle of ``scenario`` coupled by wheelrail's master (module docstring)."""

    def __init__(self, scenario: Scenario, t0: float = 0.0) -> None:
        self.scenario, self.t0, self.h = scenario, float(t0), scenario.step
        self._F = 0.0  # latest F_ext set [N]
        self._F_held = 0.0  # F_ext over the current step [N]
        load = ExtraLoad(scenario.body_dof(), lambda t: self._F_held, self.t0)
        self._track, self._vehicle = direct_subsystems(scenario, load)
        self._scheme = make_scheme(
            self._track, self._vehicle, scenario.coupling_config(), scenario.P0, scenario.w_static
        )
        self._w_names = ("P",) + tuple(f"w[{i}]" for i in range(1, scenario.n_masses + 1))
        self._counts = {name: 0 for name in STATS_OUTPUTS}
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
            track = self._track.get_outputs(TRACK_OUTPUTS)
            vehicle = self._vehicle.get_outputs(self._w_names)
            values: dict[str, float | int] = dict(zip(TRACK_OUTPUTS, track))
            values.update(zip(self._w_names, vehicle))
            values.update(self._counts)
            self._outputs = values
        return self._outputs

    def do_step(self, t: float, H: float) -> None:
        """Advance from t to t + H in internal steps of h; StepRefused (state unchanged) if
        H is not a whole multiple of h, t is not the system's time, or the coupling fails."""
        n = self._substeps(H)
        now = self.t0 + self._counts["steps"] * self.h
        if not math.isclose(t, now, rel_tol=1e-9, abs_tol=1e-12):
            raise StepRefused(f"doStep from t = {t!r} s, but the system is at t = {now!r} s")
        if not self._started:
            self.start()
        saved = self.get_state()
        self._F_held = self._F
        try:
            for _ in range(n):
                k = self._counts["steps"]
                self._record(self._scheme.advance(self.t0 + k * self.h, self.h), count=True)
        except ConvergenceError as exc:
            self.set_state(saved)
            raise StepRefused(str(exc)) from None

    def _substeps(self, H: float) -> int:
        n = round(H / self.h) if math.isfinite(H) else 0
        if n < 1 or not math.isclose(n * self.h, H, rel_tol=1e-9, abs_tol=0.0):
            raise StepRefused(
                f"the communication step {H!r} s must be a whole multiple of the internal step "
                f"`step` = {self.h!r} s"
            )
        return n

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
            "started": self._started,
        }

    def set_state(self, state: Mapping[str, Any]) -> None:
        self._track.set_state(state["track"])
        self._vehicle.set_state(state["vehicle"])
        self._scheme.restore_memory(state["scheme"])
        self._counts = dict(state["counts"])
        self._F, self._F_held, self._started = state["F"], state["F_held"], state["started"]
        self._outputs = None

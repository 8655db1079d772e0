"""The vehicle as a pure discrete-time model: input u_rail, outputs P and w[i].

``VehicleModel(setup)`` gives ``initial(u0)``, ``advance(state, u_end, t_end, h)`` and
``outputs(state)``; states are immutable :class:`~vehicle_model.newmark.VehicleState`
values.  The co-simulation core wraps them with FMI input semantics.  Stepping is
Newmark's rule with the contact force implicit at the step end (:mod:`vehicle_model.newmark`);
the model object only caches the per-step factorisations.
"""
from __future__ import annotations

from dataclasses import dataclass

from .linear import LinearVehicle
from .load import ExtraLoad
from .newmark import NewmarkStepper, VehicleState, initial_state
from .params import ContactParams, InitialState, parse_enum


@dataclass(frozen=True, eq=False)
class VehicleSetup:
    """Everything that defines a vehicle run: model, contact law (one for every wheel, or
    one per wheel), initial state, and an optional external load F(t) [N] on one degree of
    freedom (None: none)."""

    vehicle: LinearVehicle
    contact: ContactParams | tuple[ContactParams, ...]
    initial: InitialState = InitialState.REST
    extra: ExtraLoad | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "initial", parse_enum(InitialState, "initial", self.initial))


def outputs(state: VehicleState) -> tuple[float, ...]:
    """The contact force(s) P [N] (one per wheel), then the displacements w[1..n] [m] of a
    state (the names: :func:`wheelrail.cosim.interface.vehicle_output_names`)."""
    n = state.X.size // 3
    if isinstance(state.P, tuple):
        return (*state.P, *state.X[:n].tolist())
    return (state.P, *state.X[:n].tolist())


class VehicleModel:
    """``initial`` / ``advance`` / ``outputs`` of a :class:`VehicleSetup`."""

    def __init__(self, setup: VehicleSetup) -> None:
        self.setup = setup
        self._stepper = NewmarkStepper(setup.vehicle, setup.contact, setup.extra)
        self.advance = self._stepper.advance  # (state, u_end [m], t_end [s], h [s]) -> state
        self.outputs = outputs

    def initial(self, u0: float) -> VehicleState:
        """The initial state on a rail at u0 [m]; with an external load, under G + e_j F(t0)."""
        setup = self.setup
        vehicle, extra = setup.vehicle, setup.extra
        if extra is not None:
            F0 = extra.at(extra.t0)
            if F0 != 0.0:
                G = vehicle.G.copy()
                G[extra.dof] += F0
                vehicle = vehicle.with_loads(G)
        return initial_state(vehicle, setup.contact, setup.initial, u0)

"""The vehicle as a fixed-step co-simulation component: input u_rail, outputs P and w[i]."""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial

from cosim_component import InputMode, SampledComponent

from .linear import LinearVehicle
from .newmark import NewmarkStepper, VehicleState, initial_state
from .params import ContactParams, InitialState


@dataclass(frozen=True, eq=False)
class VehicleSetup:
    """Everything that defines a vehicle run: model, contact law, initial state."""

    vehicle: LinearVehicle
    contact: ContactParams
    initial: InitialState = InitialState.REST


def vehicle_outputs(state: VehicleState) -> dict[str, float]:
    """P [N] and w[1..n] [m] of a state."""
    out = {"P": state.P}
    for i, x in enumerate(state.x, start=1):
        out[f"w[{i}]"] = float(x)
    return out


def make_vehicle_component(
    setup: VehicleSetup, input_mode: InputMode = InputMode.SAMPLE
) -> SampledComponent[VehicleState]:
    """A :class:`SampledComponent` stepping the vehicle with Newmark's rule."""
    stepper = NewmarkStepper(setup.vehicle, setup.contact)
    return SampledComponent(
        initial=partial(initial_state, setup.vehicle, setup.contact, setup.initial),
        advance=stepper.advance,
        outputs=vehicle_outputs,
        input_mode=input_mode,
        copy_state=VehicleState.copy,
    )

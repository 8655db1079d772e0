"""The vehicle as a fixed-step co-simulation component: input u_rail, outputs P and w[i]."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache, partial

from cosim_component import InputMode, SampledComponent

from .linear import LinearVehicle
from .newmark import NewmarkStepper, VehicleState, initial_state
from .params import ContactParams, InitialState, parse_enum


@dataclass(frozen=True, eq=False)
class VehicleSetup:
    """Everything that defines a vehicle run: model, contact law, initial state."""

    vehicle: LinearVehicle
    contact: ContactParams
    initial: InitialState = InitialState.REST

    def __post_init__(self) -> None:
        object.__setattr__(self, "initial", parse_enum(InitialState, "initial", self.initial))


@lru_cache(maxsize=None)
def output_names(n: int) -> tuple[str, ...]:
    """Names of the vehicle outputs: P and w[1]..w[n]."""
    return ("P",) + tuple(f"w[{i}]" for i in range(1, n + 1))


def vehicle_outputs(state: VehicleState) -> dict[str, float]:
    """P [N] and w[1..n] [m] of a state."""
    n = state.X.size // 3
    return dict(zip(output_names(n), (state.P, *state.X[:n].tolist())))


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

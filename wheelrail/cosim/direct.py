"""The in-process backend: the physics models the FMUs wrap, driven without FMI.

:func:`track_subsystem` and :func:`vehicle_subsystem` put the pure track and vehicle models
(:mod:`track_model.track`, :mod:`vehicle_model.vehicle`) behind the FMI input semantics of
:class:`~wheelrail.cosim.component.SampledComponent` and the
:class:`~wheelrail.cosim.subsystem.Subsystem` interface; the FMU slaves wrap the very same
components (:mod:`fmu_src.component_slave`).
"""
from __future__ import annotations

from functools import partial
from typing import Any, Callable, Sequence

import track_model.track as track
from track_model.track import TrackSetup, TrackState
from vehicle_model.newmark import VehicleState
from vehicle_model.vehicle import VehicleModel, VehicleSetup

from .component import InputMode, SampledComponent
from .interface import force_names, rail_names, track_output_names, vehicle_output_names


def _zeros(n: int) -> float | tuple[float, ...]:
    return 0.0 if n == 1 else (0.0,) * n


def _named(names: tuple[str, ...], values: Callable[[Any], tuple[float, ...]], state: Any) -> dict[str, float]:
    """The outputs of a physics model, which gives them in the order of ``names``, by name."""
    return dict(zip(names, values(state)))


def track_component(setup: TrackSetup, input_mode: InputMode = InputMode.SAMPLE) -> SampledComponent[TrackState]:
    """The track as a :class:`SampledComponent` (input P, outputs w0, z, u_rail; per contact
    for several)."""
    return SampledComponent(
        partial(track.initial, setup), partial(track.advance, setup),
        partial(_named, track_output_names(setup.n_contacts), partial(track.outputs, setup)),
        input_mode, start_input=_zeros(setup.n_contacts), copy_state=TrackState.copy,
    )


def vehicle_component(setup: VehicleSetup, input_mode: InputMode = InputMode.SAMPLE) -> SampledComponent[VehicleState]:
    """The vehicle as a :class:`SampledComponent` (input u_rail, outputs P, w[1..n]; the
    contact values per wheel for several)."""
    model, n_contacts = VehicleModel(setup), setup.vehicle.n_contacts
    names = vehicle_output_names(setup.vehicle.n, n_contacts)
    return SampledComponent(model.initial, model.advance, partial(_named, names, model.outputs), input_mode,
                            start_input=_zeros(n_contacts), copy_state=VehicleState.copy)


class DirectSubsystem:
    """A :class:`SampledComponent` behind the Subsystem interface."""

    def __init__(self, name: str, input_names: tuple[str, ...], component: SampledComponent) -> None:
        self.name, self.input_names, self.component = name, tuple(input_names), component
        self._single = len(self.input_names) == 1

    def set_inputs(self, values: Sequence[float]) -> None:
        self.component.set_input(float(values[0]) if self._single else tuple(float(v) for v in values))

    def get_outputs(self, names: Sequence[str]) -> list[float]:
        out = self.component.outputs()
        return [out[n] for n in names]

    def start(self) -> None:
        self.component.start()

    def do_step(self, t: float, h: float) -> None:
        self.component.do_step(t, h)

    def get_state(self) -> Any:
        return self.component.get_state()

    def set_state(self, state: Any) -> None:
        self.component.set_state(state)

    def free_state(self, state: Any) -> None:
        pass

    def terminate(self) -> None:
        pass


def direct_pair(
    track_setup: TrackSetup, vehicle_setup: VehicleSetup, input_mode: InputMode
) -> tuple[DirectSubsystem, DirectSubsystem]:
    """Track and vehicle subsystems of the in-process backend."""
    n = track_setup.n_contacts
    return (
        DirectSubsystem("Track", force_names(n), track_component(track_setup, input_mode)),
        DirectSubsystem("Vehicle", rail_names(n), vehicle_component(vehicle_setup, input_mode)),
    )

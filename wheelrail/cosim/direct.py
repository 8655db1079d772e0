"""The in-process backend: the physics models the FMUs wrap, driven without FMI.

:func:`track_subsystem` and :func:`vehicle_subsystem` put the pure track and vehicle models
(:mod:`track_model.track`, :mod:`vehicle_model.vehicle`) behind the FMI input semantics of
:class:`~wheelrail.cosim.component.SampledComponent` and the
:class:`~wheelrail.cosim.subsystem.Subsystem` interface; the FMU slaves wrap the very same
components (:mod:`fmu_src.component_slave`).
"""
from __future__ import annotations

from functools import partial
from typing import Any, Sequence

import track_model.track as track
from track_model.track import TrackSetup, TrackState
from vehicle_model.newmark import VehicleState
from vehicle_model.vehicle import VehicleModel, VehicleSetup

from .component import InputMode, SampledComponent


def track_component(setup: TrackSetup, input_mode: InputMode = InputMode.SAMPLE) -> SampledComponent[TrackState]:
    """The track as a :class:`SampledComponent` (input P, outputs w0, z, u_rail)."""
    return SampledComponent(
        partial(track.initial, setup), partial(track.advance, setup), partial(track.outputs, setup),
        input_mode, copy_state=TrackState.copy,
    )


def vehicle_component(setup: VehicleSetup, input_mode: InputMode = InputMode.SAMPLE) -> SampledComponent[VehicleState]:
    """The vehicle as a :class:`SampledComponent` (input u_rail, outputs P, w[1..n])."""
    model = VehicleModel(setup)
    return SampledComponent(model.initial, model.advance, model.outputs, input_mode, copy_state=VehicleState.copy)


class DirectSubsystem:
    """A :class:`SampledComponent` behind the Subsystem interface."""

    def __init__(self, name: str, input_name: str, component: SampledComponent) -> None:
        self.name, self.input_name, self.component = name, input_name, component

    def set_input(self, value: float) -> None:
        self.component.set_input(value)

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
    return (
        DirectSubsystem("Track", "P", track_component(track_setup, input_mode)),
        DirectSubsystem("Vehicle", "u_rail", vehicle_component(vehicle_setup, input_mode)),
    )

"""Run a scenario: build the two subsystems (FMU or in-process) and couple them."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from cosim_component import InputMode
from track_model.component import TrackSetup, make_track_component
from vehicle_model.component import VehicleSetup, make_vehicle_component
from vehicle_model.load import ExtraLoad
from vehicle_model.params import InitialState

from .coupling.config import CouplingMode
from .master import SimulationResult, simulate, step_count
from .scenario import Scenario
from .subsystem import DirectSubsystem, Subsystem


def input_mode_for(scenario: Scenario) -> InputMode:
    """Step iteration needs STEP_END inputs; the loop solve needs SAMPLE (feedthrough)."""
    return InputMode.STEP_END if scenario.coupling == CouplingMode.ITERATE.value else InputMode.SAMPLE


def track_setup(scenario: Scenario) -> TrackSetup:
    response = None
    if scenario.track_model == "dynamic":
        from track_model.realisation import dynamic_response

        response = dynamic_response(
            scenario.track_params(), scenario.v, preload=scenario.initial == "static"
        )
    return TrackSetup(
        scenario.track_params(), scenario.v, scenario.irregularity_model(), response, scenario.track_hold
    )


def vehicle_setup(scenario: Scenario, extra: ExtraLoad | None = None) -> VehicleSetup:
    """The vehicle of ``scenario``, with an optional external load on one DOF."""
    return VehicleSetup(scenario.vehicle(), scenario.contact_params(), InitialState(scenario.initial), extra)


def direct_subsystems(scenario: Scenario, extra: ExtraLoad | None = None) -> tuple[Subsystem, Subsystem]:
    """The in-process backend: the physics components the FMUs wrap, without FMI
    (``extra``: an external load on one vehicle DOF, as in WheelRail.fmu's F_ext)."""
    mode = input_mode_for(scenario)
    track = DirectSubsystem("Track", "P", make_track_component(track_setup(scenario), mode))
    vehicle = DirectSubsystem("Vehicle", "u_rail", make_vehicle_component(vehicle_setup(scenario, extra), mode))
    return track, vehicle


@dataclass
class RunOutput:
    scenario: Scenario
    result: SimulationResult


def run_scenario(
    scenario: Scenario,
    backend: str | None = None,
    fmu_dir: str | Path | None = None,
    progress: Callable[[int], None] | None = None,
) -> RunOutput:
    """Run ``scenario`` with the given backend ("fmu" or "direct"; default: the scenario's)."""
    backend = backend or scenario.backend
    step_count(0.0, scenario.tend, scenario.step)  # validate before building anything
    if backend == "direct":
        track, vehicle = direct_subsystems(scenario)
    elif backend == "fmu":
        from .fmu_backend import fmu_subsystems

        track, vehicle = fmu_subsystems(scenario, input_mode_for(scenario), fmu_dir)
    else:
        raise ValueError(f'`backend` must be one of "fmu" | "direct", got {backend!r}')
    try:
        result = simulate(
            track,
            vehicle,
            scenario.n_masses,
            scenario.coupling_config(),
            0.0,
            scenario.tend,
            scenario.step,
            P_scale=scenario.P0,
            u_scale=scenario.w_static,
            progress=progress,
        )
    finally:
        track.terminate()
        vehicle.terminate()
    return RunOutput(scenario, result)

"""Run a scenario through the standalone (C) Track.fmu and Vehicle.fmu with wheelrail's master.

:func:`run_standalone` builds the pair (:mod:`fmu_src.standalone_build`) or takes a built one,
checks both FMUs' interfaces as for the Python FMUs (:mod:`wheelrail.host.interface`), instantiates them through
fmpy (:class:`~wheelrail.host.fmpy_subsystem.FMUSubsystem`) with the scenario's parameters and
couples them (:func:`wheelrail.cosim.master.simulate`), in either coupling mode.
"""
from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Callable

from fmu_src.standalone_build import build_standalone_fmus, check_supported
from vehicle_model.vehicle import force_names

from ..cosim.component import InputMode
from ..cosim.direct import rail_names
from ..cosim.master import simulate
from ..model.assemble import input_mode_for, run_plan
from ..model.fmu_parameters import track_parameters, vehicle_parameters
from ..model.scenario import Scenario
from .fmpy_subsystem import ExtractedFMU, FMUSubsystem
from .interface import check_track_interface, check_vehicle_interface
from .run import RunOutput, interrupt_between_steps


def standalone_subsystems(scenario: Scenario, fmu_dir: str | Path) -> tuple[FMUSubsystem, FMUSubsystem]:
    """The standalone pair in ``fmu_dir`` (Track.fmu, Vehicle.fmu), checked, parameterised for
    ``scenario`` and in initialisation mode."""
    input_mode = input_mode_for(scenario)
    needs_state = input_mode is InputMode.STEP_END  # the step iteration rolls back
    track_params, vehicle_params = track_parameters(scenario, input_mode), vehicle_parameters(scenario, input_mode)
    track_fmu = ExtractedFMU.open(Path(fmu_dir, "Track.fmu"))
    try:
        vehicle_fmu = ExtractedFMU.open(Path(fmu_dir, "Vehicle.fmu"))
    except BaseException:
        track_fmu.remove()
        raise
    try:
        check_track_interface(track_fmu.md, needs_state, track_params, 1)
        check_vehicle_interface(vehicle_fmu.md, scenario.n_masses, needs_state, vehicle_params, 1)
        track = FMUSubsystem(track_fmu, force_names(1), track_params, "Track", scenario.tend)
    except BaseException:
        track_fmu.remove()
        vehicle_fmu.remove()
        raise
    try:
        vehicle = FMUSubsystem(vehicle_fmu, rail_names(1), vehicle_params, "Vehicle", scenario.tend)
    except BaseException:
        track.terminate()
        raise
    return track, vehicle


def run_standalone(
    scenario: Scenario, fmu_dir: str | Path | None = None, progress: Callable[[int], None] | None = None,
) -> RunOutput:
    """Run ``scenario`` through the standalone pair in ``fmu_dir`` (built by ``wheelrail build
    --standalone``; one built for other values of the build-time parameters is refused by the
    FMU itself, naming the parameter), or, without ``fmu_dir``, through a pair built for it
    into a temporary folder (removed after the run)."""
    check_supported(scenario)
    with tempfile.TemporaryDirectory(prefix="wheelrail_standalone_run_") as tmp:
        folder = Path(fmu_dir) if fmu_dir is not None else Path(tmp)
        if fmu_dir is None:
            build_standalone_fmus(scenario, folder)
        with interrupt_between_steps(progress) as step:
            track, vehicle = standalone_subsystems(scenario, folder)
            try:
                result = simulate(track, vehicle, run_plan(scenario), step)
            finally:
                track.terminate()
                vehicle.terminate()
    return RunOutput(scenario, result)

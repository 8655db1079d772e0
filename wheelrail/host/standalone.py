"""The standalone (C) Track.fmu and Vehicle.fmu as subsystems of wheelrail's master.

:func:`standalone_subsystems` builds the pair for a scenario (:mod:`fmu_src.standalone_build`)
or takes a built one, checks both FMUs' interfaces as for the Python FMUs
(:mod:`wheelrail.host.interface`: their build records, standalone and for the scenario's
vehicle and contacts, and their variables) and instantiates them through fmpy
(:class:`~wheelrail.host.fmpy_subsystem.FMUSubsystem`) with the scenario's parameters; the run
is :func:`wheelrail.run.scenario.run_scenario` with ``fmus="standalone"``.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from fmu_src.standalone_build import build_standalone_fmus, check_supported

from ..cosim.component import InputMode
from ..cosim.interface import force_names, rail_names
from ..errors import ScenarioError
from ..model.assemble import input_mode_for
from ..model.build_record import BuildRecord
from ..model.choices import FmuKind
from ..model.fmu_parameters import track_parameters, track_trailing, vehicle_parameters
from ..model.scenario import Scenario
from .fmpy_subsystem import ExtractedFMU, FMUSubsystem
from .interface import (
    check_build, check_contact_positions, check_track_interface, check_vehicle_interface, vehicle_offsets,
)


def standalone_pair(scenario: Scenario, fmu_dir: str | Path, build: bool) -> tuple[Path, Path]:
    """Track.fmu and Vehicle.fmu, standalone, in ``fmu_dir`` (built there first if ``build``),
    their build records checked against ``scenario`` (kind, vehicle, contacts)."""
    check_supported(scenario)
    if build:
        build_standalone_fmus(scenario, Path(fmu_dir))
    standalone = FmuKind.STANDALONE.value
    for name, wanted in (("Track.fmu", BuildRecord("Track", contacts=scenario.n_contacts, kind=standalone)),
                         ("Vehicle.fmu", replace(BuildRecord.vehicle_of(scenario), kind=standalone))):
        if not Path(fmu_dir, name).is_file():
            raise ScenarioError(f"--fmu-dir {str(fmu_dir)!r} holds no {name}")
        check_build(Path(fmu_dir, name), wanted)
    return Path(fmu_dir, "Track.fmu"), Path(fmu_dir, "Vehicle.fmu")


def standalone_subsystems(scenario: Scenario, fmu_dir: str | Path, build: bool) -> tuple[FMUSubsystem, FMUSubsystem]:
    """The standalone pair in ``fmu_dir`` (Track.fmu, Vehicle.fmu; built there first if
    ``build``), checked, parameterised for ``scenario`` and in initialisation mode.  A Python
    FMU, or one built for another vehicle or number of contacts, is refused by its build record;
    one built for other values of the build-time parameters by the FMU itself, naming the
    parameter."""
    standalone_pair(scenario, fmu_dir, build)
    input_mode = input_mode_for(scenario)
    needs_state = input_mode is InputMode.STEP_END  # the step iteration rolls back
    track_params, vehicle_params = track_parameters(scenario, input_mode), vehicle_parameters(scenario, input_mode)
    n = scenario.n_contacts
    track_fmu = ExtractedFMU.open(Path(fmu_dir, "Track.fmu"))
    try:
        vehicle_fmu = ExtractedFMU.open(Path(fmu_dir, "Vehicle.fmu"))
    except BaseException:
        track_fmu.remove()
        raise
    try:
        check_track_interface(track_fmu.md, needs_state, track_params, n)
        check_vehicle_interface(vehicle_fmu.md, scenario.n_masses, needs_state, vehicle_params, n)
        check_contact_positions("Track.fmu", track_trailing(track_params), "Vehicle.fmu",
                                vehicle_offsets(vehicle_fmu.md))
        track = FMUSubsystem(track_fmu, force_names(n), track_params, "Track", scenario.tend)
    except BaseException:
        track_fmu.remove()
        vehicle_fmu.remove()
        raise
    try:
        vehicle = FMUSubsystem(vehicle_fmu, rail_names(n), vehicle_params, "Vehicle", scenario.tend)
    except BaseException:
        track.terminate()
        raise
    return track, vehicle

"""The FMU backend's subsystems: Track.fmu and Vehicle.fmu (or another tool's vehicle FMU)
checked against the scenario and instantiated through fmpy.  The run itself, for every backend,
is :func:`wheelrail.run.scenario.run_scenario`."""
from __future__ import annotations

from pathlib import Path

from ..cosim.component import InputMode
from ..cosim.interface import force_names, rail_names
from ..cosim.direct import DirectSubsystem, track_component
from ..cosim.subsystem import Subsystem
from ..model.assemble import input_mode_for, track_setup
from ..model.choices import Backend, FmuKind
from ..model.fmu_parameters import track_parameters, track_trailing, vehicle_parameters
from ..model.scenario import Scenario
from .cache import ensure_fmus
from .fmi_instance import ExtractedFMU, FMIInstance
from .foreign_vehicle import Prepared
from .interface import (
    check_contact_positions,
    check_fmi_version,
    check_track_interface,
    check_vehicle_interface,
    vehicle_offsets,
)
from .standalone_files import standalone_track
from .subsystems import open_subsystem


def fmu_subsystems(
    scenario: Scenario, input_mode: InputMode, fmu_dir: str | Path | None = None
) -> tuple[FMIInstance, FMIInstance]:
    """Check the FMUs (build records and interfaces), then instantiate and parameterise both
    for ``scenario`` (in initialisation mode).  Each FMU is extracted once and its
    modelDescription read once (:class:`~wheelrail.host.fmi_instance.ExtractedFMU`)."""
    track_path, vehicle_path = ensure_fmus(scenario, fmu_dir)
    return open_pair(scenario, track_path, vehicle_path, input_mode)


def open_pair(scenario: Scenario, track_path: Path, vehicle_path: Path,
              input_mode: InputMode) -> tuple[FMIInstance, FMIInstance]:
    """Track.fmu and Vehicle.fmu (either kind, their build records already checked): each
    extracted once, their FMI version (the scenario's ``fmi``) and interfaces checked against
    the scenario's parameters, contacts and wheel positions, then instantiated (FMI 2.0 or 3.0,
    :func:`~wheelrail.host.subsystems.open_subsystem`) and parameterised (in initialisation
    mode); nothing is left extracted or instantiated when a check or an instantiation fails."""
    needs_state = input_mode is InputMode.STEP_END  # the step iteration rolls back
    track_params, vehicle_params = track_parameters(scenario, input_mode), vehicle_parameters(scenario, input_mode)
    n = scenario.n_contacts
    track_fmu = ExtractedFMU.open(track_path)
    try:
        vehicle_fmu = ExtractedFMU.open(vehicle_path)
    except BaseException:
        track_fmu.remove()
        raise
    try:
        for fmu in (track_fmu, vehicle_fmu):
            check_fmi_version(fmu.md, fmu.path, scenario.run.fmi.standard)
        check_track_interface(track_fmu.md, needs_state, track_params, n)
        check_vehicle_interface(vehicle_fmu.md, scenario.n_masses, needs_state, vehicle_params, n)
        check_contact_positions(track_path.name, track_trailing(track_params), vehicle_path.name,
                                vehicle_offsets(vehicle_fmu.md))
        track = open_subsystem(track_fmu, force_names(n), track_params, "Track", scenario.run.tend)
    except BaseException:
        track_fmu.remove()
        vehicle_fmu.remove()
        raise
    try:
        vehicle = open_subsystem(vehicle_fmu, rail_names(n), vehicle_params, "Vehicle", scenario.run.tend)
    except BaseException:
        track.terminate()
        raise
    return track, vehicle


def _track_alone(scenario: Scenario, fmu_dir: str | Path | None) -> ExtractedFMU:
    """Track.fmu for another tool's vehicle, extracted: the Python one (the cache, or ``fmu_dir``)
    or, with ``fmus = "standalone"``, the standalone one in the scenario's FMI version."""
    if scenario.run.fmus is FmuKind.STANDALONE:
        return standalone_track(scenario, fmu_dir)
    track_path, _ = ensure_fmus(scenario, fmu_dir)
    return ExtractedFMU.open(track_path)


def vehicle_fmu_subsystems(
    prepared: Prepared, backend: Backend, fmu_dir: str | Path | None = None
) -> tuple[Subsystem, Subsystem]:
    """The track (Track.fmu, Python or standalone in the scenario's FMI version, or in-process
    for the direct backend) and another tool's vehicle FMU, FMI 2.0 or 3.0
    (:mod:`wheelrail.host.foreign_vehicle`), checked and in initialisation mode."""
    scenario = prepared.scenario
    input_mode = input_mode_for(scenario)
    n = scenario.n_contacts
    if backend is Backend.DIRECT:
        track: Subsystem = DirectSubsystem("Track", force_names(n), track_component(track_setup(scenario), input_mode))
    else:
        track_params = track_parameters(scenario, input_mode)
        track_fmu = _track_alone(scenario, fmu_dir)
        try:
            check_fmi_version(track_fmu.md, track_fmu.path, scenario.run.fmi.standard)
            check_track_interface(track_fmu.md, input_mode is InputMode.STEP_END, track_params, n)
        except BaseException:
            track_fmu.remove()
            raise
        track = open_subsystem(track_fmu, force_names(n), track_params, "Track", scenario.run.tend)
    try:
        return track, prepared.vehicle(scenario.run.tend)
    except BaseException:
        track.terminate()
        raise

"""Run a scenario: build the two subsystems (FMUs through fmpy, or in-process) and couple them."""
from __future__ import annotations

import contextlib
import signal
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

from fmpy import read_model_description

from ..choices import parse_choice

from ..cosim.component import InputMode
from ..cosim.interface import force_names, rail_names
from ..cosim.master import SimulationResult, check_memory, simulate
from ..errors import ScenarioError
from ..cosim.direct import DirectSubsystem, track_component
from ..cosim.subsystem import Subsystem
from ..model.assemble import check_dynamic_contacts, direct_subsystems, input_mode_for, run_plan, track_setup
from ..model.choices import Backend
from ..model.fmu_parameters import track_parameters, track_trailing, vehicle_parameters
from ..model.scenario import Scenario
from .cache import ensure_fmus
from .fmpy_subsystem import FMUSubsystem
from .foreign_vehicle import Prepared, check_explicit_run, prepare
from .interface import check_contact_positions, check_track_interface, check_vehicle_interface, vehicle_offsets


@dataclass
class RunOutput:
    """The scenario as it ran (a vehicle FMU's P0 fixed), its result, and for a vehicle FMU
    what the summary reports about it (``notes``: P0's source, the coupling, ignored keys)."""

    scenario: Scenario
    result: SimulationResult
    notes: dict[str, Any] = field(default_factory=dict)


def fmu_subsystems(
    scenario: Scenario, input_mode: InputMode, fmu_dir: str | Path | None = None
) -> tuple[FMUSubsystem, FMUSubsystem]:
    """Check the FMUs (build records and interfaces), then instantiate and parameterise both
    for ``scenario`` (in initialisation mode)."""
    track_path, vehicle_path = ensure_fmus(scenario, fmu_dir)
    needs_state = input_mode is InputMode.STEP_END  # the step iteration rolls back
    track_params, vehicle_params = track_parameters(scenario, input_mode), vehicle_parameters(scenario, input_mode)
    n = scenario.n_contacts
    vehicle_md = read_model_description(str(vehicle_path))
    check_track_interface(read_model_description(str(track_path)), needs_state, track_params, n)
    check_vehicle_interface(vehicle_md, scenario.n_masses, needs_state, vehicle_params, n)
    check_contact_positions(track_path.name, track_trailing(track_params), vehicle_path.name,
                            vehicle_offsets(vehicle_md))
    track = FMUSubsystem(track_path, force_names(n), track_params, "Track", scenario.tend)
    try:
        vehicle = FMUSubsystem(vehicle_path, rail_names(n), vehicle_params, "Vehicle", scenario.tend)
    except BaseException:
        track.terminate()
        raise
    return track, vehicle


def vehicle_fmu_subsystems(
    prepared: Prepared, backend: Backend, fmu_dir: str | Path | None = None
) -> tuple[Subsystem, Subsystem]:
    """The track (Track.fmu, or in-process for the direct backend) and another tool's
    vehicle FMU (:mod:`wheelrail.host.foreign_vehicle`), checked and in initialisation mode."""
    scenario = prepared.scenario
    input_mode = input_mode_for(scenario)
    n = scenario.n_contacts
    if backend is Backend.DIRECT:
        track: Subsystem = DirectSubsystem("Track", force_names(n), track_component(track_setup(scenario), input_mode))
    else:
        track_path, _ = ensure_fmus(scenario, fmu_dir)
        track_params = track_parameters(scenario, input_mode)
        check_track_interface(read_model_description(str(track_path)), input_mode is InputMode.STEP_END,
                              track_params, n)
        track = FMUSubsystem(track_path, force_names(n), track_params, "Track", scenario.tend)
    try:
        return track, prepared.vehicle(scenario.tend)
    except BaseException:
        track.terminate()
        raise


def _run_vehicle_fmu(
    scenario: Scenario, backend: Backend, fmu_dir: str | Path | None, progress: Callable[[int], None] | None,
) -> RunOutput:
    prepared = prepare(scenario)  # checks everything and fixes P0 before the run
    scenario = prepared.scenario
    with interrupt_between_steps(progress) as step:
        track, vehicle = vehicle_fmu_subsystems(prepared, backend, fmu_dir)
        try:
            result = simulate(track, vehicle, run_plan(scenario), step)
        finally:
            track.terminate()
            vehicle.terminate()
    if prepared.explicit:  # never silently first order, never a chattering result
        check_explicit_run(prepared.interface.label, result)
        result.status = "warning"
        result.message = "; ".join(filter(None, [
            result.message, f"explicit first-order coupling ({prepared.interface.no_feedthrough}, no loop solve)"]))
    return RunOutput(scenario, result, dict(prepared.notes))


@contextlib.contextmanager
def interrupt_between_steps(progress: Callable[[int], None] | None) -> Iterator[Callable[[int], None]]:
    """Defer Ctrl-C to the next communication point: SIGINT only sets a flag, and the
    returned step callback raises KeyboardInterrupt after the step that follows.  An
    interrupt inside an FMU call would be turned into fmi2Fatal by the FMU (it runs
    Python in this interpreter) or crash the host; between steps every FMU is consistent
    and can be terminated and freed.  Without a main thread's signal: no deferral."""
    pending = threading.Event()

    def step(n: int) -> None:
        if progress is not None:
            progress(n)
        if pending.is_set():
            raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        yield step
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: pending.set())
    try:
        yield step
    finally:
        signal.signal(signal.SIGINT, previous)
    if pending.is_set():
        raise KeyboardInterrupt


def run_scenario(
    scenario: Scenario,
    backend: str | Backend | None = None,
    fmu_dir: str | Path | None = None,
    progress: Callable[[int], None] | None = None,
) -> RunOutput:
    """Run ``scenario`` with the given backend ("fmu", "direct" or "batch"; default: the scenario's)."""
    try:
        backend = parse_choice(Backend, "backend", backend or scenario.backend)
    except ValueError as exc:
        raise ScenarioError(str(exc), key="backend") from None
    plan = run_plan(scenario)
    check_memory(plan.n_steps, plan.n_dofs)  # the time grid and its memory, before building anything
    check_dynamic_contacts(scenario)  # wheels the dynamic track can couple, before any FMU or fit
    if backend is Backend.BATCH:  # a batch of one (wheelrail.model.batch; sweeps run many)
        from ..model.batch import run_single

        return RunOutput(scenario, run_single(scenario, progress=progress))
    if scenario.vehicle_fmu:
        return _run_vehicle_fmu(scenario, backend, fmu_dir, progress)
    if backend is Backend.DIRECT:
        track, vehicle = direct_subsystems(scenario)
        try:
            return RunOutput(scenario, simulate(track, vehicle, plan, progress))
        finally:
            track.terminate()
            vehicle.terminate()
    with interrupt_between_steps(progress) as step:
        track, vehicle = fmu_subsystems(scenario, input_mode_for(scenario), fmu_dir)
        try:
            result = simulate(track, vehicle, plan, step)
        finally:
            track.terminate()
            vehicle.terminate()
    return RunOutput(scenario, result)

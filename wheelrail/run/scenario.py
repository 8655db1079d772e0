"""Run one scenario on its backend: ``direct`` (the physics in-process), ``batch`` (the lockstep
engine, a batch of one) or ``fmu`` (Track.fmu and Vehicle.fmu through fmpy); a vehicle FMU of
another tool with either of the first.  The FMI host side (:mod:`wheelrail.host`) is imported
only where FMUs run, so the in-process backends never load fmpy."""
from __future__ import annotations

import contextlib
import signal
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

from ..choices import parse_choice
from ..cosim.master import RunPlan, SimulationResult, check_memory, simulate
from ..cosim.subsystem import Subsystem
from ..errors import ScenarioError
from ..model.assemble import (
    check_dynamic_contacts,
    direct_subsystems,
    input_mode_for,
    run_plan,
)
from ..model.choices import Backend, FmuKind
from ..model.scenario import Scenario
from .batch import run_single


@dataclass
class RunOutput:
    """The scenario as it ran (a vehicle FMU's P0 fixed), its result, and for a vehicle FMU
    what the summary reports about it (``notes``: P0's source, the coupling, ignored keys)."""

    scenario: Scenario
    result: SimulationResult
    notes: dict[str, Any] = field(default_factory=dict)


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


def _simulate(pair: Callable[[], tuple[Subsystem, Subsystem]], plan: RunPlan,
              progress: Callable[[int], None] | None) -> SimulationResult:
    """Build the pair, run the plan, terminate both whatever happens."""
    track, vehicle = pair()
    try:
        return simulate(track, vehicle, plan, progress)
    finally:
        track.terminate()
        vehicle.terminate()


def _run_fmus(scenario: Scenario, plan: RunPlan, fmu_dir: str | Path | None,
              progress: Callable[[int], None] | None) -> RunOutput:
    from ..host.run import fmu_subsystems  # fmpy: only where FMUs run

    with interrupt_between_steps(progress) as step:
        result = _simulate(lambda: fmu_subsystems(scenario, input_mode_for(scenario), fmu_dir), plan, step)
    return RunOutput(scenario, result)


def _run_standalone(scenario: Scenario, plan: RunPlan, fmu_dir: str | Path | None,
                    progress: Callable[[int], None] | None) -> RunOutput:
    """The standalone (C) pair in ``fmu_dir`` (built by ``wheelrail build --standalone``), or,
    without ``fmu_dir``, a pair built for the scenario into a temporary folder."""
    from ..host.standalone import standalone_subsystems  # fmpy: only where FMUs run

    build = fmu_dir is None
    with tempfile.TemporaryDirectory(prefix="wheelrail_standalone_run_") if build else \
            contextlib.nullcontext(fmu_dir) as folder:
        with interrupt_between_steps(progress) as step:
            result = _simulate(lambda: standalone_subsystems(scenario, folder, build), plan, step)
    return RunOutput(scenario, result)


def _run_vehicle_fmu(scenario: Scenario, backend: Backend, fmu_dir: str | Path | None,
                     progress: Callable[[int], None] | None) -> RunOutput:
    from ..host.foreign_vehicle import (  # another tool's FMU: fmpy
        check_explicit_run,
        prepare,
    )
    from ..host.run import vehicle_fmu_subsystems

    prepared = prepare(scenario)  # checks everything and fixes P0 before the run
    scenario = prepared.scenario
    with interrupt_between_steps(progress) as step:
        result = _simulate(lambda: vehicle_fmu_subsystems(prepared, backend, fmu_dir), run_plan(scenario), step)
    if prepared.explicit:  # never silently first order, never a chattering result
        check_explicit_run(prepared.interface.label, result)
        result.status = "warning"
        result.message = "; ".join(filter(None, [
            result.message, f"explicit first-order coupling ({prepared.interface.no_feedthrough}, no loop solve)"]))
    return RunOutput(scenario, result, dict(prepared.notes))


def run_scenario(
    scenario: Scenario,
    backend: str | Backend | None = None,
    fmu_dir: str | Path | None = None,
    progress: Callable[[int], None] | None = None,
    fmus: str | FmuKind | None = None,
) -> RunOutput:
    """Run ``scenario`` with the given backend ("fmu", "direct" or "batch"; default: the scenario's);
    the fmu backend runs the standalone (C) FMUs or, with ``fmus="python"``, the Python ones
    (default: the scenario's key `fmus`, "auto": :mod:`wheelrail.host.fmu_kind`).

    The Scenario is the one validation boundary: everything below takes its (validated, cached)
    physics objects as they are."""
    try:
        backend = parse_choice(Backend, "backend", backend or scenario.run.backend)
        fmus = parse_choice(FmuKind, "fmus", fmus or scenario.run.fmus)
    except ValueError as exc:
        raise ScenarioError(str(exc), key="fmus" if "fmus" in str(exc) else "backend") from None
    if fmus is FmuKind.STANDALONE and backend is not Backend.FMU:
        raise ScenarioError(f'`fmus` = "standalone" runs the fmu backend only, not {backend.value!r}', key="fmus")
    plan = run_plan(scenario)
    check_memory(plan.n_steps, plan.n_dofs)  # the time grid and its memory, before building anything
    if backend is Backend.DIRECT and not scenario.vehicle.vehicle_fmu:  # track_setup checks the wheels before its fit
        return RunOutput(scenario, _simulate(lambda: direct_subsystems(scenario), plan, progress))
    check_dynamic_contacts(scenario)  # wheels the dynamic track can couple, before any FMU or fit
    if backend is Backend.BATCH:  # a batch of one (sweeps run many: wheelrail.run.batch)
        return RunOutput(scenario, run_single(scenario, progress=progress))
    if backend is Backend.FMU:  # the kind that runs: `auto` resolved (wheelrail.host.fmu_kind)
        from ..host.fmu_kind import resolve_kind

        fmus = resolve_kind(fmus, scenario, fmu_dir)
        if fmus is not scenario.run.fmus:
            scenario = scenario.replace(fmus=fmus)
    if scenario.vehicle.vehicle_fmu:
        return _run_vehicle_fmu(scenario, backend, fmu_dir, progress)
    if fmus is FmuKind.STANDALONE:
        return _run_standalone(scenario, plan, fmu_dir, progress)
    return _run_fmus(scenario, plan, fmu_dir, progress)

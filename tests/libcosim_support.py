"""Run the wheelrail FMUs in libcosim (the ``libcosimpy`` wheel), for test_libcosim and test_ssp.

libcosim is the Open Simulation Platform's C++ co-simulation engine.  Its fixed-step
algorithm is an explicit (Jacobi) master: at every communication point it copies each
connected output to its input once and steps every slave, with no iteration.

Traps handled here:

* libcosimpy does not check that ``CosimLocalSlave`` could load the FMU: a NULL slave makes
  ``add_local_slave`` segfault.  :func:`add_slave` checks and raises with libcosim's error.
* libcosim loads FMI 2.0 only; handed an FMI 3.0 FMU it gives such a NULL slave.
  :func:`add_slave` and :func:`ssp_execution` refuse one before libcosimpy sees it, in one line
  (:func:`wheelrail.host.interface.check_fmi2_host`).
* ``simulate_until`` returns True even when values went NaN: callers check finiteness.
* ``time_series_real_samples(index, ref, 0, n)`` may stop one sample short of the last
  step; :func:`_series` reads on until it has every step.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

NS_PER_S = 1_000_000_000  # libcosim's time unit is the nanosecond


def _libcosim() -> None:
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)  # its default level prints every FMI Library debug line


def to_ns(seconds: float) -> int:
    """Seconds -> libcosim's integer nanoseconds."""
    return round(seconds * NS_PER_S)


@dataclass(frozen=True)
class CosimSeries:
    """Recorded time series: t [s] and one array per observed variable."""

    t: np.ndarray
    values: dict[str, np.ndarray]
    completed: bool  # simulate_until's return value (True even after NaNs)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]

    def all_finite(self) -> bool:
        return all(bool(np.all(np.isfinite(v))) for v in self.values.values())


def add_slave(execution: Any, fmu: str | Path, name: str) -> int:
    """Add ``fmu`` as a local slave called ``name``; its index.  Raises if libcosim cannot load it."""
    from libcosimpy._internal import get_last_error_message
    from libcosimpy.CosimSlave import CosimLocalSlave

    from wheelrail.host.interface import check_fmi2_host

    check_fmi2_host(fmu, Path(fmu).name)
    slave = CosimLocalSlave(str(fmu), name)
    if not slave.ptr():
        raise RuntimeError(f"libcosim cannot load {fmu}: {get_last_error_message()}")
    index = execution.add_local_slave(slave)
    if index < 0:
        raise RuntimeError(f"libcosim cannot add {fmu}: {get_last_error_message()}")
    return index


def variables(execution: Any, index: int) -> dict[str, tuple[int, Any]]:
    """Variable name -> (value reference, CosimVariableType) of slave ``index``."""
    from libcosimpy.CosimEnums import CosimVariableType

    return {v.name.decode(): (v.reference, CosimVariableType(v.type)) for v in execution.slave_variables(index)}


def set_initial_values(execution: Any, index: int, values: Mapping[str, float | str]) -> None:
    """Set parameter start values of slave ``index`` (Real, Integer or String) before the run."""
    table = variables(execution, index)
    for name, value in values.items():
        if name not in table:
            raise KeyError(f"slave {index} has no variable `{name}`")
        ref = table[name][0]
        if isinstance(value, str):
            ok = execution.string_initial_value(index, ref, value)
        elif isinstance(value, int) and not isinstance(value, bool):  # an Integer parameter (seed)
            ok = execution.integer_initial_value(index, ref, value)
        else:
            ok = execution.real_initial_value(index, ref, float(value))
        if not ok:
            raise RuntimeError(f"libcosim refused the start value {name} = {value!r}")


def connect(execution: Any, source: tuple[int, str], target: tuple[int, str]) -> None:
    """Connect the Real output ``source`` = (slave, name) to the Real input ``target``."""
    out_ref = variables(execution, source[0])[source[1]][0]
    in_ref = variables(execution, target[0])[target[1]][0]
    from libcosimpy._internal import get_last_error_message
    from libcosimpy.CosimConstants import success

    # returns libcosim's C status (0 = success), unlike the start-value setters' bool
    if execution.connect_real_variables(source[0], out_ref, target[0], in_ref) != success:
        raise RuntimeError(f"libcosim cannot connect {source} -> {target}: {get_last_error_message()}")


def run(execution: Any, observed: Mapping[str, tuple[int, str]], tend: float, step: float) -> CosimSeries:
    """Observe the Real variables ``observed`` (label -> (slave, name)), simulate to ``tend``
    with communication step ``step`` [s] and return every communication point 0..tend."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver

    n = round(tend / step)
    observer = CosimObserver.create_time_series(buffer_size=n + 16)
    execution.add_observer(observer)
    refs = {}
    for label, (index, name) in observed.items():
        refs[label] = (index, variables(execution, index)[name][0])
        observer.start_time_series(index, refs[label][1], CosimVariableType.REAL)
    completed = bool(execution.simulate_until(to_ns(tend)))
    values, t = {}, None
    for label, (index, ref) in refs.items():
        times, values[label] = _series(observer, index, ref, n)
        t = times if t is None else t
    return CosimSeries(t=t, values=values, completed=completed)


def _series(observer: Any, index: int, ref: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    times, steps, vals = [], [], []
    start = 0
    while start <= n:
        ts, ss, vs = observer.time_series_real_samples(index, ref, start, n + 1 - start)
        if not ss:
            break
        times += ts
        steps += ss
        vals += vs
        start = ss[-1] + 1
    if steps != list(range(n + 1)):
        raise RuntimeError(f"libcosim recorded steps {steps[:3]}..{steps[-3:]}, expected 0..{n}")
    return np.asarray(times, dtype=float) / NS_PER_S, np.asarray(vals, dtype=float)


def fixed_step_execution(step: float) -> Any:
    """An empty execution with libcosim's fixed-step algorithm."""
    _libcosim()
    from libcosimpy.CosimExecution import CosimExecution

    return CosimExecution.from_step_size(to_ns(step))


def ssp_execution(path: str | Path, step: float | None = None) -> Any:
    """An execution loaded by ``CosimExecution.from_ssp_file`` (the step from the SSP's
    OSP annotation unless ``step`` is given); an SSP holding an FMI 3.0 FMU is refused first."""
    import zipfile

    from wheelrail.host.interface import check_fmi2_host

    with zipfile.ZipFile(path) as ssp:
        for member in (m for m in ssp.namelist() if m.endswith(".fmu")):
            check_fmi2_host(ssp.read(member), f"{Path(path).name}:{member}")
    _libcosim()
    from libcosimpy.CosimExecution import CosimExecution

    if step is None:
        return CosimExecution.from_ssp_file(str(path))
    return CosimExecution.from_ssp_file(str(path), to_ns(step))


def run_track_vehicle(
    track: str | Path,
    vehicle: str | Path,
    track_values: Mapping[str, float | str],
    vehicle_values: Mapping[str, float | str],
    tend: float,
    step: float,
) -> CosimSeries:
    """Track.fmu and Vehicle.fmu as two libcosim slaves, P and u_rail connected, run with
    the fixed-step algorithm; observes Track w0, u_rail and Vehicle P."""
    execution = fixed_step_execution(step)
    ti = add_slave(execution, track, "Track")
    vi = add_slave(execution, vehicle, "Vehicle")
    set_initial_values(execution, ti, track_values)
    set_initial_values(execution, vi, vehicle_values)
    connect(execution, (vi, "P"), (ti, "P"))
    connect(execution, (ti, "u_rail"), (vi, "u_rail"))
    return run(execution, {"w0": (ti, "w0"), "u_rail": (ti, "u_rail"), "P": (vi, "P")}, tend, step)

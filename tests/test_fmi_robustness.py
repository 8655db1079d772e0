"""FMI API robustness of Track.fmu and Vehicle.fmu, through fmpy's FMU2Slave:

* 100 fmi2Instantiate/fmi2FreeInstance cycles: bounded memory growth (RSS, after warm-up);
  many steps of one instance: no growth;
* fmi2Reset, then the same run again: bit for bit the first run;
* fmi2GetFMUstate -> fmi2SerializeFMUstate -> fmi2DeSerializeFMUstate -> fmi2SetFMUstate,
  in the same and in a fresh instance: the continuation is bit for bit the original;
* a bad parameter value: fmi2Error from fmi2ExitInitializationMode with a log message naming
  the parameter; the instance is then in FMI's error state (fmi2DoStep and fmi2Terminate
  refused with fmi2Error, getters allowed) without a crash; free still works.

The FMUs carry wheelrail's own FMI binary (fmu_src/native, docs/fmus.md), which returns the
statuses the slave reports.  pythonfmu 0.7's own binary (the fallback where no C compiler
exists) returned fmi2OK there, and leaked at every fmi2Instantiate (it ran the slave script
again in a new namespace, never freed): bench/native_overhead.py compares the two.
"""
from __future__ import annotations

import gc
import os
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
import pytest

from conftest import FMI2_ERROR, FMI2_OK, FmuInstance
from wheelrail.cosim.component import InputMode
from wheelrail.model.fmu_parameters import track_parameters, vehicle_parameters
from wheelrail.io.scenario_files import builtin

CYCLES = 100
WARM_UP = 10
#: RSS growth allowed over CYCLES instantiate/free cycles after the warm-up.  Measured 0.4-0.5
#: MB with wheelrail's binary, 1.0-1.8 MB with pythonfmu 0.7's (bench/native_overhead.py): the
#: bound admits the fallback binary too.
CYCLE_GROWTH_BOUND = 4e6  # [B]
STEPS = 5000
#: Growth allowed for one instance: RSS over STEPS steps (measured 0) and Python-level
#: allocations over TRACED_STEPS more (measured ~5 kB: tracemalloc's own snapshots).
STEP_GROWTH_BOUND = 1e6  # [B]
STEP_TRACED_BOUND = 50e3  # [B]
TRACED_STEPS = 2000
H = 1e-4  # [s]


def rss() -> int:
    """Resident set size of this process [B] (/proc/self/statm, field 2, in pages)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _dynamic_track() -> dict[str, float | str]:
    return track_parameters(builtin("paper-fig8b-dynamic").replace(irregularity="corrugation", x_z1=0.0),
                            InputMode.SAMPLE)


def _vehicle() -> dict[str, float | str]:
    return vehicle_parameters(builtin("paper-fig8b"), InputMode.SAMPLE)


#: (FMU file, parameters, input, input at t [s], outputs)
CASES = {
    "track": ("Track.fmu", _dynamic_track, "P", lambda t: 98.1e3 * (1 + 0.1 * np.sin(2 * np.pi * 50 * t)),
              ("w0", "z", "u_rail")),
    "vehicle": ("Vehicle.fmu", _vehicle, "u_rail", lambda t: 1e-4 * np.sin(2 * np.pi * 50 * t),
                ("P", "w[1]", "w[2]", "w[3]")),
}


def status(call: Callable[[], object]) -> int:
    """The fmi2Status a call through fmpy returned (fmpy raises on > fmi2Warning)."""
    from fmpy.fmi1 import FMICallException

    try:
        call()
    except FMICallException as exc:
        return exc.status
    return FMI2_OK


def _drive(inst: FmuInstance, input_name: str, u: Callable, outputs: Sequence[str], k0: int, n: int,
           record: bool = True) -> np.ndarray:
    """Steps k0..k0+n-1 with the input at t_k; the outputs after each step (only the
    last step's unless ``record``, so that memory tests measure the FMU, not the record)."""
    rows = []
    for k in range(k0, k0 + n):
        inst.set({input_name: float(u(k * H))})
        inst.step(k * H, H)
        row = inst.get(outputs)
        if record or k == k0 + n - 1:
            rows.append(row)
    return np.array(rows)


@pytest.fixture(params=sorted(CASES))
def case(request, fmu_dir: Path):
    fmu, params, input_name, u, outputs = CASES[request.param]
    return fmu_dir / fmu, params(), input_name, u, outputs


# -- memory -----------------------------------------------------------------------------
def test_instantiate_free_cycles_keep_memory_bounded(case, _unzipped) -> None:
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    path, params, input_name, _, _ = case
    md = read_model_description(str(path))
    vr = {v.name: v for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=_unzipped(path),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cycles")

    def cycle() -> None:
        slave.instantiate(loggingOn=True)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        for name, value in params.items():
            if vr[name].type == "String":
                slave.setString([vr[name].valueReference], [value])
            elif vr[name].type == "Integer":
                slave.setInteger([vr[name].valueReference], [int(value)])
            else:
                slave.setReal([vr[name].valueReference], [float(value)])
        slave.exitInitializationMode()
        for k in range(10):
            slave.doStep(k * H, H)
        slave.terminate()
        slave.fmi2FreeInstance(slave.component)  # FMU2Slave.freeInstance would also unload the library

    try:
        for _ in range(WARM_UP):
            cycle()
        gc.collect()
        before = rss()
        for _ in range(CYCLES):
            cycle()
        gc.collect()
        growth = rss() - before
    finally:
        slave.freeLibrary()
    assert growth < CYCLE_GROWTH_BOUND, f"{path.name}: RSS grew {growth / 1e6:.2f} MB in {CYCLES} cycles"


def test_many_steps_of_one_instance_do_not_grow_memory(case, open_fmu) -> None:
    """RSS stays flat, and so do Python-level allocations (tracemalloc, which also sees the
    objects the FMU binary creates through the C API)."""
    import tracemalloc

    path, params, input_name, u, outputs = case
    inst = open_fmu(path, values=params)
    inst.init()
    _drive(inst, input_name, u, outputs, 0, 500, record=False)
    gc.collect()
    before = rss()
    _drive(inst, input_name, u, outputs, 500, STEPS, record=False)
    gc.collect()
    grown = rss() - before
    tracemalloc.start()  # after the RSS measurement: its own bookkeeping takes memory
    try:
        start = tracemalloc.take_snapshot()
        _drive(inst, input_name, u, outputs, 500 + STEPS, TRACED_STEPS, record=False)
        gc.collect()
        traced = sum(d.size_diff for d in tracemalloc.take_snapshot().compare_to(start, "filename"))
    finally:
        tracemalloc.stop()
    assert grown < STEP_GROWTH_BOUND, f"{path.name}: RSS grew {grown / 1e6:.2f} MB in {STEPS} steps"
    assert traced < STEP_TRACED_BOUND, f"{path.name}: {traced / 1e3:.1f} kB traced growth in {TRACED_STEPS} steps"


# -- reset and state ----------------------------------------------------------------------
def test_reset_then_rerun_reproduces_the_first_run(case, open_fmu) -> None:
    path, params, input_name, u, outputs = case
    inst = open_fmu(path, values=params)
    inst.init()
    first = _drive(inst, input_name, u, outputs, 0, 100)
    inst.fmu.reset()
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set(params)
    inst.init()
    second = _drive(inst, input_name, u, outputs, 0, 100)
    np.testing.assert_array_equal(second, first)
    assert inst.errors() == []


def test_reset_restores_the_start_values(open_fmu, fmu_dir: Path) -> None:
    """After fmi2Reset the FMU is as instantiated: parameters back to their start values."""
    inst = open_fmu(fmu_dir / "Track.fmu", values={"track_model": "dynamic", "v": 50.0})
    inst.init()
    inst.fmu.reset()
    inst.fmu.enterInitializationMode()  # getters are not allowed in the instantiated state
    assert inst.get_string("track_model") == "quasi-static"
    assert inst.get(["v"]) == [100.0]


def test_serialized_state_round_trips(case, open_fmu) -> None:
    path, params, input_name, u, outputs = case
    original = open_fmu(path, values=params)
    original.init()
    _drive(original, input_name, u, outputs, 0, 50)
    state = original.fmu.getFMUstate()
    data = original.fmu.serializeFMUstate(state)
    assert isinstance(data, bytes) and len(data) > 0
    continuation = _drive(original, input_name, u, outputs, 50, 50)

    # the same instance, moved on, put back from the bytes
    restored = original.fmu.deSerializeFMUstate(data)
    original.fmu.setFMUstate(restored)
    np.testing.assert_array_equal(_drive(original, input_name, u, outputs, 50, 50), continuation)
    original.fmu.freeFMUstate(restored)
    original.fmu.freeFMUstate(state)

    # a fresh instance of the same FMU, only initialised, given the bytes
    fresh = open_fmu(path, values=params)
    fresh.init()
    fresh_state = fresh.fmu.deSerializeFMUstate(data)
    fresh.fmu.setFMUstate(fresh_state)
    np.testing.assert_array_equal(_drive(fresh, input_name, u, outputs, 50, 50), continuation)
    fresh.fmu.freeFMUstate(fresh_state)
    assert original.errors() == [] and fresh.errors() == []


# -- bad parameter values -------------------------------------------------------------------
BAD_PARAMETERS = [
    ("Vehicle.fmu", {"m[1]": -1.0}, "`m[1]`"),
    ("Vehicle.fmu", {"contact": "glue"}, "`contact`"),
    ("Vehicle.fmu", {"c[2]": float("nan")}, "`c[2]`"),
    ("Track.fmu", {"E": 0.0}, "`E`"),
    ("Track.fmu", {"track_model": "elastic"}, "`track_model`"),
    ("Track.fmu", {"v": 1e4}, "`v`"),  # above the critical velocity
]


@pytest.mark.parametrize("fmu, values, name", BAD_PARAMETERS, ids=[f"{f}-{n}" for f, _, n in BAD_PARAMETERS])
def test_bad_parameter_logs_fmi2error_and_refuses_steps(fmu: str, values: Mapping, name: str, open_fmu,
                                                        fmu_dir: Path) -> None:
    inst = open_fmu(fmu_dir / fmu, values=values)
    returned = status(inst.init)
    errors = [(s, m) for s, _, m in inst.messages if s == FMI2_ERROR]
    assert errors, inst.messages
    assert name in errors[0][1] and "invalid parameter" in errors[0][1], errors
    assert returned == FMI2_ERROR  # from fmi2ExitInitializationMode (wheelrail's native binary)

    for k in range(3):  # refused cleanly, every time, with the reason: the instance is in FMI's error state
        assert status(lambda: inst.step(k * H, H)) == FMI2_ERROR
    outputs = [v for v, var in inst.variables.items() if var.causality == "output"]
    assert all(np.isnan(inst.get(outputs)))  # getters stay allowed
    assert status(inst.fmu.terminate) == FMI2_ERROR  # FMI 2.0: no fmi2Terminate from the error state

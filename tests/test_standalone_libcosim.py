"""libcosim (libcosimpy) runs the standalone (C) FMUs: the SSP archive of the standalone
Track.fmu and Vehicle.fmu (``wheelrail export-ssp --fmus standalone``), loaded by
``CosimExecution.from_ssp_file`` as tests/test_ssp.py loads the Python one, gives what libcosim
driven slave by slave gives on the same FMUs and on the Python FMUs (<= 1e-9: the same explicit
scheme on FMUs that agree to 1e-9) and is as close to wheelrail's iterating master as the Python
SSP (test_ssp's tolerance); and the standalone WheelRail.fmu as libcosim's only slave equals the
direct backend within 1e-9 on the quasi-static Hertz case that the explicit master cannot couple
(tests/test_libcosim.py)."""
from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmu_src.standalone_coupled import build_standalone_wheelrail
from test_ssp import LIBCOSIM_STEP, LIBCOSIM_TEND, LIBCOSIM_TOLERANCE
from wheelrail import run_scenario
from wheelrail.cosim.component import InputMode
from wheelrail.io.ssp import export_ssp
from wheelrail.model.fmu_parameters import track_parameters, vehicle_parameters
from wheelrail.io.scenario_files import builtin

pytest.importorskip("libcosimpy")

#: FMUs that agree to 1e-9 under the same explicit scheme (tests/test_standalone_equal.py).
RTOL = 1e-9


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_libcosim_runs_the_standalone_ssp(fmu_dir: Path, tmp_path: Path) -> None:
    from libcosim_support import run, run_track_vehicle, ssp_execution

    base = builtin("paper-fig8b-dynamic").replace(tend=LIBCOSIM_TEND)
    scenario = base.replace(step=LIBCOSIM_STEP)
    path = export_ssp(scenario, tmp_path / "standalone.ssp", fmus="standalone")
    with zipfile.ZipFile(path) as z:
        z.extractall(tmp_path / "ssp")
    execution = ssp_execution(path)
    assert execution.num_slaves() == 2
    track = execution.slave_index_from_instance_name("Track")
    vehicle = execution.slave_index_from_instance_name("Vehicle")
    series = run(execution, {"w0": (track, "w0"), "P": (vehicle, "P")}, scenario.run.tend, scenario.run.step)
    assert series.completed and series.all_finite()

    values = track_parameters(scenario, InputMode.SAMPLE), vehicle_parameters(scenario, InputMode.SAMPLE)
    resources = tmp_path / "ssp" / "resources"
    ours = run_track_vehicle(resources / "Track.fmu", resources / "Vehicle.fmu", *values, scenario.run.tend,
                             scenario.run.step)
    np.testing.assert_array_equal(series["P"], ours["P"])
    np.testing.assert_array_equal(series["w0"], ours["w0"])
    python = run_track_vehicle(fmu_dir / "Track.fmu", fmu_dir / "Vehicle.fmu", *values, scenario.run.tend,
                               scenario.run.step)
    assert _rel(series["P"], python["P"]) <= RTOL and _rel(series["w0"], python["w0"]) <= RTOL

    reference = run_scenario(base, backend="direct").result
    every = round(base.run.step / scenario.run.step)
    dP = np.max(np.abs(series["P"][::every] - reference.P)) / base.P0
    dw = np.max(np.abs(series["w0"][::every] - reference.w0)) / np.max(np.abs(reference.w0))
    assert dP < LIBCOSIM_TOLERANCE and dw < LIBCOSIM_TOLERANCE, (dP, dw)


def test_libcosim_runs_the_standalone_wheelrail_fmu(tmp_path: Path) -> None:
    from libcosim_support import add_slave, fixed_step_execution, run

    s = builtin("paper-fig7c").replace(tend=0.1)
    fmu = build_standalone_wheelrail(s, tmp_path / "WheelRail.fmu")
    execution = fixed_step_execution(s.run.step)
    index = add_slave(execution, fmu, "WheelRail")
    series = run(execution, {"P": (index, "P"), "w0": (index, "w0")}, s.run.tend, s.run.step)
    assert series.completed and series.all_finite()
    direct = run_scenario(s, backend="direct").result
    P, w0 = np.ravel(direct.P), np.ravel(direct.w0)
    assert series["P"].shape == P.shape
    assert _rel(series["P"], P) <= RTOL and _rel(series["w0"], w0) <= RTOL

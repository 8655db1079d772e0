"""A vehicle-file scenario keeps its vehicle everywhere it travels (issue 10, point 4):

* the SSP archive of such a scenario carries that vehicle's Vehicle.fmu, not a chain;
* libcosim running the archive follows wheelrail's own run of the scenario (to the first-
  order error of its explicit coupling), and is far from what the default chain would give;
* a sweep over such a scenario builds the vehicle's FMUs and reproduces the direct runs;
* FMUs built for another vehicle are refused wherever they are offered (--fmu-dir).
"""
from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from conftest import RESILIENT_WHEEL_TOML
from wheelrail.cli import main
from wheelrail.errors import InterfaceError
from wheelrail.host.interface import read_build_record
from wheelrail.run import run_scenario
from wheelrail.io.ssp import export_ssp, load_ssp
from wheelrail.model.build_record import BuildRecord
from wheelrail.io.scenario_files import builtin, replaced

#: libcosim's explicit coupling needs a weak loop and a fine step (tests/test_ssp.py): the
#: dynamic track, 5e-6 s; max |dP|/P0 and |dw0|/max|w0| then stay below 5 % (first order).
LIBCOSIM_STEP = 5e-6
LIBCOSIM_TOLERANCE = 0.05


def resilient(**changes):
    return replaced(builtin("paper-fig8b-dynamic"), vehicle_file=str(RESILIENT_WHEEL_TOML), **changes)


def _archived_vehicle(ssp: Path, tmp_path: Path) -> Path:
    target = tmp_path / "archived-Vehicle.fmu"
    with zipfile.ZipFile(ssp) as archive:
        target.write_bytes(archive.read("resources/Vehicle.fmu"))
    return target


def test_the_ssp_of_a_vehicle_file_scenario_carries_its_vehicle(tmp_path, monkeypatch):
    monkeypatch.setenv("WHEELRAIL_CACHE", str(tmp_path / "cache"))
    scenario = resilient(tend=0.01)
    ssp = export_ssp(scenario, tmp_path / "resilient.ssp")
    vehicle = _archived_vehicle(ssp, tmp_path)
    assert read_build_record(vehicle).mismatch(BuildRecord.vehicle_of(scenario)) is None
    from fmpy import read_model_description

    names = {v.name for v in read_model_description(str(vehicle)).modelVariables}
    assert "w[4]" in names and "m[1]" not in names  # the file's 4 DOFs, no chain masses
    assert load_ssp(ssp) == scenario


def test_libcosim_on_that_ssp_follows_wheelrail_run(tmp_path, monkeypatch):
    pytest.importorskip("libcosimpy")
    from libcosim_support import run, ssp_execution

    monkeypatch.setenv("WHEELRAIL_CACHE", str(tmp_path / "cache"))
    base = resilient(tend=0.02)  # from rest: the sudden load's transient
    ssp = export_ssp(base.replace(step=LIBCOSIM_STEP), tmp_path / "resilient.ssp")
    execution = ssp_execution(ssp)
    track = execution.slave_index_from_instance_name("Track")
    vehicle = execution.slave_index_from_instance_name("Vehicle")
    series = run(execution, {"w0": (track, "w0"), "P": (vehicle, "P")}, base.run.tend, LIBCOSIM_STEP)
    assert series.completed and series.all_finite()

    reference = run_scenario(base, backend="direct").result
    every = round(base.run.step / LIBCOSIM_STEP)
    P, w0 = series["P"][::every], series["w0"][::every]
    dP = np.max(np.abs(P - reference.P)) / base.P0
    dw = np.max(np.abs(w0 - reference.w0)) / np.max(np.abs(reference.w0))
    assert dP < LIBCOSIM_TOLERANCE and dw < LIBCOSIM_TOLERANCE, (dP, dw)  # measured 0.0024 and 0.011
    # the test tells the vehicles apart: the chain the old export shipped is far off
    chain = run_scenario(base.replace(vehicle_file="", m=[1125.0, 2000.0, 6875.0, 6875.0],
                                      k=[6.3e6, 390e3, 390e3], c_vehicle=[23e3, 20e3, 20e3]),
                         backend="direct").result
    assert np.max(np.abs(chain.P - reference.P)) / base.P0 > 5 * LIBCOSIM_TOLERANCE  # measured 1.89


@pytest.mark.parametrize("fmus", ["python", "auto"])
def test_a_sweep_over_a_vehicle_file_scenario_builds_its_fmus(fmus, tmp_path, monkeypatch):
    """The Python pair built once for the vehicle file (its digest in the cache), the same bits
    as the in-process backend (1e-12: the summary's rounding); by default (auto) each case's own
    standalone pair, within 1e-9 (the C FMUs sum in another order)."""
    monkeypatch.setenv("WHEELRAIL_CACHE", str(tmp_path / "cache"))
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(
        f'scenario = "paper-fig8c"\nvehicle_file = "{RESILIENT_WHEEL_TOML}"\n'
        f'tend = 0.01\nbackend = "fmu"\nfmus = "{fmus}"\n[grid]\nv = [60.0, 100.0]\n'
    )
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    from wheelrail.sweep.store import read_results

    rows, _ = read_results(out)
    assert {r["status"] for r in rows} == {"ok"} and len({r["P_max"] for r in rows}) == 2
    if fmus == "python":
        digest = BuildRecord.vehicle_of(resilient()).vehicle_digest
        assert any(p.name.endswith(f"-V{digest}") for p in (tmp_path / "cache" / "fmus").iterdir())
    for row in rows:
        scenario = replaced(builtin("paper-fig8c"), vehicle_file=str(RESILIENT_WHEEL_TOML), tend=0.01, v=row["v"])
        direct = run_scenario(scenario, backend="direct").result
        assert row["P_max"] == pytest.approx(float(direct.P.max()), rel=1e-12 if fmus == "python" else 1e-9)


@pytest.mark.parametrize("command", ["run", "export-ssp"])
def test_fmus_of_another_vehicle_are_refused(command, fmu_dir, tmp_path, capsys):
    """--fmu-dir with the 3-mass chain FMUs for a 4-DOF vehicle file: exit 2, naming both."""
    toml = tmp_path / "resilient.toml"
    toml.write_text(f'scenario = "paper-fig8c"\nvehicle_file = "{RESILIENT_WHEEL_TOML}"\ntend = 0.01\n')
    out = ["--out", str(tmp_path / ("x.ssp" if command == "export-ssp" else "run"))]
    assert main([command, str(toml), *out, "--fmu-dir", str(fmu_dir)]) == 2
    err = capsys.readouterr().err
    assert "built for a chain of 3 masses" in err and "vehicle file of 4 DOFs" in err
    assert err.count("\n") == 1


def test_chain_fmus_of_another_length_are_refused(fmu_build, tmp_path, capsys):
    """--fmu-dir with 4-mass FMUs for paper-fig8c's 3 masses (issue 11, point 2)."""
    four = fmu_build(4).folder
    assert main(["run", "paper-fig8c", "--tend", "0.01", "--fmu-dir", str(four), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "built for a chain of 4 masses, the scenario needs a chain of 3 masses" in err
    with pytest.raises(InterfaceError):
        run_scenario(builtin("paper-fig8c").replace(tend=0.01), backend="fmu", fmu_dir=four)

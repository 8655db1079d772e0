"""Another tool's vehicle FMU in SSP (issue 15): `export-ssp` ships it unchanged, with its signs
and units on the connections (ssc:LinearTransformation); `load_ssp` reads it back; libcosim
runs the archive with the C vehicle FMU of tests/c_vehicle against Track.fmu."""
from __future__ import annotations

import json
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from vehicle_fmu_support import C_VEHICLE_MAP, chain_vehicle_fmu, compile_chain_vehicle
from wheelrail.cli import main
from wheelrail.errors import ScenarioError
from wheelrail.run import run_scenario
from wheelrail.io.ssp import export_ssp, load_ssp
from wheelrail.io.scenario_files import builtin, replaced

P0 = 98100.0
#: libcosim (one exchange per step) against wheelrail's loop solve on the dynamic track, 0.02 s at
#: 5e-6 s: max |dP| / P0 and max |dw0| / max |w0| (measured 0.026 and 0.021; first order in the
#: step, as for wheelrail's own Vehicle.fmu in tests/test_ssp.py, measured there 0.029 and 0.024).
LIBCOSIM_TOLERANCE = 0.05


@pytest.fixture(scope="module")
def c_fmu(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("c_vehicle_ssp")
    return chain_vehicle_fmu(compile_chain_vehicle(folder), folder / "Their.fmu")


def _scenario(fmu: Path, name: str = "paper-fig8c", **changes):
    return replaced(builtin(name), vehicle_fmu=str(fmu), vehicle_fmu_map=C_VEHICLE_MAP, vehicle_fmu_P0=P0,
                    vehicle_fmu_parameters={"m_body": 6875.0}, **changes)


def test_export_ships_the_fmu_unchanged_and_load_reads_it_back(c_fmu, fmu_dir, tmp_path) -> None:
    s = _scenario(c_fmu, tend=0.02)
    path = export_ssp(s, tmp_path / "their.ssp", fmu_dir)
    with zipfile.ZipFile(path) as z:
        assert z.read("resources/Vehicle.fmu") == c_fmu.read_bytes()
        ssd = z.read("SystemStructure.ssd").decode()
    assert 'startConnector="F_rail" endElement="Track" endConnector="P"' in ssd
    assert '<ssc:LinearTransformation factor="-1000.0" offset="0.0"' in ssd  # kN, up positive -> N, compression
    assert 'endConnector="z_rail"' in ssd and '<ssc:LinearTransformation factor="-1.0"' in ssd
    loaded = load_ssp(path)
    fmu = Path(loaded.vehicle.vehicle_fmu)
    assert fmu.name == "Their.fmu" and fmu.read_bytes() == c_fmu.read_bytes()
    assert replaced(loaded, vehicle_fmu=s.vehicle.vehicle_fmu) == s
    np.testing.assert_array_equal(run_scenario(loaded, backend="direct").result.P,
                                  run_scenario(s, backend="direct").result.P)


def test_libcosim_runs_the_exported_ssp(c_fmu, fmu_dir, tmp_path) -> None:
    pytest.importorskip("libcosimpy")
    from libcosim_support import run, ssp_execution

    base = _scenario(c_fmu, "paper-fig8c-dynamic", tend=0.02)
    s = base.replace(step=5e-6)
    execution = ssp_execution(export_ssp(s, tmp_path / "their.ssp", fmu_dir))
    track = execution.slave_index_from_instance_name("Track")
    vehicle = execution.slave_index_from_instance_name("Vehicle")
    series = run(execution, {"w0": (track, "w0"), "P": (track, "P"), "F_rail": (vehicle, "F_rail")}, s.run.tend,
                 s.run.step)
    assert series.completed and series.all_finite()
    # libcosim applied the connection's transformation (one step late: it is a Jacobi master)
    np.testing.assert_allclose(series["P"][1:], -1000.0 * series["F_rail"][:-1], rtol=1e-12, atol=1e-9)
    reference = run_scenario(base, backend="fmu", fmu_dir=fmu_dir).result
    every = round(base.run.step / s.run.step)
    dP = np.max(np.abs(series["P"][::every] - reference.P)) / P0
    dw = np.max(np.abs(series["w0"][::every] - reference.w0)) / np.max(np.abs(reference.w0))
    assert dP < LIBCOSIM_TOLERANCE and dw < LIBCOSIM_TOLERANCE, (dP, dw)


def test_wheelrail_run_of_the_ssp(c_fmu, fmu_dir, tmp_path, capsys) -> None:
    path = export_ssp(_scenario(c_fmu, tend=0.02), tmp_path / "their.ssp", fmu_dir)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--fmu-dir", str(fmu_dir), "--no-plot"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["vehicle_fmu"]["variables"]["P"] == "F_rail" and summary["P0"] == P0


def test_a_transformation_that_is_not_the_units_sign_flip_is_refused(c_fmu, fmu_dir, tmp_path) -> None:
    path = export_ssp(_scenario(c_fmu, tend=0.02), tmp_path / "their.ssp", fmu_dir)
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    ssd = folder / "SystemStructure.ssd"
    ssd.write_text(ssd.read_text().replace('factor="-1000.0"', 'factor="-1.0"'))
    with pytest.raises(ScenarioError, match=r"`F_rail` to Track.P: the transformation \(factor -1, offset 0\) is "
                                            r"not a sign flip of its unit 'kN'"):
        load_ssp(folder)


# -- an FMI 3.0 vehicle (issue 23, "SSP") -----------------------------------------------------------
def _fmi3_vehicle(folder: Path, scalars: bool) -> Path:
    from fmi3_vehicle_support import Variant, compile_wheel_chains, wheel_chains_fmu

    return wheel_chains_fmu(compile_wheel_chains(folder), folder / "Their3.fmu", 1, Variant(scalars=scalars))


def _fmi3_scenario(fmu: Path, scalars: bool):
    index = "" if scalars else "[1]"
    vmap = {"P": {"name": f"wheel_force{index}", "sign": -1}, "u_rail": {"name": f"rail_height{index}", "sign": -1},
            "outputs": [{"name": f"{n}_height{index}", "sign": -1} for n in ("wheel", "bogie", "body")]}
    return replaced(builtin("paper-fig8c"), vehicle_fmu=str(fmu), vehicle_fmu_map=vmap, vehicle_fmu_P0=P0, tend=0.02)


def test_an_fmi3_vehicle_with_scalar_connectors_is_exported_and_read_back(fmu_dir, tmp_path) -> None:
    """SSP 1.0 connects scalars: an FMI 3.0 vehicle whose interface is scalar Float64 goes into the
    archive unchanged, its connectors typed ssc:Real with the FMU's units, and comes back as the
    same scenario, whose run it gives bit for bit."""
    fmu = _fmi3_vehicle(tmp_path, scalars=True)
    s = _fmi3_scenario(fmu, scalars=True)
    path = export_ssp(s, tmp_path / "their3.ssp", fmu_dir)
    with zipfile.ZipFile(path) as z:
        assert z.read("resources/Vehicle.fmu") == fmu.read_bytes()
        ssd = z.read("SystemStructure.ssd").decode()
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}
    vehicle = ET.fromstring(ssd).find(".//ssd:Component[@name='Vehicle']", ns)
    kinds = {c.get("name"): (c.get("kind"), c[0].tag.split("}")[1], c[0].get("unit"))
             for c in vehicle.findall("ssd:Connectors/ssd:Connector", ns)}
    assert kinds["wheel_force"] == ("output", "Real", "kN") and kinds["rail_height"] == ("input", "Real", "m")
    assert 'startConnector="wheel_force" endElement="Track" endConnector="P"' in ssd
    loaded = load_ssp(path)
    assert replaced(loaded, vehicle_fmu=s.vehicle.vehicle_fmu) == s
    np.testing.assert_array_equal(run_scenario(loaded, backend="direct").result.P,
                                  run_scenario(s, backend="direct").result.P)


def test_an_fmi3_vehicle_with_array_connectors_is_refused_in_one_line(fmu_dir, tmp_path) -> None:
    from wheelrail.errors import InterfaceError

    s = _fmi3_scenario(_fmi3_vehicle(tmp_path, scalars=False), scalars=False)
    with pytest.raises(InterfaceError) as err:
        export_ssp(s, tmp_path / "their3.ssp", fmu_dir)
    msg = str(err.value)
    assert "\n" not in msg and "is an array" in msg and "SSP 1.0" in msg
    assert not (tmp_path / "their3.ssp").exists()

"""A Vehicle FMU built from a vehicle file: its modelDescription, runs against the
unchanged Track.fmu and master, and the interface check that refuses misfit FMUs."""
from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from wheelrail.errors import InterfaceError
from wheelrail.host.interface import check_track_interface, check_vehicle_interface
from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import builtin, replaced

from conftest import RESILIENT_WHEEL_TOML

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def toml_fmu_dir(tmp_path_factory, fmu_dir, vehicle_toml_fmu) -> Path:
    """Track.fmu of the chain build beside the resilient-wheel Vehicle.fmu."""
    folder = tmp_path_factory.mktemp("toml_fmu_dir")
    shutil.copy2(fmu_dir / "Track.fmu", folder / "Track.fmu")
    shutil.copy2(vehicle_toml_fmu, folder / "Vehicle.fmu")
    return folder


def scenario(**changes):
    return replaced(builtin("paper-fig8c"), vehicle_file=str(RESILIENT_WHEEL_TOML), initial="static", **changes)


def test_validate_fmu_reports_nothing(vehicle_toml_fmu):
    assert validate_fmu(str(vehicle_toml_fmu)) == []


def test_model_description(vehicle_toml_fmu, fmu_dir):
    md = read_model_description(str(vehicle_toml_fmu))
    chain = read_model_description(str(fmu_dir / "Vehicle.fmu"))
    names = [v.name for v in md.modelVariables]
    assert names == ["C_H", "k_c", "contact", "initial", "g", "input_mode", "u_rail", "P",
                     "w[1]", "w[2]", "w[3]", "w[4]"]
    same = {v.name: v for v in chain.modelVariables}
    for var in md.modelVariables:  # the chain's units, causalities and types
        if var.name in same and var.name != "w[4]":
            ref = same[var.name]
            assert (var.unit, var.causality, var.type) == (ref.unit, ref.causality, ref.type), var.name
    start = {v.name: v.start for v in md.modelVariables}
    assert start["initial"] == "static" and start["contact"] == "hertz"  # the file's defaults
    assert "tyre" in next(v for v in md.modelVariables if v.name == "w[4]").description
    assert "resilient-wheel" in md.description and "step-end" in md.description
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    assert deps == {name: ["u_rail"] for name in ("P", "w[1]", "w[2]", "w[3]", "w[4]")}
    assert md.coSimulation.canGetAndSetFMUstate


@pytest.mark.parametrize("coupling", ["iterate", "loop-solve"])
def test_fmus_equal_direct_with_the_resilient_wheel(toml_fmu_dir, coupling):
    s = scenario(coupling=coupling, tend=0.24)  # past the start of the corrugation at 0.2 s
    fmu = run_scenario(s, backend="fmu", fmu_dir=toml_fmu_dir).result
    direct = run_scenario(s, backend="direct").result
    assert np.ptp(direct.P) > 1e3  # the corrugation is felt
    assert np.max(np.abs(fmu.P - direct.P)) <= 1e-9 * s.P0
    assert np.max(np.abs(fmu.w - direct.w)) <= 1e-9 * s.w_static
    assert np.max(np.abs(fmu.w0 - direct.w0)) <= 1e-9 * s.w_static
    np.testing.assert_array_equal(fmu.iterations, direct.iterations)


def test_the_cache_builds_the_vehicle_fmu_from_the_file(tmp_path, monkeypatch):
    monkeypatch.setenv("WHEELRAIL_CACHE", str(tmp_path))
    from wheelrail.host.cache import ensure_fmus
    from wheelrail.io.scenario_files import from_keys

    scenario = from_keys({"vehicle_file": str(RESILIENT_WHEEL_TOML)})
    track, vehicle = ensure_fmus(scenario)
    assert track.parent == vehicle.parent and "-V" in vehicle.parent.name
    assert [v.name for v in read_model_description(str(vehicle)).modelVariables][-1] == "w[4]"
    assert ensure_fmus(scenario) == (track, vehicle)  # cached


def test_cli_build_vehicle(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "wheelrail.cli", "build", "--vehicle", str(RESILIENT_WHEEL_TOML),
         "--out", str(tmp_path)],
        capture_output=True, text=True, cwd=ROOT, timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert validate_fmu(str(tmp_path / "Vehicle.fmu")) == [] and (tmp_path / "Track.fmu").is_file()
    bad = subprocess.run(
        [sys.executable, "-m", "wheelrail.cli", "build", "--vehicle", "none.toml", "--out", str(tmp_path)],
        capture_output=True, text=True, cwd=ROOT, timeout=60,
    )
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


# -- the interface check -------------------------------------------------------------------
def _broken_copy(src: Path, dest: Path, edit) -> Path:
    """A copy of ``src`` whose modelDescription.xml is ``edit(text)``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            zout.writestr(item, data)
    return dest


def _rename(old: str, new: str):
    return lambda xml: xml.replace(f'name="{old}"', f'name="{new}"')


def _strip_unit(name: str):
    def edit(xml: str) -> str:
        head, _, tail = xml.partition(f'name="{name}"')
        real = tail.index("<Real")
        end = tail.index("/>", real)
        element = tail[real:end]
        start = element.index(' unit="')
        stop = element.index('"', start + 7) + 1
        return head + f'name="{name}"' + tail[:real] + element[:start] + element[stop:] + tail[end:]
    return edit


def _unit(name: str, unit: str, new: str):
    return lambda xml: xml.replace(
        xml[xml.index(f'name="{name}"'):],
        xml[xml.index(f'name="{name}"'):].replace(f'unit="{unit}"', f'unit="{new}"', 1)
    )


@pytest.mark.parametrize(
    "edit, variable, what",
    [
        (_rename("P", "F_contact"), "`P`", "no output"),
        (_rename("u_rail", "u"), "`u_rail`", "no input"),
        (_strip_unit("P"), "`P`", "no unit"),
        (_strip_unit("u_rail"), "`u_rail`", "no unit"),
        (_unit("u_rail", "m", "N"), "`u_rail`", "unit 'N'"),
        (_rename("w[4]", "w_tyre"), "`w[4]`", "no output"),
    ],
)
def test_misfit_vehicle_fmus_are_refused(vehicle_toml_fmu, tmp_path, edit, variable, what):
    broken = _broken_copy(vehicle_toml_fmu, tmp_path / "Broken.fmu", edit)
    with pytest.raises(InterfaceError) as err:
        check_vehicle_interface(read_model_description(str(broken)), n_dofs=4)
    message = str(err.value)
    assert variable in message and what in message and "\n" not in message


def test_a_misfit_fmu_is_refused_before_the_run(toml_fmu_dir, fmu_dir, tmp_path):
    folder = tmp_path / "fmus"
    folder.mkdir()
    shutil.copy2(toml_fmu_dir / "Track.fmu", folder / "Track.fmu")
    _broken_copy(toml_fmu_dir / "Vehicle.fmu", folder / "Vehicle.fmu", _strip_unit("P"))
    with pytest.raises(InterfaceError, match="`P` has no unit"):
        run_scenario(scenario(tend=0.01), backend="fmu", fmu_dir=folder)
    # and a chain Vehicle.fmu for a vehicle-file scenario: its build record says so
    with pytest.raises(InterfaceError,
                       match=r"built for a chain of 3 masses, the scenario needs a vehicle file of 4 DOFs"):
        run_scenario(scenario(tend=0.01), backend="fmu", fmu_dir=fmu_dir)


def test_the_fitting_fmus_pass(toml_fmu_dir, fmu_dir):
    check_track_interface(read_model_description(str(toml_fmu_dir / "Track.fmu")), needs_state=True)
    check_vehicle_interface(read_model_description(str(toml_fmu_dir / "Vehicle.fmu")), 4, needs_state=True,
                            parameters=("C_H", "contact"))
    with pytest.raises(InterfaceError, match="no parameter `m\\[1\\]`"):
        check_vehicle_interface(read_model_description(str(toml_fmu_dir / "Vehicle.fmu")), parameters=("m[1]",))
    no_state = _broken_copy(fmu_dir / "Vehicle.fmu", toml_fmu_dir / "NoState.fmu",
                            lambda xml: xml.replace('canGetAndSetFMUstate="true"', 'canGetAndSetFMUstate="false"'))
    with pytest.raises(InterfaceError, match="iterate"):
        check_vehicle_interface(read_model_description(str(no_state)), needs_state=True)

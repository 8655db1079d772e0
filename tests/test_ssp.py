"""SSP 1.0: ``export_ssp``/``wheelrail export-ssp``, libcosim's ``from_ssp_file`` on the
exported archive, ``load_ssp``/``wheelrail run FILE.ssp`` on it and on an SSD written by hand."""
from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

from wheelrail.cli import main
from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import builtin, builtin_names
from wheelrail.io.ssp import export_ssp, load_ssp
from wheelrail.io.ssp.format import SSD_NAME

#: libcosim step for the exported paper-fig8b-dynamic: the explicit coupling's error is
#: first order in the step (test_libcosim), 5e-6 s keeps it to a few per cent.
LIBCOSIM_STEP = 5e-6
LIBCOSIM_TEND = 0.02
#: max |P - P_ref| / P0 and max |w0 - w0_ref| / max |w0_ref| (measured 0.029 and 0.024).
LIBCOSIM_TOLERANCE = 0.05


def _timeseries(folder: Path) -> str:
    return (folder / "timeseries.csv").read_text()


@pytest.fixture(scope="module")
def scenario_fmus(fmu_build, tmp_path_factory):
    """The FMU folder of a scenario: the chain's shared build, or its vehicle file's (built
    once per file)."""
    from fmu_src.build import build_scenario_fmus

    built: dict[str, Path] = {}

    def folder(scenario) -> Path:  # noqa: ANN001
        spec = scenario.vehicle.spec
        if spec is None:
            return fmu_build(scenario.n_masses).folder
        if spec.digest() not in built:
            built[spec.digest()] = tmp_path_factory.mktemp(f"fmus-{spec.name}")
            build_scenario_fmus(scenario, built[spec.digest()])
        return built[spec.digest()]

    return folder


@pytest.mark.parametrize("name", builtin_names())
def test_export_then_load_gives_the_scenario_back(name: str, scenario_fmus, tmp_path: Path) -> None:
    scenario = builtin(name)
    path = export_ssp(scenario, tmp_path / f"{name}.ssp", scenario_fmus(scenario))
    with zipfile.ZipFile(path) as archive:
        assert {SSD_NAME, "resources/Track.fmu", "resources/Vehicle.fmu"} <= set(archive.namelist())
        ssd = archive.read(SSD_NAME).decode()
    for i in range(1, scenario.n_contacts + 1) if scenario.n_contacts > 1 else ():
        assert f'startConnector="P[{i}]"' in ssd and f'endConnector="u_rail[{i}]"' in ssd
    assert load_ssp(path) == scenario


def test_libcosim_runs_the_exported_ssp(fmu_dir: Path, tmp_path: Path) -> None:
    """libcosim's CosimExecution.from_ssp_file loads the archive (FMUs, connections,
    parameter values, fixed step from the OSP annotation) and runs it: finite values,
    identical to libcosim driven slave by slave, close to wheelrail's iterating master."""
    pytest.importorskip("libcosimpy")
    from wheelrail.cosim.component import InputMode
    from libcosim_support import run, run_track_vehicle, ssp_execution
    from libcosimpy.CosimObserver import CosimObserver
    from wheelrail.model.fmu_parameters import track_parameters, vehicle_parameters

    base = builtin("paper-fig8b-dynamic").replace(tend=LIBCOSIM_TEND)
    scenario = base.replace(step=LIBCOSIM_STEP)
    path = export_ssp(scenario, tmp_path / "fig8b-dynamic.ssp", fmu_dir)

    execution = ssp_execution(path)
    assert execution.num_slaves() == 2
    track = execution.slave_index_from_instance_name("Track")
    vehicle = execution.slave_index_from_instance_name("Vehicle")
    last = CosimObserver.create_last_value()
    execution.add_observer(last)
    series = run(execution, {"w0": (track, "w0"), "P": (vehicle, "P")}, scenario.run.tend, scenario.run.step)
    assert series.completed and series.all_finite()
    assert np.allclose(series.t, scenario.run.step * np.arange(len(series.t)), rtol=0, atol=1e-12)
    # the String parameters reached the FMUs (libcosim only warns when a value cannot be set)
    assert last.last_string_values(track, [_vr(fmu_dir / "Track.fmu", "track_model")]) == [b"dynamic"]

    direct = run_track_vehicle(
        fmu_dir / "Track.fmu", fmu_dir / "Vehicle.fmu",
        track_parameters(scenario, InputMode.SAMPLE), vehicle_parameters(scenario, InputMode.SAMPLE),
        scenario.run.tend, scenario.run.step,
    )
    np.testing.assert_array_equal(series["P"], direct["P"])
    np.testing.assert_array_equal(series["w0"], direct["w0"])

    reference = run_scenario(base, backend="fmu", fmu_dir=fmu_dir).result
    every = round(base.run.step / scenario.run.step)
    dP = np.max(np.abs(series["P"][::every] - reference.P)) / base.P0
    dw = np.max(np.abs(series["w0"][::every] - reference.w0)) / np.max(np.abs(reference.w0))
    assert dP < LIBCOSIM_TOLERANCE and dw < LIBCOSIM_TOLERANCE, (dP, dw)


def _vr(fmu: Path, name: str) -> int:
    from fmpy import read_model_description

    return next(v.valueReference for v in read_model_description(str(fmu)).modelVariables if v.name == name)


def test_cli_export_and_run_ssp_equals_the_toml_run(fmu_dir: Path, tmp_path: Path) -> None:
    """`wheelrail export-ssp` then `wheelrail run FILE.ssp` (step and stop time from the
    SSP's experiment) gives the run of the scenario it came from, bit for bit."""
    toml = tmp_path / "short.toml"
    toml.write_text('scenario = "paper-fig8b-dynamic"\ntend = 0.02\n')
    ssp = tmp_path / "short.ssp"
    assert main(["export-ssp", str(toml), "--out", str(ssp), "--fmu-dir", str(fmu_dir)]) == 0
    common = ["--no-plot", "--fmu-dir", str(fmu_dir)]
    assert main(["run", str(ssp), "--out", str(tmp_path / "ssp"), *common]) == 0
    assert main(["run", str(toml), "--out", str(tmp_path / "toml"), *common]) == 0
    assert _timeseries(tmp_path / "ssp") == _timeseries(tmp_path / "toml")


def test_cli_export_ssp_refuses_another_suffix(tmp_path: Path) -> None:
    assert main(["export-ssp", "paper-fig8b", "--out", str(tmp_path / "x.zip")]) == 2


# -- an SSD written by hand ---------------------------------------------------------------
#: paper-fig7c (undamped chain, Hertz contact, Eq. 18 corrugation from 20 m) to 0.25 s,
#: written as another tool would: own component names, FMUs under other file names, only
#: the parameters that differ from the FMUs' start values (the corrugation and Table 1 are
#: the Track FMU's defaults), the Vehicle's in an external .ssv file, no wheelrail annotation.
HAND_SSD = """\
<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="hand-fig7c"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">
  <ssd:System name="undamped-over-corrugation">
    <ssd:Elements>
      <ssd:Component name="wheelset" type="application/x-fmu-sharedlibrary" source="resources/chain3.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u_rail" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="P" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="resources/undamped.ssv"/>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="rail" type="application/x-fmu-sharedlibrary" source="resources/rail.fmu">
        <ssd:Connectors>
          <ssd:Connector name="P" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="u_rail" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="rail">
                <ssv:Parameters>
                  <ssv:Parameter name="v"><ssv:Real value="100"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="rail" startConnector="u_rail" endElement="wheelset" endConnector="u_rail"/>
      <ssd:Connection startElement="wheelset" startConnector="P" endElement="rail" endConnector="P"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="0.25">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="8e-5"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""

HAND_SSV = """\
<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet version="1.0" name="undamped"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssv:Parameters>
    <ssv:Parameter name="c[1]"><ssv:Real value="0"/></ssv:Parameter>
    <ssv:Parameter name="c[2]"><ssv:Real value="0.0"/></ssv:Parameter>
    <ssv:Parameter name="contact"><ssv:String value="hertz"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""


@pytest.fixture
def hand_ssp(fmu_dir: Path, tmp_path: Path) -> Path:
    """HAND_SSD and HAND_SSV zipped with the N = 3 FMUs as another tool would lay them out."""
    path = tmp_path / "hand.ssp"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr(SSD_NAME, HAND_SSD)
        archive.writestr("resources/undamped.ssv", HAND_SSV)
        archive.write(fmu_dir / "Track.fmu", "resources/rail.fmu")
        archive.write(fmu_dir / "Vehicle.fmu", "resources/chain3.fmu")
    return path


def test_hand_written_ssd_maps_to_the_builtin(hand_ssp: Path) -> None:
    scenario = load_ssp(hand_ssp)
    expected = builtin("paper-fig7c").replace(tend=0.25)
    assert scenario.replace(name=expected.name, description=expected.description) == expected


def test_cli_run_hand_written_ssd_equals_the_builtin(hand_ssp: Path, fmu_dir: Path, tmp_path: Path) -> None:
    common = ["--no-plot", "--fmu-dir", str(fmu_dir)]
    assert main(["run", str(hand_ssp), "--out", str(tmp_path / "ssp"), *common]) == 0
    assert main(["run", "paper-fig7c", "--tend", "0.25", "--out", str(tmp_path / "builtin"), *common]) == 0
    ssp, reference = _timeseries(tmp_path / "ssp"), _timeseries(tmp_path / "builtin")
    assert ssp == reference
    assert len(ssp.splitlines()) > 3000  # 3126 points: it ran, over the corrugation's start at 0.2 s


def test_unpacked_ssd_folder_loads_too(hand_ssp: Path, tmp_path: Path) -> None:
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(hand_ssp) as archive:
        archive.extractall(folder)
    assert load_ssp(folder) == load_ssp(hand_ssp)
    assert load_ssp(folder / SSD_NAME) == load_ssp(hand_ssp)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda x: x.replace('<ssd:Connection startElement="wheelset"', '<ssd:Connection startElement="rail"'),
         "rail.P -> rail.P"),
        (lambda x: x.replace('name="v"', 'name="speed"'), "the FMU has no variable `speed`"),
        (lambda x: x.replace('name="v"', 'name="P"'), "`P` is an input"),
        (lambda x: x.replace('startTime="0"', 'startTime="1"'), "startTime"),
        (lambda x: x.replace("resources/rail.fmu", "resources/missing.fmu"), "'resources/missing.fmu'"),
    ],
)
def test_ssp_that_does_not_fit_is_refused_naming_why(edit, message: str, hand_ssp: Path, tmp_path: Path) -> None:
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(hand_ssp) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            dst.writestr(item, edit(data.decode()).encode() if item.filename == SSD_NAME else data)
    with pytest.raises(ValueError, match=re.escape(message)):
        load_ssp(broken)
    assert main(["run", str(broken), "--no-plot", "--out", str(tmp_path / "out")]) == 2


def test_missing_ssp_file_is_a_usage_error(tmp_path: Path) -> None:
    assert main(["run", str(tmp_path / "none.ssp")]) == 2



def test_cli_export_ssp_refuses_fmi3_arrays_in_one_line(tmp_path: Path, capsys) -> None:
    """The FMI 3.0 standalone FMUs carry the per-contact quantities as arrays (P, u_rail ...),
    which SSP 1.0 connectors cannot express: exit 2, one line naming the FMU, the variable and
    the way out; nothing written."""
    out = tmp_path / "x.ssp"
    code = main(["export-ssp", "paper-fig8b-dynamic", "--fmus", "standalone", "--fmi", "3", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and not out.exists()
    assert "\n" not in err and "Traceback" not in err
    assert re.search(r"(Track|Vehicle)\.fmu's (input|output) `\w+` is an array", err), err
    assert "SSP 1.0" in err and "--fmi 2" in err

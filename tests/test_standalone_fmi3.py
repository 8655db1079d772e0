"""The FMI 3.0 standalone (C) Track.fmu, Vehicle.fmu and WheelRail.fmu (fmu_src.standalone_fmi3):
valid (fmpy's validation, zero messages), per-contact arrays sized by the structural parameter
n_contacts (fixed by the build), units and display units, the build record; stepped through fmpy's
FMU3Slave they equal the FMI 2.0 standalone FMUs (the same C core) within 1e-12 relative on P and
w0, one wheel and the bogie (a vehicle file), both input modes; the statuses in FMI 3 terms, FMU
state get/set/serialise replaying a step bit for bit, fmi3Reset back to the start."""
from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from standalone_support import standalone_trio
from wheelrail.cosim.interface import per_contact
from wheelrail.model.build_record import BuildRecord, model_description_root
from wheelrail.model.choices import FmiVersion
from wheelrail.io.scenario_files import builtin

#: One wheel (the chain) and the bogie (a vehicle file, two wheels), both on the dynamic track.
SCENARIOS = ("paper-fig8c-dynamic", "bogie-fig8c-dynamic")
KINDS = ("Track", "Vehicle", "WheelRail")
H, N_STEPS = 8e-5, 300
#: The same C core behind both APIs: equal within the issue's 1e-12 (seen: bit for bit).
RTOL = 1e-12


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict[tuple[str, str, str], Path]:
    """(scenario, kind, "2" | "3") -> the FMU."""
    out = {}
    for name in SCENARIOS:
        for version in ("2", FmiVersion.FMI3):  # a string and the enum member
            v = getattr(version, "value", version)
            for kind, path in standalone_trio(name, tmp_path_factory.mktemp(f"fmi{v}"), version).items():
                out[name, kind, v] = path
    return out


def _extract(fmu: Path) -> str:
    where = fmu.with_suffix(".d")
    if not where.exists():
        with zipfile.ZipFile(fmu) as z:
            z.extractall(where)
    return str(where)


class Fmu2:
    """A standalone FMI 2.0 FMU through FMU2Slave (scalar names X or X[i])."""

    def __init__(self, fmu: Path, params: dict | None = None) -> None:
        md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=_extract(fmu),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="fmi2")
        self.fmu.instantiate(loggingOn=False)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in (params or {}).items():
            self.fmu.setString([self.vr[name]], [value])
        self.fmu.exitInitializationMode()

    def set(self, name: str, values: list[float]) -> None:
        names = per_contact(name, len(values)) if f"{name}[1]" in self.vr else (name,)
        self.fmu.setReal([self.vr[n] for n in names], list(values))

    def get(self, name: str, n: int) -> list[float]:
        names = per_contact(name, n) if f"{name}[1]" in self.vr else (name,)
        return self.fmu.getReal([self.vr[n] for n in names])

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(t, h)


class Fmu3:
    """A standalone FMI 3.0 FMU through FMU3Slave (arrays by one value reference), messages kept."""

    def __init__(self, fmu: Path, params: dict | None = None, initialise: bool = True) -> None:
        self.md = read_model_description(str(fmu))
        self.var = {v.name: v for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=_extract(fmu),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="fmi3")
        self.fmu.instantiate(loggingOn=True, logMessage=self._log)
        if initialise:
            self.fmu.enterInitializationMode(startTime=0.0)
            for name, value in (params or {}).items():
                self.fmu.setString([self.var[name].valueReference], [value])
            self.fmu.exitInitializationMode()

    def _log(self, env, status, category, message) -> None:  # noqa: ANN001
        self.messages.append((status, message.decode()))

    def size(self, name: str) -> int:
        dims = self.var[name].dimensions
        return self.fmu.getUInt64([self.var["n_contacts"].valueReference])[0] if dims else 1

    def set(self, name: str, values: list[float]) -> None:
        self.fmu.setFloat64([self.var[name].valueReference], list(values))

    def get(self, name: str, n: int | None = None) -> list[float]:
        return self.fmu.getFloat64([self.var[name].valueReference], self.size(name))

    def step(self, t: float, h: float) -> tuple:
        return self.fmu.doStep(t, h)


def _inputs(kind: str, k: int, n: int) -> tuple[str, list[float]]:
    """The input of step k: P on the track, u_rail on the vehicle, F_ext on WheelRail.fmu."""
    phase = 2 * np.pi * 60.0 * k * H
    if kind == "Track":
        return "P", [98.1e3 * (1.0 + 0.2 * np.sin(phase + i)) for i in range(n)]
    if kind == "Vehicle":
        return "u_rail", [5e-5 * np.sin(phase + i) + 1e-5 for i in range(n)]
    return "F_ext", [1e3 * np.sin(phase)]


OUTPUTS = {"Track": ("w0",), "Vehicle": ("P",), "WheelRail": ("P", "w0")}


def _run(driver, kind: str, n: int, steps: int = N_STEPS, k0: int = 0) -> np.ndarray:  # noqa: ANN001
    rows = []
    for k in range(k0, k0 + steps):
        driver.set(*_inputs(kind, k, n))
        driver.step(k * H, H)
        rows.append([x for name in OUTPUTS[kind] for x in driver.get(name, n)])
    return np.array(rows)


@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.parametrize("kind", KINDS)
def test_fmpy_validation_finds_nothing(name: str, kind: str, built) -> None:
    assert validate_fmu(str(built[name, kind, "3"])) == []


@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.parametrize("kind, mode", [("Track", "sample"), ("Track", "step-end"), ("Vehicle", "sample"),
                                        ("Vehicle", "step-end"), ("WheelRail", None)])  # F_ext: held over a step
def test_fmi3_equals_fmi2(name: str, kind: str, mode: str | None, built) -> None:
    params = {} if mode is None else {"input_mode": mode}
    n = builtin(name).n_contacts
    two = _run(Fmu2(built[name, kind, "2"], params), kind, n)
    three = _run(Fmu3(built[name, kind, "3"], params), kind, n)
    assert np.all(np.isfinite(two)) and np.abs(two).max() > 0
    np.testing.assert_allclose(three, two, rtol=RTOL, atol=0)


@pytest.mark.parametrize("name", SCENARIOS)
def test_arrays_structural_parameter_units_and_record(name: str, built) -> None:
    n = builtin(name).n_contacts
    fmu = built[name, "Track", "3"]
    md = read_model_description(str(fmu))
    var = {v.name: v for v in md.modelVariables}
    assert md.fmiVersion == "3.0" and md.guid
    count = var["n_contacts"]
    assert (count.type, count.causality, count.variability, count.start) == ("UInt64", "structuralParameter",
                                                                           "fixed", str(n))
    for array in ("P", "w0", "z", "u_rail", "flat_length", "flat_depth", "flat_x0"):
        assert [d.valueReference for d in var[array].dimensions] == [count.valueReference], array
        assert not any(v.startswith(f"{array}[") for v in var)  # no FMI 2.0 element names
    assert var["P"].type == "Float64" and var["P"].unit == "N" and var["P"].displayUnit == "kN"
    assert var["w0"].unit == "m" and var["w0"].displayUnit == "mm"
    units = {u.name: {d.name: d.factor for d in u.displayUnits} for u in md.unitDefinitions}
    assert units["N"] == {"kN": 1000.0} and units["m"] == {"mm": 0.001}
    w0 = next(o for o in md.outputs if o.variable.name == "w0")
    assert [d.name for d in w0.dependencies] == ["P"]
    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
    assert "binaries/x86_64-linux/Track.so" in names and "sources/buildDescription.xml" in names
    assert "sources/fmi3_types.h" in names and "sources/wr_fmi2.c" not in names
    record = BuildRecord.from_model_description(model_description_root(fmu, "Track.fmu"))
    assert (record.fmi, record.kind, record.contacts) == ("3.0", "standalone", n)


def test_build_description_lists_every_c_file(built) -> None:
    import xml.etree.ElementTree as ET

    with zipfile.ZipFile(built["bogie-fig8c-dynamic", "Vehicle", "3"]) as z:
        root = ET.fromstring(z.read("sources/buildDescription.xml"))
        c_files = sorted(n[len("sources/"):] for n in z.namelist() if n.endswith(".c"))
    assert root.get("fmiVersion") == "3.0"
    config = root.find("BuildConfiguration")
    assert config.get("modelIdentifier") == "Vehicle"
    assert sorted(f.get("name") for f in config.iter("SourceFile")) == c_files


def test_n_contacts_is_fixed_by_the_build(built) -> None:
    d = Fmu3(built["bogie-fig8c-dynamic", "Track", "3"], initialise=False)
    vr = d.var["n_contacts"].valueReference
    d.fmu.enterConfigurationMode()
    d.fmu.setUInt64([vr], [2])  # its own value: accepted
    with pytest.raises(FMICallException):
        d.fmu.setUInt64([vr], [3])
    text = d.messages[-1][1]
    assert "n_contacts" in text and "rebuild" in text and "built with 2" in text


def test_a_parameter_fixed_at_build_time_is_refused_as_in_fmi2(built) -> None:
    d = Fmu3(built["paper-fig8c-dynamic", "Track", "3"], initialise=False)
    d.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        d.set("v", [12.0])
    assert "parameter `v` = 12 is fixed when a standalone FMU is built" in d.messages[-1][1]


def test_statuses_in_fmi3_terms(built) -> None:
    d = Fmu3(built["bogie-fig8c-dynamic", "Track", "3"])
    d.set("P", [1e5, 1e5])
    d.step(0.0, H)
    d.set("P", [float("nan"), 1e5])  # a non-finite input: fmi3Discard, the FMU stays at t
    with pytest.raises(FMICallException, match="discard"):
        d.step(H, H)
    assert "input `P[1]` must be finite" in d.messages[-1][1]
    d.set("P", [1e5, 1e5])
    assert d.step(H, H)[3] == pytest.approx(2 * H, rel=1e-15)  # lastSuccessfulTime
    with pytest.raises(FMICallException, match="error"):  # another time than the FMU's
        d.step(10 * H, H)
    with pytest.raises(FMICallException):  # nValues that do not match the array
        d.fmu.getFloat64([d.var["P"].valueReference], 1)
    assert "nValues is 1, but the value references have 2 elements" in d.messages[-1][1]
    fresh = Fmu3(built["bogie-fig8c-dynamic", "Track", "3"], initialise=False)
    with pytest.raises(FMICallException):  # out of order
        fresh.step(0.0, H)
    with pytest.raises(FMICallException):
        fresh.fmu.enterEventMode()
    assert "not supported" in fresh.messages[-1][1]


@pytest.mark.parametrize("kind", KINDS)
def test_state_get_set_and_serialise_replay_bit_for_bit(kind: str, built) -> None:
    name = "bogie-fig8c-dynamic"
    n = builtin(name).n_contacts
    d = Fmu3(built[name, kind, "3"])
    _run(d, kind, n, steps=50)
    state = d.fmu.getFMUState()
    blob = d.fmu.serializeFMUState(state)
    first = _run(d, kind, n, steps=20, k0=50)
    d.fmu.setFMUState(state)
    assert np.array_equal(_run(d, kind, n, steps=20, k0=50), first)
    restored = d.fmu.deserializeFMUState(blob)
    d.fmu.setFMUState(restored)
    assert np.array_equal(_run(d, kind, n, steps=20, k0=50), first)
    d.fmu.freeFMUState(state)
    d.fmu.freeFMUState(restored)


def test_reset_returns_to_the_start(built) -> None:
    name = "paper-fig8c-dynamic"
    d = Fmu3(built[name, "Vehicle", "3"])
    first = _run(d, "Vehicle", 1, steps=40)
    d.fmu.reset()
    d.fmu.enterInitializationMode(startTime=0.0)
    d.fmu.exitInitializationMode()
    assert np.array_equal(_run(d, "Vehicle", 1, steps=40), first)


def _cli(*args: str):  # noqa: ANN202
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "wheelrail.cli", *args], capture_output=True, text=True, timeout=600)


def test_build_command_writes_fmi3_from_the_flag_or_the_scenario_key(tmp_path: Path) -> None:
    """`--fmi 3`, and without it the scenario's key `fmi`; `--fmi` without --standalone is refused."""
    scenario = tmp_path / "s.toml"
    scenario.write_text('scenario = "paper-fig5"\nfmus = "standalone"\nfmi = 3\n')
    for args, folder in ((("paper-fig5", "--fmi", "3"), "flag"), ((str(scenario),), "key")):
        proc = _cli("build", "--standalone", *args, "--out", str(tmp_path / folder))
        assert proc.returncode == 0, proc.stderr
        for kind in KINDS:
            assert read_model_description(str(tmp_path / folder / f"{kind}.fmu")).fmiVersion == "3.0"
    proc = _cli("build", "--fmi", "3", "--out", str(tmp_path / "python"))
    assert proc.returncode == 2 and "--fmi applies to --standalone" in proc.stderr


@pytest.mark.parametrize("kind", KINDS)
def test_fmpy_simulate_fmu_runs_them_with_arrays(kind: str, built) -> None:
    """fmpy's own master (simulate_fmu) records the arrays as such: one column per array."""
    from fmpy import simulate_fmu

    result = simulate_fmu(str(built["bogie-fig8c-dynamic", kind, "3"]), stop_time=40 * H, output_interval=H)
    assert len(result) == 41
    column = "w0" if kind == "Track" else "P"
    assert result[column].shape == (41, 2) and np.all(np.isfinite(result[column]))

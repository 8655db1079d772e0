"""The standalone (C) WheelRail.fmu (fmu_src.standalone_coupled): the Python WheelRail.fmu's
variables; equal to the direct backend within 1e-9 relative on P and w0 (CI: a selection of the
built-ins, one of each track, contact law, irregularity, start and number of contacts, up to
:data:`QUICK_TEND`; every built-in's whole run is ``slow``); F_ext and host steps that are not
a multiple of the internal step as the Python coupled system (wheelrail.cosim.coupled); run by
the C host of tests/c_host/host.c in a process without Python; a lifecycle with the FMU-state
functions under AddressSanitizer + UBSan; fmpy's validation without messages; no libpython; a
build-time parameter refused naming it."""
from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave, fmi2Error

from fmu_src.standalone_build import compile_sources
from fmu_src.standalone_coupled import build_standalone_wheelrail
from native_support import compile_host
from test_standalone_fmus import _extract, _no_python_env, _refused, irregular
from wheelrail import run_scenario
from wheelrail.model.assemble import coupled_system
from wheelrail.model.coupled_variables import coupled_variables
from wheelrail.model.scenario import Scenario
from wheelrail.io.scenario_files import builtin, builtin_names

#: The direct backend's coupling converges to 1e-10; the C solve is exact (seen: <= 2.3e-10).
RTOL = 1e-9
#: [s] the CI runs' end: past the corrugation's start at 20 m (0.2 s) and the flat's first impacts.
QUICK_TEND = 0.22
#: One of each: quasi-static and dynamic track; Hertz, permanent and linear contact; the
#: corrugation, none and a wheel flat with the static start; one, two wheels and the bogie file
#: (paper-fig7c-dynamic and the bogie: the module's FMUs, built for the whole run).
QUICK = ("paper-fig7c", "paper-fig7c-dynamic", "paper-fig7a", "paper-fig5", "wheel-flat-dynamic", "two-wheel-fig8c",
         "bogie-fig8c-dynamic")
BUILTINS = [name for name in builtin_names() if not builtin(name).vehicle.vehicle_fmu]
SINGLE, MULTI = "paper-fig7c-dynamic", "bogie-fig8c-dynamic"
#: Communication steps of the C host runs.
HOST_STEPS = 400


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _names(s: Scenario, quantity: str) -> list[str]:
    n = s.n_contacts
    return [quantity] if n == 1 else [f"{quantity}[{i}]" for i in range(1, n + 1)]


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict[str, Path]:
    """WheelRail.fmu of the one-wheel dynamic track and of the bogie (a vehicle file, two wheels)."""
    root = tmp_path_factory.mktemp("standalone_wheelrail")
    return {name: build_standalone_wheelrail(builtin(name), root / name / "WheelRail.fmu") for name in (SINGLE, MULTI)}


def _check_equal(s: Scenario, fmu: Path) -> None:
    out = _names(s, "P") + _names(s, "w0")
    r = simulate_fmu(str(fmu), stop_time=s.run.tend, output_interval=s.run.step, output=out)
    direct = run_scenario(s, backend="direct").result
    n = s.n_contacts
    P = np.array([r[name] for name in out[:n]]).reshape(direct.P.shape)
    w0 = np.array([r[name] for name in out[n:]]).reshape(direct.w0.shape)
    assert _rel(P, direct.P) <= RTOL and _rel(w0, direct.w0) <= RTOL


@pytest.mark.parametrize("name", QUICK)
def test_equals_the_direct_backend(name: str, built, tmp_path: Path) -> None:
    s = builtin(name).replace(tend=QUICK_TEND)
    _check_equal(s, built[name] if name in built else build_standalone_wheelrail(s, tmp_path / "WheelRail.fmu"))


@pytest.mark.parametrize("name", ["paper-fig7c", "bogie-fig8c"])
def test_static_start_equals_the_direct_backend(name: str, tmp_path: Path) -> None:
    s = builtin(name).replace(tend=0.05, initial="static")
    _check_equal(s, build_standalone_wheelrail(s, tmp_path / "WheelRail.fmu"))


def test_tabulated_irregularities_equal_the_direct_backend(tmp_path: Path) -> None:
    """A measured profile plus a random realisation and a wheel flat on the dynamic track
    (test_standalone_fmus.irregular), to 0.1 s."""
    s = irregular(tmp_path).replace(tend=0.1)
    _check_equal(s, build_standalone_wheelrail(s, tmp_path / "WheelRail.fmu"))


@pytest.mark.slow
@pytest.mark.parametrize("name", BUILTINS)
def test_whole_run_equals_the_direct_backend(name: str, tmp_path: Path) -> None:
    s = builtin(name)
    _check_equal(s, build_standalone_wheelrail(s, tmp_path / "WheelRail.fmu"))


def test_variables_are_the_python_wheelrail_fmus(built) -> None:
    for name, fmu in built.items():
        md = {v.name: v for v in read_model_description(str(fmu)).modelVariables}
        rows = coupled_variables(builtin(name))
        assert list(md) == [v.name for v in rows]
        for v in rows:
            assert (md[v.name].causality, md[v.name].unit) == (v.causality, v.unit), v.name


def test_F_ext_and_substeps_as_the_python_coupled_system(built, tmp_path: Path) -> None:
    """A varying F_ext on the body and host steps of 2.5 internal steps (3 substeps each)."""
    s = builtin(SINGLE)
    H, steps = 2.5 * s.run.step, 120
    F = 2e4 * np.sin(np.arange(steps) / 7.0)
    md = read_model_description(str(built[SINGLE]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    folder = _extract(built[SINGLE], tmp_path / "fmu")
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier="WheelRail", instanceName="w")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    ref = coupled_system(s)
    ref.start()
    ours, theirs = [], []
    outs = ["P", "w0", "w[3]"]
    for k in range(steps):
        fmu.setReal([vr["F_ext"]], [F[k]])
        ref.set_input(F[k])
        fmu.doStep(k * H, H)
        ref.do_step(k * H, H)
        ours.append(fmu.getReal([vr[n] for n in outs]))
        theirs.append([ref.outputs()[n] for n in outs])
    assert fmu.getInteger([vr["steps"]]) == [3 * steps]
    fmu.terminate()
    fmu.freeInstance()
    ours, theirs = np.array(ours), np.array(theirs)
    for j in range(len(outs)):
        assert _rel(ours[:, j], theirs[:, j]) <= RTOL, outs[j]


def test_build_time_parameter_is_refused_naming_it(built, tmp_path: Path) -> None:
    from fmpy.fmi2 import defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    messages: list[str] = []

    def logger(component, instance, status, category, message):  # noqa: ANN001
        messages.append(message.decode())

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory, cb.freeMemory = defaultCallbacks.allocateMemory, defaultCallbacks.freeMemory
    md = read_model_description(str(built[SINGLE]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    folder = _extract(built[SINGLE], tmp_path / "fmu")
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier="WheelRail", instanceName="w")
    fmu.instantiate(callbacks=cb, loggingOn=True)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    _refused(lambda: fmu.setReal([vr["v"]], [50.0]), fmi2Error)
    assert "`v`" in messages[-1] and "rebuild" in messages[-1]
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["step"]], [-1.0])
    _refused(fmu.exitInitializationMode, fmi2Error)
    assert "`step`" in messages[-1]
    fmu.freeInstance()


def test_valid_and_without_python(built, tmp_path: Path) -> None:
    from fmpy.validation import validate_fmu

    readelf = shutil.which("readelf")
    for fmu in built.values():
        assert validate_fmu(str(fmu)) == []
        md = read_model_description(str(fmu))
        assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
        if readelf:
            with zipfile.ZipFile(fmu) as z:
                (tmp_path / "w.so").write_bytes(z.read("binaries/linux64/WheelRail.so"))
            dynamic = subprocess.run([readelf, "-d", str(tmp_path / "w.so")], capture_output=True, text=True,
                                     check=True).stdout
            assert not any(word in dynamic for word in ("python", "numpy", "scipy"))


def _run_host(exe: Path, name: str, fmu: Path, folder: Path, n_steps: int, states: bool = False,
              env_extra: dict | None = None) -> tuple[subprocess.CompletedProcess, np.ndarray]:
    """tests/c_host/host.c on the extracted ``fmu`` of built-in ``name``, F_ext = 0: its P and w0 rows."""
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = builtin(name)
    inputs, out = folder / "inputs.txt", folder / "out.txt"
    np.savetxt(inputs, np.zeros(n_steps))
    outs = _names(s, "P") + _names(s, "w0")
    args = [str(exe), str(folder / "binaries" / "linux64" / "WheelRail.so"), "WheelRail", md.guid,
            (folder / "resources").as_uri(), repr(s.run.step), str(n_steps), str(vr["F_ext"]), str(inputs), str(out),
            ",".join(str(vr[n]) for n in outs)]
    env = _no_python_env() | ({"HOST_STATES": "1"} if states else {}) | (env_extra or {})
    proc = subprocess.run(args, capture_output=True, text=True, env=env, timeout=300, check=False)
    return proc, (np.loadtxt(out, ndmin=2) if out.is_file() else np.empty((0, 0)))


@pytest.mark.parametrize("name", [SINGLE, MULTI])
def test_c_host_runs_it_without_python_and_equals_the_direct_backend(name: str, built, tmp_path: Path) -> None:
    exe = compile_host(tmp_path)
    folder = _extract(built[name], tmp_path / "fmu")
    proc, rows = _run_host(exe, name, built[name], folder, HOST_STEPS, states=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    s = builtin(name)
    direct = run_scenario(s.replace(tend=HOST_STEPS * s.run.step), backend="direct").result
    n = s.n_contacts
    assert rows.shape[0] == direct.t.size
    assert _rel(rows[:, 2:2 + n].T, direct.P.reshape(n, -1)) <= RTOL
    assert _rel(rows[:, 2 + n:2 + 2 * n].T, direct.w0.reshape(n, -1)) <= RTOL


def test_lifecycle_under_address_and_undefined_sanitizers(built, tmp_path: Path) -> None:
    """The host's whole life cycle with the FMU-state functions (HOST_STATES) on a sanitized build
    of the bogie's WheelRail.fmu (both component models, the n-wheel solve, the vehicle file)."""
    name = MULTI
    flags = ("-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-fno-sanitize-recover=undefined")
    exe = compile_host(tmp_path, sanitize=True)
    folder = _extract(built[name], tmp_path / "fmu")
    binary = folder / "binaries" / "linux64" / "WheelRail.so"
    binary.unlink()
    compile_sources(folder / "sources", binary, flags)
    env = {"ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1", "UBSAN_OPTIONS": "print_stacktrace=1"}
    proc, _ = _run_host(exe, name, built[name], folder, 60, states=True, env_extra=env)
    if "LeakSanitizer does not work under ptrace" in proc.stderr:
        env["ASAN_OPTIONS"] = "detect_leaks=0:halt_on_error=1"
        proc, _ = _run_host(exe, name, built[name], folder, 60, states=True, env_extra=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for word in ("ERROR: AddressSanitizer", "runtime error", "LeakSanitizer"):
        assert word not in proc.stderr

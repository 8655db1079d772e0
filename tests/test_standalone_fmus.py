"""The standalone (C) Track.fmu and Vehicle.fmu (fmu_src.standalone_build): no Python at run
time, valid, rebuildable from their own sources, state save/restore and serialisation bit for
bit, the FMI statuses, a C master of the pair in a process without Python (equal to the direct
backend), and a lifecycle under AddressSanitizer + UBSan."""
from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Discard, fmi2Error

from fmu_src.standalone_build import CHOICES, build_standalone_fmus
from fmu_src.standalone_compile import CFLAGS, compile_sources
from wheelrail import run_scenario
from wheelrail.cosim.component import InputMode
from wheelrail.cosim.interface import per_contact
from wheelrail.model.fmu_parameters import track_parameters, vehicle_parameters
from wheelrail.model.scenario import Scenario
from wheelrail.io.scenario_files import builtin, replaced
from native_support import c_compiler

SCENARIO = "paper-fig7c-dynamic"  # the dynamic track, the corrugation, Hertz contact, 3 masses
PAIR_HOST = Path(__file__).parent / "c_host" / "pair_host.c"
N_STEPS = 200
#: The C master solves the loop to 1e-12 of P, the direct backend's master to its own 1e-10
#: tolerance (seen: 1.7e-10 on P, 1.2e-10 on w0).
HOST_RTOL = 1e-9


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("standalone")
    track, vehicle = build_standalone_fmus(builtin(SCENARIO), out)
    return {"Track": track, "Vehicle": vehicle}


#: A pair of several contacts: the bogie (two wheels, a 5-DOF vehicle file) on the dynamic track.
MULTI = "bogie-fig8c-dynamic"
#: Its steps in the C host (0.1 s of the 0.6 s: the wheels reach the corrugation at 20 m later;
#: the coupled start and the rail's couplings between the wheels are what is checked here).
MULTI_STEPS = 1250


@pytest.fixture(scope="module")
def built_multi(tmp_path_factory) -> dict[str, Path]:
    track, vehicle = build_standalone_fmus(builtin(MULTI), tmp_path_factory.mktemp("standalone_multi"))
    return {"Track": track, "Vehicle": vehicle}


def irregular(folder: Path) -> Scenario:
    """The dynamic track under a measured profile (a file in ``folder``) plus a random
    realisation, and a wheel flat meeting the rail at 0.5 m: every tabulated irregularity."""
    (folder / "profile.csv").write_text("x, z\n0, 0\n0.4, 0\n0.8, -5e-5\n1.2, 0\n")
    return replaced(builtin(SCENARIO), irregularity="profile", profile_file=str(folder / "profile.csv"), psd="fra-5",
                    psd_ramp=0.5, flat_length=[0.1], flat_x0=[0.5])


@pytest.fixture(scope="module")
def built_irregular(tmp_path_factory) -> tuple[dict[str, Path], Scenario]:
    folder = tmp_path_factory.mktemp("standalone_irregular")
    s = irregular(folder)
    track, vehicle = build_standalone_fmus(s, folder)
    return {"Track": track, "Vehicle": vehicle}, s


def _extract(fmu: Path, where: Path) -> Path:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(where)
    return where



class Driver:
    """One standalone FMU through fmpy's FMU2Slave, messages collected."""

    def __init__(self, fmu: Path, folder: Path, name: str, params: dict | None = None) -> None:
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.messages: list[str] = []
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(folder),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(loggingOn=True, callbacks=None)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for key, value in (params or {}).items():
            self.set(key, value)

    def set(self, name: str, value) -> None:  # noqa: ANN001
        setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "String": self.fmu.setString,
                  "Boolean": self.fmu.setBoolean}[self.types[name]]
        setter([self.vr[name]], [value])

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def _track(built, tmp_path, mode=InputMode.SAMPLE, fmu=None) -> Driver:  # noqa: ANN001
    folder = _extract(fmu or built["Track"], tmp_path / f"track-{mode.value}")
    return Driver(fmu or built["Track"], folder, "track", track_parameters(builtin(SCENARIO), mode))


def _drive_track(d: Driver, steps: int, h: float = 8e-5, k0: int = 0) -> np.ndarray:
    rows = []
    for k in range(k0, k0 + steps):
        d.set("P", 98.1e3 * (1.0 + 0.2 * np.sin(2 * np.pi * 60.0 * k * h)))
        d.fmu.doStep(k * h, h)
        rows.append(d.get("w0", "z", "u_rail"))
    return np.array(rows)


def test_no_python_in_the_binaries(built) -> None:
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("no readelf")
    for name, fmu in built.items():
        with zipfile.ZipFile(fmu) as z:
            data = z.read(f"binaries/linux64/{name}.so")
            assert sorted(n for n in z.namelist() if n.startswith("sources/"))  # the sources travel along
        path = Path(fmu).with_suffix(".so")
        path.write_bytes(data)
        dynamic = subprocess.run([readelf, "-d", str(path)], capture_output=True, text=True, check=True).stdout
        needed = [line for line in dynamic.splitlines() if "NEEDED" in line]
        assert needed and all("libm.so" in line or "libc.so" in line for line in needed), needed
        assert not any(word in dynamic for word in ("python", "numpy", "scipy"))


def test_fmpy_validates_both(built, built_multi) -> None:
    from fmpy.validation import validate_fmu

    for fmu in (*built.values(), *built_multi.values()):
        assert validate_fmu(str(fmu)) == []
        root = read_model_description(str(fmu))
        assert root.coSimulation.canGetAndSetFMUstate and root.coSimulation.canSerializeFMUstate


def test_string_choices_are_the_models_own() -> None:
    from track_model.track import Hold
    from vehicle_model.params import ContactLaw, Gravity
    from wheelrail.model.choices import InitialState, TrackModel

    for name, enum in (("input_mode", InputMode), ("hold", Hold), ("initial", InitialState),
                       ("track_model", TrackModel), ("contact", ContactLaw), ("gravity", Gravity)):
        assert CHOICES[name] == tuple(m.value for m in enum), name


def test_plain_cc_over_sources_rebuilds_a_bit_identical_fmu(built, tmp_path: Path) -> None:
    c_compiler()
    folder = _extract(built["Track"], tmp_path / "rebuilt")
    binary = folder / "binaries" / "linux64" / "Track.so"
    original = binary.read_bytes()
    binary.unlink()
    compile_sources(folder / "sources", binary)  # cc CFLAGS sources/*.c -lm
    rebuilt = Driver(built["Track"], folder, "rebuilt", track_parameters(builtin(SCENARIO), InputMode.SAMPLE))
    fresh = _track(built, tmp_path)
    for d in (rebuilt, fresh):
        d.fmu.exitInitializationMode()
    rebuilt, fresh = _drive_track(rebuilt, 100), _drive_track(fresh, 100)
    assert np.array_equal(rebuilt, fresh)
    assert binary.read_bytes() == original  # same compiler, same flags: the same library
    assert "-std=c99" in CFLAGS and "-Werror" in CFLAGS


@pytest.mark.parametrize("mode", [InputMode.SAMPLE, InputMode.STEP_END])
def test_state_round_trip_and_serialisation_continue_bit_for_bit(built, tmp_path: Path, mode: InputMode) -> None:
    d = _track(built, tmp_path, mode)
    d.fmu.exitInitializationMode()
    _drive_track(d, 50)
    state = d.fmu.getFMUstate()
    data = d.fmu.serializeFMUstate(state)
    first = _drive_track(d, 30, k0=50)
    d.fmu.setFMUstate(state)
    again = _drive_track(d, 30, k0=50)
    restored = d.fmu.deSerializeFMUstate(data)
    d.fmu.setFMUstate(restored)
    third = _drive_track(d, 30, k0=50)
    d.fmu.freeFMUstate(state)
    d.fmu.freeFMUstate(restored)
    assert np.array_equal(first, again) and np.array_equal(first, third)
    assert np.all(np.isfinite(first)) and np.ptp(first[:, 0]) > 0
    d.close()


def test_reset_starts_over(built, tmp_path: Path) -> None:
    d = _track(built, tmp_path)
    d.fmu.exitInitializationMode()
    first = _drive_track(d, 20)
    d.fmu.reset()
    d.fmu.setupExperiment(startTime=0.0)
    d.fmu.enterInitializationMode()
    for key, value in track_parameters(builtin(SCENARIO), InputMode.SAMPLE).items():
        d.set(key, value)
    d.fmu.exitInitializationMode()
    assert np.array_equal(_drive_track(d, 20), first)
    d.close()


def _refused(call, status: int) -> None:  # noqa: ANN001
    with pytest.raises(FMICallException) as info:
        call()
    assert info.value.status == status


def test_statuses(built, tmp_path: Path) -> None:
    """The table of docs/fmus.md: an error of an allowed call puts the instance into the error
    state (fmi2Reset starts over); a call out of order is fmi2Error and changes nothing; a
    non-finite input is fmi2Discard, the FMU staying at t."""
    d = _track(built, tmp_path)
    for bad in (lambda: d.set("v", 50.0), lambda: d.set("track_model", "quasi-static"),
                lambda: d.set("psd", "fra-4")):  # each would need a rebuild
        _refused(bad, fmi2Error)
        _refused(lambda: d.set("e", 0.0), fmi2Error)  # the error state: no more setting
        d.fmu.reset()
        d.fmu.setupExperiment(startTime=0.0)
        d.fmu.enterInitializationMode()
    _refused(lambda: d.fmu.doStep(0.0, 1e-4), fmi2Error)  # out of order: still initialising
    d.set("e", 1e-4)  # ... and nothing changed
    d.fmu.exitInitializationMode()
    d.fmu.setString([d.vr["hold"]], ["end"])  # a fixed parameter after initialisation: fmi2Warning, ignored
    assert d.fmu.getString([d.vr["hold"]]) in ([b"linear"], ["linear"])
    d.set("P", float("nan"))
    _refused(lambda: d.fmu.doStep(0.0, 1e-4), fmi2Discard)  # retry with a finite input
    d.set("P", 1e5)
    d.fmu.doStep(0.0, 1e-4)
    for bad in (lambda: d.fmu.doStep(1.0, 1e-4), lambda: d.fmu.doStep(1e-4, float("nan")),
                lambda: d.set("w0", 1.0)):  # skips ahead; not a step size; an output
        state = d.fmu.getFMUstate()
        _refused(bad, fmi2Error)
        _refused(lambda: d.fmu.doStep(1e-4, 1e-4), fmi2Error)  # the error state
        d.fmu.setFMUstate(state)  # a state from before the error makes it usable again
        d.fmu.freeFMUstate(state)
    d.fmu.doStep(1e-4, 1e-4)
    d.close()


def test_bad_parameter_is_an_error_with_a_message(built, tmp_path: Path) -> None:
    messages: list[str] = []
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, defaultCallbacks

    def logger(component, instance, status, category, message):  # noqa: ANN001
        messages.append(message.decode())

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory, cb.freeMemory = defaultCallbacks.allocateMemory, defaultCallbacks.freeMemory
    md = read_model_description(str(built["Track"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    folder = _extract(built["Track"], tmp_path / "bad")
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier="Track", instanceName="bad")
    fmu.instantiate(callbacks=cb, loggingOn=True)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    _refused(lambda: fmu.setReal([vr["v"]], [50.0]), fmi2Error)
    assert "`v`" in messages[-1] and "rebuild" in messages[-1]
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["e"]], [-1.0])
    _refused(fmu.exitInitializationMode, fmi2Error)
    assert "`e`" in messages[-1]
    fmu.freeInstance()


def test_vehicle_parameters_are_tunable(built, tmp_path: Path) -> None:
    """m, k, c: a change between steps refactors the Newmark matrix (the wheel mass doubled
    changes the next step); an invalid value is refused and the old one kept."""
    s = builtin(SCENARIO)
    folder = _extract(built["Vehicle"], tmp_path / "vehicle")
    runs = []
    for change in (None, 2250.0):
        d = Driver(built["Vehicle"], folder, "vehicle", vehicle_parameters(s, InputMode.SAMPLE))
        d.fmu.exitInitializationMode()
        for k in range(20):
            if k == 10 and change is not None:
                d.set("m[1]", change)
            d.set("u_rail", 1e-5 * k)
            d.fmu.doStep(k * 8e-5, 8e-5)
        runs.append(d.get("P", "w[1]"))
        _refused(lambda: d.set("m[1]", -1.0), fmi2Error)
        assert d.get("m[1]") == [change or s.vehicle.m[0]]  # the old value kept (and the error state)
        d.fmu.freeInstance()
    assert runs[0] != runs[1] and all(np.isfinite(runs[1]))


# -- the pair in C -----------------------------------------------------------------------
def _pair_args(built, folder: Path, n_steps: int, out: Path, scenario: str | Scenario = SCENARIO) -> list[str]:  # noqa: ANN001
    s = builtin(scenario) if isinstance(scenario, str) else scenario
    n = s.n_contacts
    args = []
    mds = {}
    for name in ("Track", "Vehicle"):
        mds[name] = read_model_description(str(built[name]))
        args += [str(folder / name / "binaries" / "linux64" / f"{name}.so"), mds[name].guid]
    args += [repr(s.run.step), str(n_steps), str(out)]
    tv = {v.name: v for v in mds["Track"].modelVariables}
    vv = {v.name: v for v in mds["Vehicle"].modelVariables}
    args += [",".join(str(tv[name].valueReference) for q in ("P", "w0", "u_rail") for name in per_contact(q, n)),
             ",".join(str(vv[name].valueReference) for q in ("u_rail", "P") for name in per_contact(q, n))]
    for prefix, table, values in (("t", tv, track_parameters(s, InputMode.SAMPLE)),
                                  ("v", vv, vehicle_parameters(s, InputMode.SAMPLE))):
        for key, value in values.items():
            kind = {"String": "s", "Integer": "i"}.get(table[key].type, "r")
            text = value if kind == "s" else str(int(value)) if kind == "i" else repr(float(value))
            args.append(f"{prefix}:{kind}:{table[key].valueReference}={text}")
    return args


def _pair_host(tmp_path: Path, flags: tuple[str, ...] = ()) -> Path:
    exe = tmp_path / "pair_host"
    subprocess.run([c_compiler(), "-std=c11", "-Wall", "-Wextra", "-Werror", "-O1", *flags, "-o", str(exe),
                    str(PAIR_HOST), "-ldl", "-lm"], check=True, capture_output=True, text=True)
    return exe


def _no_python_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith("PYTHON") and k != "LD_PRELOAD"}


def test_c_host_runs_the_pair_without_python_and_equals_the_direct_backend(built, tmp_path: Path) -> None:
    exe = _pair_host(tmp_path)
    folder = tmp_path / "fmus"
    for name, fmu in built.items():
        _extract(fmu, folder / name)
    out = tmp_path / "pair.txt"
    s = builtin(SCENARIO)
    n = int(round(s.run.tend / s.run.step))
    proc = subprocess.run([str(exe), *_pair_args(built, folder, n, out)], capture_output=True, text=True,
                          env=_no_python_env(), timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "state round trip ok" in proc.stdout and "done failures=0" in proc.stdout
    ldd = subprocess.run(["ldd", str(exe)], capture_output=True, text=True).stdout
    assert "python" not in ldd
    rows = np.loadtxt(out)
    direct = run_scenario(s, backend="direct").result
    assert rows.shape[0] == direct.t.size
    for column, ref in ((2, direct.P), (3, direct.w0)):
        rel = np.max(np.abs(rows[:, column] - ref)) / np.max(np.abs(ref))
        assert rel <= HOST_RTOL, rel


def test_c_host_runs_a_several_contact_pair_and_equals_the_direct_backend(built_multi, tmp_path: Path) -> None:
    exe = _pair_host(tmp_path)
    folder = tmp_path / "fmus"
    for name, fmu in built_multi.items():
        _extract(fmu, folder / name)
    out = tmp_path / "pair.txt"
    s = builtin(MULTI)
    proc = subprocess.run([str(exe), *_pair_args(built_multi, folder, MULTI_STEPS, out, MULTI)], capture_output=True,
                          text=True, env=_no_python_env(), timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "state round trip ok" in proc.stdout and "done failures=0" in proc.stdout
    rows = np.loadtxt(out)
    direct = run_scenario(s.replace(tend=MULTI_STEPS * s.run.step), backend="direct").result
    assert rows.shape == (direct.t.size, 2 + 3 * s.n_contacts)
    P, w0 = rows[:, 2::3].T, rows[:, 3::3].T  # the result holds one row per contact
    for ours, ref in ((P, direct.P), (w0, direct.w0)):
        rel = np.max(np.abs(ours - ref)) / np.max(np.abs(ref))
        assert rel <= HOST_RTOL, rel


@pytest.mark.parametrize("pair", ["built", "built_multi", "built_irregular"])
def test_lifecycle_under_address_and_undefined_sanitizers(pair: str, request, tmp_path: Path) -> None:
    """One contact (the chain on the dynamic track), several (the bogie: the n-wheel contact
    solve, the rail's couplings, the vehicle file's matrices), and the tabulated irregularities
    with a wheel flat."""
    built = request.getfixturevalue(pair)
    scenario = {"built": SCENARIO, "built_multi": MULTI}.get(pair)
    if scenario is None:
        built, scenario = built
    flags = ("-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-fno-sanitize-recover=undefined")
    try:
        exe = _pair_host(tmp_path, flags)
    except subprocess.CalledProcessError as exc:
        pytest.skip(f"no sanitizer runtime: {exc.stderr[:200]}")
    folder = tmp_path / "fmus"
    for name, fmu in built.items():
        _extract(fmu, folder / name)
        binary = folder / name / "binaries" / "linux64" / f"{name}.so"
        binary.unlink()
        compile_sources(folder / name / "sources", binary, flags)
    env = _no_python_env() | {"ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1", "UBSAN_OPTIONS": "print_stacktrace=1"}
    proc = subprocess.run([str(exe), *_pair_args(built, folder, N_STEPS, tmp_path / "asan.txt", scenario)],
                          capture_output=True, text=True, env=env, timeout=300)
    report = proc.stderr
    if "LeakSanitizer does not work under ptrace" in report:
        env["ASAN_OPTIONS"] = "detect_leaks=0:halt_on_error=1"
        proc = subprocess.run([str(exe), *_pair_args(built, folder, N_STEPS, tmp_path / "asan.txt", scenario)],
                              capture_output=True, text=True, env=env, timeout=300)
        report = proc.stderr
    assert proc.returncode == 0, proc.stdout + report
    assert "ERROR: AddressSanitizer" not in report and "runtime error" not in report
    assert "LeakSanitizer" not in report
    assert "done failures=0" in proc.stdout


def test_fmpy_build_rebuilds_from_the_fmus_own_sources(built, tmp_path: Path) -> None:
    """fmpy.build.build_platform_binary (CMake over sources/); fmpy's CMakeLists links no
    libm, so the standard libraries are given (docs/fmus.md)."""
    if shutil.which("cmake") is None:
        pytest.skip("no cmake")
    from fmpy.build import build_platform_binary

    folder = _extract(built["Track"], tmp_path / "cmake")
    (folder / "binaries" / "linux64" / "Track.so").unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(str(folder), build_dir=str(tmp_path / "build"),
                          cmake_options={"CMAKE_C_STANDARD_LIBRARIES": "-lm"})
    rebuilt = Driver(built["Track"], folder, "cmake", track_parameters(builtin(SCENARIO), InputMode.SAMPLE))
    fresh = _track(built, tmp_path)
    for d in (rebuilt, fresh):
        d.fmu.exitInitializationMode()
    a, b = _drive_track(rebuilt, 100), _drive_track(fresh, 100)
    assert np.allclose(a, b, rtol=1e-12, atol=0.0)


def test_instances_share_no_state(built, tmp_path: Path) -> None:
    """Two instances stepped in turn give what each gives alone (no global state)."""
    alone = _track(built, tmp_path)
    alone.fmu.exitInitializationMode()
    expected = _drive_track(alone, 40)
    one, two = _track(built, tmp_path / "a"), _track(built, tmp_path / "b")
    for d in (one, two):
        d.fmu.exitInitializationMode()
    rows = [[], []]
    for k in range(40):
        for i, d in enumerate((one, two)):
            rows[i].append(_drive_track(d, 1, k0=k)[0])
    assert np.array_equal(np.array(rows[0]), expected) and np.array_equal(np.array(rows[1]), expected)

"""The discretely supported track (issue 22) in the standalone C FMUs (fmu_src.standalone_discrete,
fmu_src/standalone/wr_discrete.c): the standalone pair equals the direct backend within 1e-9
relative on P and w0 on the sleepers-* built-ins, both coupling modes, one and two wheels,
Timoshenko and Euler-Bernoulli rails, a wheel flat's impact and a start at mid-span (bay_x0 set
at run time on the pair built for sleepers-wheel-v50); so does the standalone WheelRail.fmu; a
missing, truncated or corrupt resources/ring.bin is fmi2Error at instantiation with a logged
message; a ring parameter is fixed at build time; fmpy's validation finds nothing; a life cycle
with the FMU-state functions is clean under AddressSanitizer + UBSan.  CI runs are short (the
ring of the Timoshenko rail has 9098 modes: about 1 ms a step through the master); the whole
runs are ``slow``."""
from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Error
from fmpy.validation import validate_fmu

from fmu_src.standalone_build import build_standalone_fmus, compile_sources
from fmu_src.standalone_coupled import build_standalone_wheelrail
from fmu_src.standalone_discrete import RING_FILE
from native_support import compile_host
from test_standalone_fmus import _extract, _no_python_env, _refused
from wheelrail import builtin, run_scenario

#: The coupling converges to 1e-10; C sums in another order than numpy (seen: <= 2.4e-11).
RTOL = 1e-9
#: [s] CI runs: the start's transient over the first sleeper (a bay is 12 ms at 50 m/s), and the
#: wheel flat's first impact (it meets the rail at x = 3 m, t = 0.06 s).
QUICK_TEND, ITERATE_TEND, FLAT_TEND = 0.02, 0.01, 0.0625
TIMOSHENKO, EB, TWO = "sleepers-wheel-v50", "sleepers-wheel-v50-eb", "sleepers-two-wheel-v50"
#: The built-ins each pair is built for, and those that run on it (their differences are run-time
#: parameters: the flat's, bay_x0).
PAIRS = {TIMOSHENKO: (TIMOSHENKO, "sleepers-wheel-flat", "sleepers-wheel-v50-midspan"), EB: (EB,), TWO: (TWO,)}
SLEEPERS = [name for names in PAIRS.values() for name in names]


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.fixture(scope="module")
def pairs(tmp_path_factory) -> dict[str, Path]:
    """The standalone pair's folder of each built-in of :data:`SLEEPERS`."""
    root, out = tmp_path_factory.mktemp("discrete_pairs"), {}
    for built, names in PAIRS.items():
        folder = build_standalone_fmus(builtin(built), root / built)[0].parent
        out.update({name: folder for name in names})
    return out


def _check(name: str, coupling: str, tend: float, fmu_dir: Path) -> None:
    s = builtin(name).replace(coupling=coupling, tend=tend)
    ours = run_scenario(s, backend="fmu", fmus="standalone", fmu_dir=fmu_dir).result
    direct = run_scenario(s, backend="direct").result
    assert ours.status == "ok" and ours.t.size == direct.t.size
    assert _rel(ours.P, direct.P) <= RTOL
    assert _rel(ours.w0, direct.w0) <= RTOL


@pytest.mark.parametrize("name", SLEEPERS)
def test_pair_equals_the_direct_backend_loop_solve(name: str, pairs) -> None:
    _check(name, "loop-solve", FLAT_TEND if name == "sleepers-wheel-flat" else QUICK_TEND, pairs[name])


@pytest.mark.parametrize("name", [TIMOSHENKO, EB, TWO])
def test_pair_equals_the_direct_backend_iterate(name: str, pairs) -> None:
    """The step iteration rolls both FMUs back with their states (the ring's modes inside)."""
    _check(name, "iterate", ITERATE_TEND, pairs[name])


@pytest.mark.slow
@pytest.mark.parametrize("coupling", ["loop-solve", "iterate"])
@pytest.mark.parametrize("name", SLEEPERS)
def test_whole_run_equals_the_direct_backend(name: str, coupling: str, pairs) -> None:
    _check(name, coupling, builtin(name).run.tend, pairs[name])


@pytest.mark.parametrize("name", [TIMOSHENKO, TWO])
def test_wheelrail_fmu_equals_the_direct_backend(name: str, tmp_path: Path) -> None:
    s = builtin(name).replace(tend=QUICK_TEND)
    fmu = build_standalone_wheelrail(s, tmp_path / "WheelRail.fmu")
    assert validate_fmu(str(fmu)) == []
    with zipfile.ZipFile(fmu) as z:
        assert f"resources/{RING_FILE}" in z.namelist()
    n = s.n_contacts
    names = ["P", "w0"] if n == 1 else [f"{q}[{i}]" for q in ("P", "w0") for i in range(1, n + 1)]
    r = simulate_fmu(str(fmu), stop_time=s.run.tend, output_interval=s.run.step, output=names)
    direct = run_scenario(s, backend="direct").result
    P = np.array([r[k] for k in names[:n]]).reshape(direct.P.shape)
    w0 = np.array([r[k] for k in names[n:]]).reshape(direct.w0.shape)
    assert _rel(P, direct.P) <= RTOL and _rel(w0, direct.w0) <= RTOL


def _slave(folder: Path, guid: str, messages: list[str]) -> FMU2Slave:
    def logger(component, instance, status, category, message):  # noqa: ANN001
        messages.append(message.decode())

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory, cb.freeMemory = defaultCallbacks.allocateMemory, defaultCallbacks.freeMemory
    fmu = FMU2Slave(guid=guid, unzipDirectory=str(folder), modelIdentifier="Track", instanceName="t")
    fmu._cb = cb  # kept alive with the instance
    fmu.instantiate(callbacks=cb, loggingOn=True)
    return fmu


@pytest.mark.parametrize("damage, words", [
    ("missing", "cannot open"), ("truncated", "bytes, this FMU's ring"), ("corrupt", "checksum"),
    ("foreign", "not a ring file")])
def test_a_bad_ring_file_is_an_error_with_a_message(damage: str, words: str, pairs, tmp_path: Path) -> None:
    track = pairs[EB] / "Track.fmu"
    guid = read_model_description(str(track)).guid
    folder = _extract(track, tmp_path / "fmu")
    ring = folder / "resources" / RING_FILE
    data = bytearray(ring.read_bytes())
    if damage == "missing":
        ring.unlink()
    elif damage == "truncated":
        ring.write_bytes(bytes(data[:-8]))
    elif damage == "corrupt":
        data[len(data) // 2] ^= 0x10  # one bit of one mode's input
        ring.write_bytes(bytes(data))
    else:
        ring.write_bytes(b"NOTARING" + bytes(data[8:]))
    messages: list[str] = []
    with pytest.raises(Exception, match="instantiate"):
        _slave(folder, guid, messages)
    assert any(words in m and "fmi2Instantiate" in m for m in messages), messages


def _initialising(track: Path, folder: Path, messages: list[str]) -> tuple[FMU2Slave, dict[str, int]]:
    """``track`` extracted into ``folder``, instantiated and in initialisation mode; its value references."""
    md = read_model_description(str(track))
    fmu = _slave(_extract(track, folder), md.guid, messages)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def test_ring_parameters_are_fixed_bay_x0_is_not(pairs, tmp_path: Path) -> None:
    messages: list[str] = []
    fmu, vr = _initialising(pairs[EB] / "Track.fmu", tmp_path / "fmu", messages)
    fmu.setReal([vr["bay_x0"]], [0.17])  # where wheel 1 starts: the ring does not change
    _refused(lambda: fmu.setReal([vr["pad_k"]], [1.5e8]), fmi2Error)
    assert "`pad_k`" in messages[-1] and "rebuild" in messages[-1]
    fmu.freeInstance()


def test_valid_and_a_stored_ring(pairs) -> None:
    for name in (EB, TWO):
        track = pairs[name] / "Track.fmu"
        assert validate_fmu(str(track)) == []
        with zipfile.ZipFile(track) as z:
            info = z.getinfo(f"resources/{RING_FILE}")
            assert info.compress_type == zipfile.ZIP_STORED and info.file_size > 0
        with zipfile.ZipFile(pairs[name] / "Vehicle.fmu") as z:
            assert not any(n.startswith("resources/") for n in z.namelist())


@pytest.mark.parametrize("model", ["Track", "WheelRail"])
def test_lifecycle_under_address_and_undefined_sanitizers(model: str, pairs, tmp_path: Path) -> None:
    """tests/c_host/host.c's life cycle with the FMU-state functions (HOST_STATES) on a sanitized
    build of the Euler-Bernoulli ring's Track.fmu (P = 100 kN) and WheelRail.fmu (F_ext = 0): the
    ring read, stepped (WheelRail.fmu: its step response), saved, restored, freed."""
    flags = ("-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-fno-sanitize-recover=undefined")
    exe = compile_host(tmp_path, sanitize=True)
    fmu = pairs[EB] / "Track.fmu" if model == "Track" else build_standalone_wheelrail(
        builtin(EB).replace(tend=QUICK_TEND), tmp_path / "WheelRail.fmu")
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    folder = _extract(fmu, tmp_path / "fmu")
    binary = folder / "binaries" / "linux64" / f"{model}.so"
    binary.unlink()
    compile_sources(folder / "sources", binary, flags)
    n_steps, inputs, out = 40, tmp_path / "in.txt", tmp_path / "out.txt"
    np.savetxt(inputs, np.full(n_steps, 1e5 if model == "Track" else 0.0))
    args = [str(exe), str(binary), model, md.guid, (folder / "resources").as_uri(), "2e-05", str(n_steps),
            str(vr["P" if model == "Track" else "F_ext"]), str(inputs), str(out), f"{vr['w0']},{vr['u_rail']}"]
    env = _no_python_env() | {"HOST_STATES": "1", "ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1",
                              "UBSAN_OPTIONS": "print_stacktrace=1"}
    proc = subprocess.run(args, capture_output=True, text=True, env=env, timeout=300, check=False)
    if "LeakSanitizer does not work under ptrace" in proc.stderr:
        env["ASAN_OPTIONS"] = "detect_leaks=0:halt_on_error=1"
        proc = subprocess.run(args, capture_output=True, text=True, env=env, timeout=300, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for word in ("ERROR: AddressSanitizer", "runtime error", "LeakSanitizer"):
        assert word not in proc.stderr
    rows = np.loadtxt(out, ndmin=2)
    assert rows.shape[0] == n_steps + 1 and np.all(np.isfinite(rows)) and np.all(rows[1:, 2] > 0.0)


def test_a_resource_location_with_escapes(pairs, tmp_path: Path) -> None:
    """fmpy's file: URI of a folder named with a space and a percent sign (percent-encoded)."""
    messages: list[str] = []
    fmu, vr = _initialising(pairs[EB] / "Track.fmu", tmp_path / "a folder %41", messages)
    fmu.setReal([vr["P"]], [1e5])
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 2e-5)
    assert fmu.getReal([vr["w0"]])[0] > 0.0
    fmu.terminate()
    fmu.freeInstance()


# -- FMI 3.0: the same C core, the ring found through fmi3InstantiateCoSimulation's resourcePath ----
#: The FMI 3.0 layer passes the same numbers to the same core: the runs are the FMI 2.0 pair's
#: (measured bit-identical); 1e-12 leaves room for nothing but a different summation order.
RTOL_FMI3 = 1e-12


@pytest.fixture(scope="module")
def pairs3(tmp_path_factory) -> dict[str, Path]:
    """The FMI 3.0 standalone pair's folder of the Euler-Bernoulli ring, one and two wheels."""
    root = tmp_path_factory.mktemp("discrete_pairs3")
    return {name: build_standalone_fmus(builtin(name), root / name, fmi_version="3")[0].parent for name in (EB, TWO)}


@pytest.mark.parametrize("coupling", ["loop-solve", "iterate"])
@pytest.mark.parametrize("name", [EB, TWO])
def test_fmi3_pair_equals_the_fmi2_pair(name: str, coupling: str, pairs, pairs3) -> None:
    s = builtin(name).replace(coupling=coupling, tend=ITERATE_TEND, fmus="standalone")
    two = run_scenario(s, backend="fmu", fmu_dir=pairs[name]).result
    three = run_scenario(s.replace(fmi="3"), backend="fmu", fmu_dir=pairs3[name]).result
    assert three.status == "ok" and three.t.size == two.t.size
    for field in ("P", "w0", "u_rail", "w"):
        assert _rel(getattr(three, field), getattr(two, field)) <= RTOL_FMI3, field


def test_fmi3_track_is_valid_and_carries_its_ring(pairs3) -> None:
    track = pairs3[TWO] / "Track.fmu"
    assert validate_fmu(str(track)) == []
    md = read_model_description(str(track))
    assert md.fmiVersion == "3.0"
    with zipfile.ZipFile(track) as z:
        assert z.getinfo(f"resources/{RING_FILE}").compress_type == zipfile.ZIP_STORED


def test_fmi3_track_without_its_ring_is_refused_with_the_message(pairs3, tmp_path: Path) -> None:
    """fmi3InstantiateCoSimulation returns NULL after logging why; the master says it, naming the FMU."""
    from wheelrail.errors import FMUError

    folder = tmp_path / "pair"
    folder.mkdir()
    for item in pairs3[EB].iterdir():
        if item.name != "Track.fmu":
            (folder / item.name).write_bytes(item.read_bytes())
    with zipfile.ZipFile(pairs3[EB] / "Track.fmu") as src, zipfile.ZipFile(folder / "Track.fmu", "w") as dst:
        for info in src.infolist():
            if info.filename != f"resources/{RING_FILE}":
                dst.writestr(info, src.read(info))
    s = builtin(EB).replace(tend=ITERATE_TEND, fmus="standalone", fmi="3")
    with pytest.raises(FMUError, match="cannot open") as err:
        run_scenario(s, backend="fmu", fmu_dir=folder)
    assert "fmi3InstantiateCoSimulation" in str(err.value) and "\n" not in str(err.value)


def test_fmi3_track_lifecycle_under_address_and_undefined_sanitizers(pairs3, tmp_path: Path) -> None:
    """tests/c_host/host3.c's life cycle with the FMU-state functions (HOST_STATES) on a
    sanitized build of the FMI 3.0 Track.fmu of two wheels on the Euler-Bernoulli ring, its
    ring read from the resourcePath the host passes: zero reports, no leak."""
    from test_standalone_fmi3_host import SANITIZE, _host, run_host

    exe = _host(tmp_path, SANITIZE)
    track = pairs3[TWO] / "Track.fmu"
    folder = _extract(track, tmp_path / "fmu")
    binary = folder / "binaries" / "x86_64-linux" / "Track.so"
    binary.unlink()
    compile_sources(folder / "sources", binary, SANITIZE)
    env = _no_python_env() | {"HOST_RESOURCES": str(folder / "resources") + "/",
                              "ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1", "UBSAN_OPTIONS": "print_stacktrace=1"}
    proc, rows = run_host(exe, track, folder, "Track", 2, env)
    if "LeakSanitizer does not work under ptrace" in proc.stderr:
        env["ASAN_OPTIONS"] = "detect_leaks=0:halt_on_error=1"
        proc, rows = run_host(exe, track, folder, "Track", 2, env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for word in ("ERROR: AddressSanitizer", "runtime error", "LeakSanitizer"):
        assert word not in proc.stderr
    assert "freed failures=0" in proc.stdout
    assert rows is not None and np.all(np.isfinite(rows)) and np.all(rows[1:, 2:] > 0.0)

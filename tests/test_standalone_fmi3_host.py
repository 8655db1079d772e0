"""The FMI 3.0 standalone FMUs outside Python: the C host tests/c_host/host3.c (compiled here,
linked to libdl only) runs each of Track.fmu, Vehicle.fmu and WheelRail.fmu, one wheel and the
bogie, in a process that never loads Python, with the FMU-state, serialisation, fmi3Reset and
n_contacts checks of its HOST_STATES=1 life cycle, and gives fmpy's FMU3Slave results bit for
bit; the binary rebuilds from the FMU's own sources/ with a plain cc (the same library, the same
results); the same life cycle under AddressSanitizer + UBSan reports nothing."""
from __future__ import annotations

import os
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmpy import read_model_description

from fmu_src.standalone_build import compile_sources
from standalone_support import standalone_trio
from test_standalone_fmi3 import H, KINDS, OUTPUTS, SCENARIOS, Fmu3, _inputs
from wheelrail.io.scenario_files import builtin
from native_support import c_compiler

HOST3 = Path(__file__).parent / "c_host" / "host3.c"
N_STEPS = 200
SANITIZE = ("-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-fno-sanitize-recover=undefined")



@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict[tuple[str, str], Path]:
    out = {}
    for name in SCENARIOS:
        for kind, path in standalone_trio(name, tmp_path_factory.mktemp("fmi3_host"), "3").items():
            out[name, kind] = path
    return out


def _host(folder: Path, flags: tuple[str, ...] = ()) -> Path:
    exe = folder / ("host3_sanitized" if flags else "host3")
    proc = subprocess.run([c_compiler(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-O1", *flags, "-o", str(exe),
                           str(HOST3), "-ldl"], capture_output=True, text=True, check=False)
    if proc.returncode != 0 and flags:
        pytest.skip(f"no sanitizer runtime: {proc.stderr[:200]}")
    assert proc.returncode == 0, proc.stderr
    return exe


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    return _host(tmp_path_factory.mktemp("host3"))


def _extract(fmu: Path, where: Path) -> Path:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(where)
    return where


def _no_python_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "LD_PRELOAD", "VIRTUAL_ENV"))}


def run_host(exe: Path, fmu: Path, folder: Path, kind: str, n: int, env: dict | None = None):  # noqa: ANN201
    """host3 on the extracted FMU in ``folder``: (process, the rows k, t, outputs...)."""
    md = read_model_description(str(fmu))
    var = {v.name: v for v in md.modelVariables}
    name, _ = _inputs(kind, 0, n)
    inputs = folder / "inputs.txt"
    np.savetxt(inputs, [_inputs(kind, k, n)[1] for k in range(N_STEPS)], fmt="%.17g")
    out = folder / "outputs.txt"
    outputs = ",".join(f"{var[o].valueReference}:{n if var[o].dimensions else 1}" for o in OUTPUTS[kind])
    size = n if var[name].dimensions else 1
    args = [str(exe), str(folder / "binaries" / "x86_64-linux" / f"{kind}.so"), md.guid, repr(H), str(N_STEPS),
            str(var[name].valueReference), str(size), str(inputs), str(out), outputs]
    proc = subprocess.run(args, capture_output=True, text=True, env=(env or _no_python_env()) | {"HOST_STATES": "1"},
                          cwd=folder, timeout=300, check=False)
    return proc, (np.loadtxt(out, ndmin=2) if out.is_file() else None)


def _fmpy_rows(fmu: Path, kind: str, n: int) -> np.ndarray:
    d = Fmu3(fmu)
    rows = [[0, 0.0, *[x for o in OUTPUTS[kind] for x in d.get(o)]]]
    for k in range(N_STEPS):
        d.set(*_inputs(kind, k, n))
        d.step(k * H, H)
        rows.append([k + 1, (k + 1) * H, *[x for o in OUTPUTS[kind] for x in d.get(o)]])
    return np.array(rows)


@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.parametrize("kind", KINDS)
def test_c_host_without_python_equals_fmpy(name: str, kind: str, built, host: Path, tmp_path: Path) -> None:
    n = builtin(name).n_contacts
    folder = _extract(built[name, kind], tmp_path / "fmu")
    proc, rows = run_host(host, built[name, kind], folder, kind, n)
    assert proc.returncode == 0 and "freed failures=0" in proc.stdout, proc.stdout + proc.stderr
    assert "python" not in subprocess.run(["ldd", str(host)], capture_output=True, text=True).stdout
    expected = _fmpy_rows(built[name, kind], kind, n)
    assert rows.shape == expected.shape
    assert np.array_equal(rows, expected)  # the same binary and calls: bit for bit


@pytest.mark.parametrize("kind", KINDS)
def test_plain_cc_over_sources_rebuilds_the_same_fmu(kind: str, built, host: Path, tmp_path: Path) -> None:
    name = "bogie-fig8c-dynamic"
    n = builtin(name).n_contacts
    shipped = _extract(built[name, kind], tmp_path / "shipped")
    rebuilt = _extract(built[name, kind], tmp_path / "rebuilt")
    binary = rebuilt / "binaries" / "x86_64-linux" / f"{kind}.so"
    original = binary.read_bytes()
    binary.unlink()
    compile_sources(rebuilt / "sources", binary)  # cc -std=c99 ... sources/*.c -lm
    assert binary.read_bytes() == original  # same compiler, same flags: the same library
    (_, first), (_, second) = (run_host(host, built[name, kind], f, kind, n) for f in (shipped, rebuilt))
    assert np.array_equal(first, second)


@pytest.mark.parametrize("kind", KINDS)
def test_lifecycle_under_address_and_undefined_sanitizers(kind: str, built, tmp_path: Path) -> None:
    """The bogie (two contacts): arrays, the n-wheel contact solve, the state functions, reset."""
    name = "bogie-fig8c-dynamic"
    exe = _host(tmp_path, SANITIZE)
    folder = _extract(built[name, kind], tmp_path / "fmu")
    binary = folder / "binaries" / "x86_64-linux" / f"{kind}.so"
    binary.unlink()
    compile_sources(folder / "sources", binary, SANITIZE)
    env = _no_python_env() | {"ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1", "UBSAN_OPTIONS": "print_stacktrace=1"}
    proc, _ = run_host(exe, built[name, kind], folder, kind, builtin(name).n_contacts, env)
    if "LeakSanitizer does not work under ptrace" in proc.stderr:
        env["ASAN_OPTIONS"] = "detect_leaks=0:halt_on_error=1"
        proc, _ = run_host(exe, built[name, kind], folder, kind, builtin(name).n_contacts, env)
    report = proc.stderr
    assert proc.returncode == 0, proc.stdout + report
    assert "ERROR: AddressSanitizer" not in report and "runtime error" not in report
    assert "LeakSanitizer" not in report
    assert "freed failures=0" in proc.stdout

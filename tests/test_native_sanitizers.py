"""The native layer under AddressSanitizer and UndefinedBehaviorSanitizer: zero reports.

The FMU binary is compiled with ``WHEELRAIL_NATIVE_SANITIZE=1`` (fmu_src/native/compile.py:
``-fsanitize=address,undefined -fno-sanitize-recover=undefined``) and put into an extracted
Track.fmu / Vehicle.fmu; the C host of tests/c_host is compiled with the same flags (so the
sanitizer runtime is the host's, loaded first) and runs two instances in two threads, each a
full life cycle with the FMU-state functions (HOST_STATES=1: get, serialise, set, deserialise,
a freed state passed back, NULL debug categories) and 100 steps.

Leak checking stays on, with one suppression, scoped to libpython: ``leak:libpython3.X.so``,
which drops a leak only when its allocation stack runs through libpython.  Why: the binary
never finalises Python (by design, docs/fmus.md: finalising at exit was pythonfmu's exit-time
bug), so everything the interpreter and the modules it imported (numpy, scipy) allocated is
still held at exit.  The binary's own allocations are made from the FMI calls, never from
inside Python (no C function is handed to Python), so their stacks do not run through
libpython and a leak of them is reported.  ``fast_unwind_on_malloc=0`` gives full allocation
stacks (libpython has no frame pointers), so that the suppression sees libpython's frames.
"""
from __future__ import annotations

import shutil
import subprocess
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from native_support import compile_host, host_environment

from fmu_src.native import compile as native

N_STEPS = 100
#: Reports the sanitizers write, one of which fails the test.
REPORT_MARKS = ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:", "SUMMARY: ")


@pytest.fixture(scope="module")
def sanitized_library(tmp_path_factory) -> Path:
    """The FMU binary built with the sanitizers (cached apart from the plain one)."""
    mp = pytest.MonkeyPatch()
    mp.setenv(native.SANITIZE_ENV, "1")
    try:
        return native.compiled_library()
    except native.NativeUnavailable as exc:
        if "compilation failed" in str(exc) and "asan" not in str(exc) and "ubsan" not in str(exc):
            pytest.fail(f"the sanitized native library does not compile clean: {exc}")
        pytest.skip(f"the sanitized native library cannot be built here (no sanitizer runtime?): {exc}")
    finally:
        mp.undo()


@pytest.fixture(scope="module")
def sanitized_host(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("sanitized_host")
    host = compile_host(folder, sanitize=True)
    # the runtime must work on this machine at all (some kernels' address-space layout
    # breaks older sanitizer runtimes): the host without arguments prints its usage, exit 2
    proc = subprocess.run([str(host)], capture_output=True, text=True, timeout=60, check=False)
    if proc.returncode != 2 or "usage:" not in proc.stderr:
        pytest.skip(f"the sanitizer runtime does not run here (exit {proc.returncode}): {proc.stderr[-300:]}")
    return host


def _suppressions(folder: Path) -> Path:
    soname = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    if not soname or not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        pytest.skip("this Python has no shared libpython")
    name = soname.split(".so")[0] + ".so"  # libpython3.11.so: matches libpython3.11.so.1.0
    path = folder / "lsan.supp"
    path.write_text(f"leak:{name}\n")
    return path


@pytest.mark.parametrize("kind", ["Vehicle", "Track"])
def test_lifecycle_under_asan_and_ubsan_has_no_reports(kind: str, fmu_dir: Path, sanitized_library: Path,
                                                       sanitized_host: Path, tmp_path: Path) -> None:
    from fmpy import extract, read_model_description

    fmu = fmu_dir / f"{kind}.fmu"
    unzipped = Path(extract(str(fmu), unzipdir=str(tmp_path / kind)))
    md = read_model_description(str(fmu))
    ident = md.coSimulation.modelIdentifier
    binary = unzipped / "binaries" / "linux64" / f"{ident}.so"
    shutil.copyfile(sanitized_library, binary)
    inp = next(v for v in md.modelVariables if v.causality == "input")
    outs = [str(v.valueReference) for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    np.savetxt(tmp_path / "inputs.txt", np.full(N_STEPS, float(inp.start or 0.0)), fmt="%.17g")
    env = host_environment()
    env.update({
        "HOST_THREADS": "2", "HOST_STATES": "1",
        "ASAN_OPTIONS": "detect_leaks=1:fast_unwind_on_malloc=0:halt_on_error=1:detect_stack_use_after_return=1",
        "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1",
        "LSAN_OPTIONS": f"suppressions={_suppressions(tmp_path)}:print_suppressions=0",
    })
    args = [str(sanitized_host), str(binary), ident, md.guid, (unzipped / "resources").as_uri(),
            repr(float(md.defaultExperiment.stepSize)), str(N_STEPS), str(inp.valueReference),
            str(tmp_path / "inputs.txt"), str(tmp_path / "outputs.txt"), ",".join(outs[:8])]
    proc = subprocess.run(args, capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600, check=False)
    reports = [mark for mark in REPORT_MARKS if mark in proc.stderr]
    assert proc.returncode == 0 and not reports, f"exit code {proc.returncode}, {reports}:\n{proc.stderr[-6000:]}"
    assert "freed failures=0" in proc.stdout and proc.stdout.count(f"stepped {N_STEPS}") == 2, proc.stdout
    first, second = (np.loadtxt(tmp_path / f"outputs.txt.{i}", ndmin=2) for i in (1, 2))
    assert first.shape == (N_STEPS + 1, 2 + len(outs[:8])) and np.all(np.isfinite(first))
    assert np.array_equal(first, second)

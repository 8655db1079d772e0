"""Every allocation the native layer makes may fail, and each failure is handled (issue 19, §5).

tests/c_host/fail_alloc.c, preloaded into the C host, fails exactly one allocation made from
the FMU's binary (malloc, calloc or realloc called from fmu_src/native/fmi2_python.c; the
host's, libc's and Python's own allocations go through).  A first run fails none and lists
every allocation the binary makes in a life cycle with the FMU-state functions (HOST_STATES=1:
instantiate, initialise, step, get/serialise/set/deserialise states, debug categories, free),
with its call site.  Then, for the first allocation of every call site, a run that fails it:

* the host is never crashed (no signal, exit code 0 or 1);
* a failed FMI call (exit code 1) was logged through the FMI logger: "out of memory", or
  "MemoryError" where the failure surfaced inside a Python call of the layer;
* a run whose every call succeeded (the failure absorbed, e.g. a log message dropped and
  counted) has outputs bit-identical to the run without failures: nothing changed silently.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from native_support import compile_host, host_environment

from fmu_src.native.compile import WARNING_FLAGS

N_STEPS = 20
INTERPOSER = Path(__file__).parent / "c_host" / "fail_alloc.c"


@pytest.fixture(scope="module")
def interposer(tmp_path_factory) -> Path:
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (gcc or cc)")
    lib = tmp_path_factory.mktemp("fail_alloc") / "fail_alloc.so"
    proc = subprocess.run([cc, "-std=gnu99", *WARNING_FLAGS, "-O1", "-fPIC", "-shared", "-o", str(lib),
                           str(INTERPOSER), "-ldl"], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr  # warnings are errors here too
    return lib


@pytest.fixture(scope="module")
def lifecycle(fmu_dir: Path, interposer: Path, tmp_path_factory):
    """run(fail_at) -> (CompletedProcess, outputs or None, report lines) of Vehicle.fmu's life cycle."""
    from fmpy import extract, read_model_description

    folder = tmp_path_factory.mktemp("alloc_lifecycle")
    fmu = fmu_dir / "Vehicle.fmu"
    unzipped = Path(extract(str(fmu), unzipdir=str(folder / "Vehicle")))
    md = read_model_description(str(fmu))
    ident = md.coSimulation.modelIdentifier
    binary = unzipped / "binaries" / "linux64" / f"{ident}.so"
    inp = next(v for v in md.modelVariables if v.causality == "input")
    outs = [str(v.valueReference) for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    np.savetxt(folder / "inputs.txt", np.full(N_STEPS, float(inp.start or 0.0)), fmt="%.17g")
    host = compile_host(folder)

    def run(fail_at: int):
        out, report = folder / f"outputs-{fail_at}.txt", folder / f"report-{fail_at}.txt"
        env = host_environment()
        env.update({"HOST_STATES": "1", "LD_PRELOAD": str(interposer), "FAIL_ALLOC_IN": binary.name,
                    "FAIL_ALLOC_AT": str(fail_at), "FAIL_ALLOC_REPORT": str(report)})
        args = [str(host), str(binary), ident, md.guid, (unzipped / "resources").as_uri(),
                repr(float(md.defaultExperiment.stepSize)), str(N_STEPS), str(inp.valueReference),
                str(folder / "inputs.txt"), str(out), ",".join(outs[:8])]
        proc = subprocess.run(args, capture_output=True, text=True, env=env, cwd=folder, timeout=300, check=False)
        lines = report.read_text().split("\n") if report.exists() else []
        sites = [tuple(map(int, line.split())) for line in lines if line.strip()]
        outputs = np.loadtxt(out, ndmin=2) if out.exists() and out.stat().st_size else None
        return proc, outputs, sites

    return run


def test_every_allocation_site_fails_cleanly(lifecycle) -> None:
    proc, base, calls = lifecycle(0)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert base is not None and base.shape[0] == N_STEPS + 1
    first_per_site: dict[int, int] = {}
    for index, site in calls:
        first_per_site.setdefault(site, index)
    # the instance, the strings, the categories, the message queue, the states and their list...
    assert len(first_per_site) >= 5, calls
    for site, index in sorted(first_per_site.items(), key=lambda kv: kv[1]):
        proc, outputs, _ = lifecycle(index)
        where = f"allocation {index} (site +{site:#x})"
        assert proc.returncode in (0, 1), f"{where}: the host died (exit {proc.returncode}):\n{proc.stderr[-3000:]}"
        if proc.returncode == 1:
            logged = "out of memory" in proc.stderr or "MemoryError" in proc.stderr
            assert logged, f"{where}: a call failed without a log message:\n{proc.stderr[-3000:]}"
        else:
            assert outputs is not None and np.array_equal(outputs, base), f"{where}: absorbed, but the outputs changed"

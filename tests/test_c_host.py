"""The FMUs outside any Python process: a C host (tests/c_host/host.c), compiled here with
gcc, dlopens an FMU's linux64 binary and calls fmi2Instantiate, SetupExperiment,
Enter/ExitInitializationMode, SetReal/SetString, DoStep, GetReal, Terminate and
FreeInstance for 100 steps.  The FMUs carry wheelrail's own native binary (fmu_src.native),
linked to libpython: the host needs neither LD_PRELOAD nor PYTHONHOME/PYTHONPATH (it gets
the environment of the Python that built the FMU), and it exits with status 0 (pythonfmu
0.7's binary read freed memory at exit and sometimes died of SIGABRT; docs/interop.md).

Its outputs must equal fmpy's for the same parameters and inputs; two instances in two
threads of the host (HOST_THREADS=2), each a full life cycle, give the single instance's
results; the FMU-state functions replay the second half bit for bit (HOST_STATES=1).
"""
from __future__ import annotations

import signal
import subprocess
import sysconfig
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from native_support import compile_host
from native_support import host_environment as _clean_environment

from wheelrail.cosim.component import InputMode
from wheelrail.model.fmu_parameters import track_parameters, vehicle_parameters
from wheelrail.io.scenario_files import builtin

N_STEPS = 100
STEP = 1e-4  # [s]
#: Host and fmpy run the same Python code on the same inputs: agreement to round-off.
RTOL = 1e-12


def libpython() -> Path:
    """The running interpreter's shared libpython3.x.so (what a C host must preload)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        pytest.skip("this Python is built without a shared libpython")
    lib = Path(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME"))
    if not lib.is_file():
        pytest.skip(f"{lib} does not exist")
    return lib


def host_environment() -> dict[str, str]:
    """Environment for the host: nothing Python-specific at all (no LD_PRELOAD, no PYTHONHOME
    or PYTHONPATH): the native binary is linked to libpython and knows its Python."""
    libpython()  # skip where there is no shared libpython to link against
    return _clean_environment()


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    return compile_host(tmp_path_factory.mktemp("c_host"))


@dataclass(frozen=True)
class Case:
    """One FMU driven with the given parameters and input sequence; outputs recorded."""

    fmu: Path
    parameters: Mapping[str, float | str]
    input_name: str
    inputs: np.ndarray  # N_STEPS values: the input set before doStep(t_k, STEP)
    outputs: tuple[str, ...]


@dataclass(frozen=True)
class HostRun:
    returncode: int
    stdout: str
    stderr: str
    results: np.ndarray  # rows: k, t, outputs...

    @property
    def exit_status(self) -> str:
        if self.returncode < 0:
            return f"killed by {signal.Signals(-self.returncode).name}"
        return f"exit code {self.returncode}"


def _t() -> np.ndarray:
    return STEP * np.arange(N_STEPS)


@pytest.fixture(scope="module")
def track_case(fmu_dir) -> Case:
    """The dynamic track (track_model = "dynamic", which imports scipy) with a corrugation
    from x = 0, under a force oscillating about the static load."""
    s = builtin("paper-fig8b-dynamic").replace(irregularity="corrugation", x_z1=0.0)
    P = s.P0 * (1.0 + 0.1 * np.sin(2 * np.pi * 50.0 * _t()))
    return Case(fmu_dir / "Track.fmu", track_parameters(s, InputMode.SAMPLE), "P", P, ("w0", "z", "u_rail"))


@pytest.fixture(scope="module")
def vehicle_case(fmu_dir) -> Case:
    """The 3-mass chain with Hertz contact on a rail surface moving sinusoidally."""
    s = builtin("paper-fig8b")
    u = 1e-4 * np.sin(2 * np.pi * 50.0 * _t())
    return Case(fmu_dir / "Vehicle.fmu", vehicle_parameters(s, InputMode.SAMPLE), "u_rail", u,
                ("P", "w[1]", "w[2]", "w[3]"))


def run_host(host: Path, case: Case, unzipped: str, workdir: Path, exit_mode: str | None = None,
             options: Mapping[str, str] | None = None, out_name: str = "outputs.txt") -> HostRun:
    """The host on ``case``; ``options``: HOST_* environment variables (tests/c_host/host.c);
    the results are read from ``out_name`` (``outputs.txt.1`` for the first thread)."""
    from fmpy import read_model_description

    md = read_model_description(case.fmu)
    vr = {v.name: v for v in md.modelVariables}
    identifier = md.coSimulation.modelIdentifier
    inputs = workdir / "inputs.txt"
    np.savetxt(inputs, case.inputs, fmt="%.17g")
    out = workdir / "outputs.txt"
    args = [
        str(host), str(Path(unzipped, "binaries", "linux64", f"{identifier}.so")), identifier, md.guid,
        Path(unzipped, "resources").as_uri(), repr(STEP), str(N_STEPS), str(vr[case.input_name].valueReference),
        str(inputs), str(out), ",".join(str(vr[n].valueReference) for n in case.outputs),
    ]
    for name, value in case.parameters.items():
        kind = {"String": "s", "Integer": "i"}.get(vr[name].type, "r")
        text = value if kind == "s" else int(value) if kind == "i" else repr(float(value))
        args.append(f"{kind}:{vr[name].valueReference}={text}")
    env = host_environment()
    if exit_mode:
        env["HOST_EXIT"] = exit_mode
    env.update(options or {})
    proc = subprocess.run(args, capture_output=True, text=True, env=env, cwd=workdir, timeout=300, check=False)
    out = workdir / out_name
    results = np.loadtxt(out, ndmin=2) if out.is_file() else np.empty((0, 2 + len(case.outputs)))
    return HostRun(proc.returncode, proc.stdout, proc.stderr, results)


def run_fmpy(case: Case, open_fmu) -> np.ndarray:
    """The same calls through fmpy in this process."""
    inst = open_fmu(case.fmu, values=case.parameters)
    inst.init()
    rows = [[0, 0.0, *inst.get(case.outputs)]]
    for k, u in enumerate(case.inputs):
        inst.set({case.input_name: float(u)})
        inst.step(k * STEP, STEP)
        rows.append([k + 1, (k + 1) * STEP, *inst.get(case.outputs)])
    assert inst.errors() == []
    return np.array(rows)


def _check_against_fmpy(run: HostRun, expected: np.ndarray, name: str) -> None:
    assert "stepped 100" in run.stdout, run.stdout + run.stderr
    assert "freed failures=0" in run.stdout, run.stdout + run.stderr  # every FMI call returned OK
    assert run.results.shape == expected.shape
    assert np.all(np.isfinite(run.results))
    scale = np.max(np.abs(expected[:, 2:]), axis=0)
    assert np.all(scale > 0)
    diff = np.max(np.abs(run.results[:, 2:] - expected[:, 2:]), axis=0) / scale
    assert np.all(diff <= RTOL), f"{name}: relative differences {diff}"


@pytest.mark.parametrize("case_name", ["track_case", "vehicle_case"])
def test_c_host_equals_fmpy(case_name: str, request, host: Path, _unzipped, open_fmu, tmp_path: Path) -> None:
    case = request.getfixturevalue(case_name)
    run = run_host(host, case, _unzipped(case.fmu), tmp_path)
    expected = run_fmpy(case, open_fmu)
    _check_against_fmpy(run, expected, case.fmu.name)
    assert run.returncode == 0, run.exit_status + run.stderr  # no crash at exit


def test_c_host_leaving_through_exit_is_clean(host: Path, vehicle_case: Case, _unzipped, tmp_path: Path) -> None:
    """A host that leaves through _exit (skipping the exit handlers) is clean too."""
    run = run_host(host, vehicle_case, _unzipped(vehicle_case.fmu), tmp_path, exit_mode="_exit")
    assert run.returncode == 0, run.exit_status + run.stderr
    assert "freed failures=0" in run.stdout
    assert run.results.shape == (N_STEPS + 1, 2 + len(vehicle_case.outputs))


@pytest.mark.parametrize("case_name", ["track_case", "vehicle_case"])
def test_two_instances_in_two_threads_equal_one(case_name: str, request, host: Path, _unzipped,
                                                tmp_path: Path) -> None:
    """Two instances of one FMU, each a full life cycle in its own pthread at the same time
    (instantiated concurrently, then stepping interleaved under the GIL): every value equals
    the single instance's, bit for bit (the results are printed with %.17g)."""
    case = request.getfixturevalue(case_name)
    unzipped = _unzipped(case.fmu)
    single = run_host(host, case, unzipped, tmp_path)
    assert single.returncode == 0 and "freed failures=0" in single.stdout, single.stdout + single.stderr
    threads = run_host(host, case, unzipped, tmp_path, options={"HOST_THREADS": "2"}, out_name="outputs.txt.1")
    assert threads.returncode == 0, threads.exit_status + threads.stderr
    assert "freed failures=0" in threads.stdout and threads.stdout.count("stepped 100") == 2, threads.stdout
    second = np.loadtxt(tmp_path / "outputs.txt.2", ndmin=2)
    assert single.results.shape == (N_STEPS + 1, 2 + len(case.outputs))
    assert np.array_equal(threads.results, single.results) and np.array_equal(second, single.results)


def test_state_functions_replay_and_null_categories(host: Path, vehicle_case: Case, _unzipped,
                                                    tmp_path: Path) -> None:
    """HOST_STATES=1: get/serialise a state after 50 steps, the last 50 again from it and from
    its deserialised copy repeat bit for bit (checked by the host); a freed state and NULL
    debug categories give the documented statuses; the recorded run is unchanged."""
    unzipped = _unzipped(vehicle_case.fmu)
    plain = run_host(host, vehicle_case, unzipped, tmp_path)
    run = run_host(host, vehicle_case, unzipped, tmp_path, options={"HOST_STATES": "1"})
    assert run.returncode == 0 and "freed failures=0" in run.stdout, run.stdout + run.stderr
    assert np.array_equal(run.results, plain.results)
    assert "fmi2SetFMUstate: not a live FMU state of this instance" in run.stderr
    assert "fmi2SetDebugLogging: 1 of the 2 categories are NULL; ignored" in run.stderr

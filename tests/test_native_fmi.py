"""The project's own FMI 2.0 binary (fmu_src/native/fmi2_python.c) in place of pythonfmu 0.7's.

Every FMU call runs in a subprocess (fmpy host, or the C host of tests/c_host), so that a
crash at exit shows as a return code and never takes pytest down:

* (a) fresh-process life cycles of Track, Vehicle and WheelRail.fmu (instantiate, setup,
  initialisation, setReal, doStep, getReal, terminate, free; again with fmi2Reset in
  between): every process exits with code 0 and writes nothing on stderr.  A smoke test: the
  exit-time crash of pythonfmu's binary depends on memory layout (these 20 processes exited 0
  with it too, 2026-12); valgrind is the reliable detector (bench/valgrind_exit.py);
* (b) the status table, on a tiny pythonfmu slave defined here (NativeStatusProbe): Python
  exceptions -> fmi2Error with the message, StepRefused -> fmi2Discard, returned
  Fmi2Status values, unknown/mistyped value references and calls in the wrong state ->
  fmi2Error, the error state and the way back through fmi2SetFMUstate, a wrong GUID;
* (c) bit-identical results to pythonfmu's binary for Track (dynamic rail, scipy) and
  Vehicle, through fmpy and through the C host without LD_PRELOAD.

Skipped (with the reason) when the library cannot be built: no C compiler, no Python headers
or no shared libpython.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from native_support import pythonfmu_library, use_pythonfmu_binary

from fmu_src.native import install_native_library, unavailable_reason

FMI2_OK, FMI2_WARNING, FMI2_DISCARD, FMI2_ERROR = range(4)
#: Fresh processes for (a), each running every FMU kind twice (plain, with fmi2Reset).
LIFECYCLE_PROCESSES = 20
N_STEPS = 200
STEP = 1e-4  # [s]

# -- the subprocess side ------------------------------------------------------------------
DRIVER = r'''
import json, math, sys
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, calloc, free, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Terminated, fmi2LastSuccessfulTime)


class Fmu:
    """One FMU, extracted once; open() gives instances with their log messages."""

    def __init__(self, path):
        self.md = read_model_description(path)
        self.dir = extract(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.vars = {v.name: v for v in self.md.modelVariables}

    def open(self, logging=True, guid=None):
        messages = []

        def logger(env, instance, status, category, message):
            messages.append([status, (category or b"").decode(), (message or b"").decode()])

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        fmu = FMU2Slave(guid=guid or self.md.guid, unzipDirectory=self.dir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="probe")
        fmu.messages, fmu._keep = messages, (cb, logger)
        try:
            fmu.instantiate(loggingOn=logging, callbacks=cb)
        except Exception:
            fmu.failed = True
        return fmu


def status(call, *args):
    try:
        call(*args)
    except FMICallException as exc:
        return exc.status
    return 0


def lifecycle(path):
    """Two life cycles of one FMU: plain, and with fmi2Reset and a second run."""
    f = Fmu(path)
    inp = next(v for v in f.md.modelVariables if v.causality == "input")
    outs = [f.vr[v.name] for v in f.md.modelVariables if v.causality == "output" and v.type == "Real"]
    u = float(inp.start or 0.0)
    h = float(f.md.defaultExperiment.stepSize)
    results = []
    for reset in (False, True):
        fmu = f.open()
        runs = []
        for _ in range(2 if reset else 1):
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            fmu.setReal([inp.valueReference], [u])
            fmu.doStep(0.0, h)
            runs.append(fmu.getReal(outs))
            if reset and len(runs) == 1:
                fmu.reset()
        fmu.terminate()
        fmu.freeInstance()
        assert all(math.isfinite(y) for y in runs[0]), runs
        assert runs[0] == runs[-1], runs  # fmi2Reset: the same run again
        results.append(len(runs))
    return results


def run(path, parameters, input_name, inputs, outputs):
    """Steps with the given inputs; outputs after init and after each step, as hex floats."""
    f = Fmu(path)
    fmu = f.open()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for name, value in parameters.items():
        if f.vars[name].type == "String":
            fmu.setString([f.vr[name]], [value])
        elif f.vars[name].type == "Integer":
            fmu.setInteger([f.vr[name]], [int(value)])
        else:
            fmu.setReal([f.vr[name]], [float(value)])
    fmu.exitInitializationMode()
    out = [f.vr[n] for n in outputs]
    rows = [fmu.getReal(out)]
    for k, x in enumerate(inputs):
        fmu.setReal([f.vr[input_name]], [x])
        fmu.doStep(k * STEP, STEP)
        rows.append(fmu.getReal(out))
    fmu.terminate()
    fmu.freeInstance()
    return [[y.hex() for y in row] for row in rows]


def statuses(path):
    """The status table of NativeStatusProbe: {case: [returned statuses..., messages]}."""
    f = Fmu(path)
    g, u, y = f.vr["gain"], f.vr["u"], f.vr["y"]
    table = {}
    import os, shutil, tempfile

    # first of the process: without the helpers file the set-up fails (and is not kept)...
    full, f.dir = f.dir, tempfile.mkdtemp()
    shutil.copytree(full, f.dir, dirs_exist_ok=True)
    os.remove(os.path.join(f.dir, "resources", args["helpers_file"]))
    fmu = f.open()
    table["helpers_missing"] = {"s": [int(getattr(fmu, "failed", False))], "messages": fmu.messages}
    f.dir = full  # ... and the next instance sets it up

    def case(name, logging=True, init=True, guid=None):
        fmu = f.open(logging, guid)
        if not getattr(fmu, "failed", False):
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            if init:
                fmu.exitInitializationMode()
        table[name] = {"s": [], "messages": fmu.messages}
        return fmu, table[name]["s"]

    fmu, s = case("exception_in_exit_init", init=False)
    fmu.setReal([g], [-1.0])
    s += [status(fmu.exitInitializationMode), status(fmu.doStep, 0.0, STEP), status(fmu.getReal, [y]),
          status(fmu.terminate), status(fmu.reset)]
    fmu.setupExperiment(startTime=0.0), fmu.enterInitializationMode(), fmu.exitInitializationMode()
    s.append(status(fmu.doStep, 0.0, STEP))

    fmu, s = case("warning_exception_in_exit_init", init=False)
    fmu.setReal([g], [-3.0])
    s += [status(fmu.exitInitializationMode), status(fmu.doStep, 0.0, STEP), status(fmu.exitInitializationMode)]

    fmu, s = case("returned_error_in_exit_init", init=False)
    fmu.setReal([g], [-2.0])
    s += [status(fmu.exitInitializationMode), status(fmu.doStep, 0.0, STEP)]

    fmu, s = case("unknown_vr")
    s += [status(fmu.getReal, [99]), status(fmu.setReal, [99], [1.0]), status(fmu.doStep, 0.0, STEP)]

    fmu, s = case("wrong_type")
    s += [status(fmu.getInteger, [y]), status(fmu.getString, [g])]

    fmu, s = case("set_output")
    state = fmu.getFMUstate()
    s += [status(fmu.setReal, [y], [1.0]), status(fmu.doStep, 0.0, STEP), status(fmu.setFMUstate, state),
          status(fmu.doStep, 0.0, STEP)]
    fmu.freeFMUstate(state)

    fmu, s = case("step_before_init", init=False)
    s += [status(fmu.doStep, 0.0, STEP), status(fmu.exitInitializationMode), status(fmu.doStep, 0.0, STEP)]

    fmu, s = case("after_terminate")
    s += [status(fmu.doStep, 0.0, STEP), status(fmu.terminate), status(fmu.doStep, STEP, STEP),
          status(fmu.setReal, [u], [1.0]), status(fmu.getReal, [y]), status(fmu.terminate)]

    fmu, s = case("step_refused")
    fmu.setReal([u], [float("nan")])
    s += [status(fmu.doStep, 0.0, STEP), int(fmu.getBooleanStatus(fmi2Terminated)),
          fmu.getRealStatus(fmi2LastSuccessfulTime)]
    fmu.setReal([u], [1.0])
    s += [status(fmu.doStep, 0.0, STEP), int(fmu.getBooleanStatus(fmi2Terminated)),
          fmu.getRealStatus(fmi2LastSuccessfulTime)]

    fmu, s = case("step_false_and_warning")
    fmu.setReal([u], [-2e6])
    s.append(status(fmu.doStep, 0.0, STEP))
    fmu.setReal([u], [2e6])
    s.append(fmu.fmi2DoStep(fmu.component, 0.0, STEP, 1))  # fmpy raises only above fmi2Warning

    fmu, s = case("logging_off", logging=False)
    fmu.setReal([u], [2e6])
    s += [fmu.fmi2DoStep(fmu.component, 0.0, STEP, 1), status(fmu.getReal, [99])]

    fmu, s = case("wrong_guid", guid="{00000000-0000-0000-0000-000000000000}")
    s.append(int(getattr(fmu, "failed", False)))

    # without modelDescription.xml beside the resources (as fmpy's simulate_fmu extracts):
    # the GUID comes from resources/fmi2_python_guid.txt
    from fmpy import simulate_fmu
    bare = tempfile.mkdtemp()
    for part in ("binaries", "resources"):
        shutil.copytree(os.path.join(f.dir, part), os.path.join(bare, part))
    full, f.dir = f.dir, bare
    fmu, s = case("guid_from_resources_file", guid="{00000000-0000-0000-0000-000000000000}")
    s.append(int(getattr(fmu, "failed", False)))
    fmu, s = case("guid_from_resources_file_ok")
    s.append(int(getattr(fmu, "failed", False)))
    f.dir = full
    result = simulate_fmu(path, stop_time=10 * STEP, step_size=STEP, output_interval=STEP, start_values={"u": 1.0})
    table["simulate_fmu"] = {"s": [float(result["y"][-1])], "messages": []}

    fmu, s = case("state_round_trip")
    fmu.setReal([u], [1.0])
    for k in range(3):
        fmu.doStep(k * STEP, STEP)
    state = fmu.getFMUstate()
    data = fmu.serializeFMUstate(state)
    for k in range(3, 5):
        fmu.doStep(k * STEP, STEP)
    y1 = fmu.getReal([y])
    fmu.terminate()
    restored = fmu.deSerializeFMUstate(data)
    fmu.setFMUstate(restored)  # back to stepping at t = 3 h, although terminated now
    for k in range(3, 5):
        fmu.doStep(k * STEP, STEP)
    s += [int(fmu.getReal([y]) == y1), y1[0], fmu.getRealStatus(fmi2LastSuccessfulTime)]
    fmu.freeFMUstate(state), fmu.freeFMUstate(restored)
    return table


command, args = sys.argv[1], json.loads(sys.argv[2])
STEP = args.pop("step", 1e-4)
result = {"lifecycle": lambda: [lifecycle(p) for p in args["fmus"]],
          "run": lambda: run(**args),
          "statuses": lambda: statuses(args["fmu"])}[command]()
print(json.dumps(result), flush=True)  # before any trouble at exit
'''

#: The probe slave: each behaviour the status table needs, nothing else.
PROBE_SLAVE = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class StepRefused(Exception):
    """Matched by class name by the native layer: fmi2Discard."""


class NativeStatusProbe(Fmi2Slave):
    """y' = gain * u; refuses NaN inputs, warns above 1e6, fails below -1e6."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.gain, self.u, self.y = 1.0, 0.0, 0.0
        self.register_variable(Real("gain", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, setter=self._refuse))

    def _refuse(self, value):
        raise ValueError(f"`y` is an output and cannot be set (got {value})")

    def _get_fmu_state(self):
        return {"gain": self.gain, "u": self.u, "y": self.y}

    def _set_fmu_state(self, state):  # not through the setters: y has none that accepts
        self.gain, self.u, self.y = state["gain"], state["u"], state["y"]

    def exit_initialization_mode(self):
        if self.gain == -3.0:  # raised with a warning status: still unfinished
            exc = RuntimeError("`gain` = -3 (raised with fmi2_status = 1)")
            exc.fmi2_status = 1
            raise exc
        if self.gain == -2.0:  # the log-and-return way (ignored by pythonfmu's binary)
            self.log("invalid parameter: `gain` = -2 (returned)", Fmi2Status.error)
            return Fmi2Status.error
        if self.gain < 0.0:
            raise ValueError(f"invalid parameter: `gain` must be >= 0, got {self.gain}")

    def do_step(self, current_time, step_size):
        if self.u != self.u:
            raise StepRefused("input `u` is NaN")
        if self.u < -1e6:
            return False
        self.y += step_size * self.gain * self.u
        if self.u > 1e6:
            self.log("u is large", Fmi2Status.warning)
            return Fmi2Status.warning
        return True
'''


def _python(command: str, args: dict[str, Any], cwd: Path) -> subprocess.CompletedProcess:
    driver = cwd / "native_fmi_driver.py"
    if not driver.is_file():
        driver.write_text(DRIVER)
    return subprocess.run([sys.executable, str(driver), command, json.dumps(args)], capture_output=True, text=True,
                          cwd=cwd, timeout=300, check=False)


def _result(proc: subprocess.CompletedProcess) -> Any:
    assert proc.returncode == 0, f"exit code {proc.returncode}\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    return json.loads(proc.stdout.strip().splitlines()[-1])


# -- fixtures -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Any]:
    """Track, Vehicle and WheelRail.fmu, as pythonfmu built them and with the native binary
    ({"pythonfmu": {kind: path}, "native": {...}, "coupled_error": why WheelRail is missing})."""
    reason = unavailable_reason()
    if reason and reason.startswith("compilation failed"):  # -Werror: a warning fails here, not skips
        pytest.fail(f"the native FMI library does not compile clean: {reason}")
    if reason:
        pytest.skip(f"native FMI library not buildable: {reason}")
    from fmu_src.build import build_coupled_fmu, build_fmus
    from wheelrail import builtin

    stock = tmp_path_factory.mktemp("pythonfmu_binary")
    build_fmus(stock, 3)
    kinds = ["Track", "Vehicle"]
    out: dict[str, Any] = {"pythonfmu": {}, "native": {}, "coupled_error": None}
    try:
        build_coupled_fmu(builtin("paper-fig8c"), stock)
        kinds.append("WheelRail")
    except Exception as exc:  # noqa: BLE001 - not this binary's business: reported by test_coupled_fmu_is_covered
        out["coupled_error"] = f"{type(exc).__name__}: {exc}"
    native = tmp_path_factory.mktemp("native_binary")
    for name in kinds:
        out["pythonfmu"][name] = stock / f"{name}.fmu"
        out["native"][name] = Path(shutil.copy2(stock / f"{name}.fmu", native / f"{name}.fmu"))
        assert install_native_library(out["native"][name])
        use_pythonfmu_binary(out["pythonfmu"][name])  # the builder installed ours there too
    return out


@pytest.fixture(scope="module")
def probe_fmu(tmp_path_factory, fmus) -> Path:
    """NativeStatusProbe.fmu (PROBE_SLAVE) with the native binary."""
    from pythonfmu import FmuBuilder

    folder = tmp_path_factory.mktemp("probe")
    script = folder / "wheelrail_native_status_probe.py"
    script.write_text(textwrap.dedent(PROBE_SLAVE))
    try:
        fmu = FmuBuilder.build_FMU(script, dest=folder / "out", canGetAndSetFMUstate=True, canSerializeFMUstate=True)
    finally:  # what pythonfmu's builder leaves in this process
        while str(folder) in sys.path:
            sys.path.remove(str(folder))
        sys.modules.pop(script.stem, None)
    assert install_native_library(Path(fmu))
    return Path(fmu)


# -- (a) life cycles ----------------------------------------------------------------------
def test_fresh_process_lifecycles_exit_cleanly(fmus, tmp_path: Path) -> None:
    paths = [str(path) for path in fmus["native"].values()]
    with ThreadPoolExecutor(max_workers=2) as pool:
        procs = list(pool.map(lambda _: _python("lifecycle", {"fmus": paths}, tmp_path), range(LIFECYCLE_PROCESSES)))
    codes = [p.returncode for p in procs]
    assert codes == [0] * LIFECYCLE_PROCESSES, next(p.stderr[-3000:] for p in procs if p.returncode)
    assert all(json.loads(p.stdout.splitlines()[-1]) == [[1, 2]] * len(paths) for p in procs)
    # nothing on stderr either: no traceback, no "corrupted double-linked list", no warning
    assert [p.stderr for p in procs] == [""] * LIFECYCLE_PROCESSES, next(p.stderr[-3000:] for p in procs if p.stderr)


def test_coupled_fmu_is_covered(fmus) -> None:
    """WheelRail.fmu takes part in the life cycles above, unless it cannot be built here."""
    if fmus["coupled_error"]:
        pytest.skip(f"WheelRail.fmu (paper-fig8c) cannot be built: {fmus['coupled_error'][:300]}")
    assert "WheelRail" in fmus["native"]


def test_binary_links_libpython_and_exports_fmi2_only(fmus, tmp_path: Path) -> None:
    import zipfile

    from fmu_src.native.compile import GUID_FILE, HELPERS, HELPERS_FILE

    with zipfile.ZipFile(fmus["native"]["Vehicle"]) as z:
        (tmp_path / "Vehicle.so").write_bytes(z.read("binaries/linux64/Vehicle.so"))
        guid_file = z.read(f"resources/{GUID_FILE}").decode().strip()
        assert z.read(f"resources/{HELPERS_FILE}") == HELPERS.read_bytes()  # the binary's Python part
    from fmpy import read_model_description

    assert guid_file == read_model_description(fmus["native"]["Vehicle"]).guid
    dynamic = subprocess.run(["readelf", "-d", str(tmp_path / "Vehicle.so")], capture_output=True, text=True,
                             check=False).stdout
    assert "libpython3" in dynamic and "NODELETE" in dynamic
    table = subprocess.run(["nm", "-D", "--defined-only", str(tmp_path / "Vehicle.so")], capture_output=True,
                           text=True, check=False).stdout
    exported = [line.split()[-1] for line in table.splitlines() if line.strip()]
    assert len(exported) == 34 and all(name.startswith("fmi2") for name in exported), exported


def test_the_comparison_fmus_carry_pythonfmus_binary(fmus) -> None:
    """(c) compares with pythonfmu's own binary, not with ours twice."""
    import zipfile

    for name, path in fmus["pythonfmu"].items():
        with zipfile.ZipFile(path) as z:
            assert z.read(f"binaries/linux64/{name}.so") == pythonfmu_library().read_bytes(), name
        with zipfile.ZipFile(fmus["native"][name]) as z:
            assert z.read(f"binaries/linux64/{name}.so") != pythonfmu_library().read_bytes(), name


# -- (b) statuses -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def table(probe_fmu, tmp_path_factory) -> dict[str, Any]:
    from fmu_src.native.compile import HELPERS_FILE

    args = {"fmu": str(probe_fmu), "helpers_file": HELPERS_FILE}
    return _result(_python("statuses", args, tmp_path_factory.mktemp("statuses")))


def _texts(entry: dict[str, Any], status: int | None = None) -> list[str]:
    return [m for s, _, m in entry["messages"] if status is None or s == status]


def test_exception_gives_error_with_message_and_the_error_state(table) -> None:
    entry = table["exception_in_exit_init"]
    # exitInit raised -> Error; then doStep refused (error state), getReal allowed, terminate
    # not allowed after an error (FMI 2.0), reset back to a working instance
    assert entry["s"] == [FMI2_ERROR, FMI2_ERROR, FMI2_OK, FMI2_ERROR, FMI2_OK, FMI2_OK]
    errors = _texts(entry, FMI2_ERROR)
    assert "ValueError: invalid parameter: `gain` must be >= 0, got -1.0" in errors[0]
    assert errors[0].startswith("fmi2ExitInitializationMode: ") and "wheelrail_native_status_probe.py" in errors[0]
    assert next(c for s, c, _ in entry["messages"] if s == FMI2_ERROR) == "logStatusError"
    assert "not allowed in state error" in errors[1]


def test_exception_with_warning_status_is_an_error_and_does_not_advance(table) -> None:
    entry = table["warning_exception_in_exit_init"]
    # exitInit raised (with fmi2_status 1): fmi2Error, the error state; no stepping, no second exit
    assert entry["s"] == [FMI2_ERROR, FMI2_ERROR, FMI2_ERROR]
    errors = _texts(entry, FMI2_ERROR)
    assert "RuntimeError: `gain` = -3 (raised with fmi2_status = 1)" in errors[0]
    assert "a raised call is unfinished, so fmi2Error" in errors[0]
    assert "not allowed in state error" in errors[1]


def test_missing_helpers_fail_instantiate_and_are_set_up_later(table) -> None:
    entry = table["helpers_missing"]
    assert entry["s"] == [1]
    assert "fmi2Instantiate: cannot read the Python helpers" in _texts(entry, FMI2_ERROR)[0]
    assert table["exception_in_exit_init"]["s"][0] == FMI2_ERROR  # later instances work


def test_returned_fmi2status_is_used(table) -> None:
    entry = table["returned_error_in_exit_init"]
    assert entry["s"] == [FMI2_ERROR, FMI2_ERROR]
    assert "invalid parameter: `gain` = -2 (returned)" in _texts(entry, FMI2_ERROR)[0]  # the slave's own log
    warned = table["step_false_and_warning"]
    assert warned["s"] == [FMI2_DISCARD, FMI2_WARNING]
    assert [1, "logStatusWarning", "u is large"] in warned["messages"]


def test_unknown_and_mistyped_value_references(table) -> None:
    entry = table["unknown_vr"]
    assert entry["s"] == [FMI2_ERROR, FMI2_ERROR, FMI2_OK]  # a host mistake: the instance stays usable
    assert _texts(entry, FMI2_ERROR) == ["fmi2GetReal: unknown value reference 99",
                                         "fmi2SetReal: unknown value reference 99"]
    entry = table["wrong_type"]
    assert entry["s"] == [FMI2_ERROR, FMI2_ERROR]
    assert "is a Real variable, not Integer" in _texts(entry)[0] and "not String" in _texts(entry)[1]


def test_set_output_error_and_recovery_through_set_fmu_state(table) -> None:
    entry = table["set_output"]
    assert entry["s"] == [FMI2_ERROR, FMI2_ERROR, FMI2_OK, FMI2_OK]
    assert "`y` is an output and cannot be set" in _texts(entry, FMI2_ERROR)[0]


def test_calls_in_the_wrong_state(table) -> None:
    entry = table["step_before_init"]
    assert entry["s"] == [FMI2_ERROR, FMI2_OK, FMI2_OK]
    assert "fmi2DoStep: not allowed in state initializationMode" in _texts(entry)[0]
    entry = table["after_terminate"]
    # doStep, terminate; then doStep, setReal refused; getReal allowed (FMI 2.0: final values)
    assert entry["s"] == [FMI2_OK, FMI2_OK, FMI2_ERROR, FMI2_ERROR, FMI2_OK, FMI2_ERROR]
    assert all("not allowed in state terminated" in m for m in _texts(entry, FMI2_ERROR))


def test_step_refused_is_discard_and_can_be_retried(table) -> None:
    entry = table["step_refused"]
    assert entry["s"] == [FMI2_DISCARD, 1, 0.0, FMI2_OK, 0, STEP]
    assert [FMI2_DISCARD, "logStatusDiscard", "fmi2DoStep: StepRefused: input `u` is NaN"] in [
        [s, c, m.split(" (at ")[0]] for s, c, m in entry["messages"]]


def test_logging_off_keeps_slave_messages_but_not_status_messages(table) -> None:
    entry = table["logging_off"]
    assert entry["s"] == [FMI2_WARNING, FMI2_ERROR]
    assert _texts(entry) == ["fmi2GetReal: unknown value reference 99"]


def test_wrong_guid_gives_null_and_a_message(table) -> None:
    entry = table["wrong_guid"]
    assert entry["s"] == [1]
    assert "fmi2Instantiate: wrong GUID {00000000-0000-0000-0000-000000000000}" in _texts(entry, FMI2_ERROR)[0]


def test_guid_from_the_resources_file_and_fmpy_simulate_fmu(table) -> None:
    assert table["guid_from_resources_file"]["s"] == [1]
    assert "wrong GUID" in _texts(table["guid_from_resources_file"], FMI2_ERROR)[0]
    assert table["guid_from_resources_file_ok"]["s"] == [0]
    assert table["simulate_fmu"]["s"][0] == pytest.approx(10 * STEP)  # fmpy's own master, y = t


def test_serialised_state_round_trip_restores_fmi_state_and_time(table) -> None:
    same, y, t = table["state_round_trip"]["s"]
    assert same == 1 and y == pytest.approx(5 * STEP)
    assert t == pytest.approx(5 * STEP)


# -- (c) same results as pythonfmu's binary -----------------------------------------------
@pytest.fixture(scope="module")
def runs() -> dict[str, dict[str, Any]]:
    from wheelrail import builtin
    from wheelrail.cosim.component import InputMode
    from wheelrail.model.fmu_parameters import track_parameters, vehicle_parameters

    t = STEP * np.arange(N_STEPS)
    track = builtin("paper-fig8b-dynamic").replace(irregularity="corrugation", x_z1=0.0)
    return {
        "Track": {"parameters": track_parameters(track, InputMode.SAMPLE), "input_name": "P",
                  "inputs": list(track.P0 * (1.0 + 0.1 * np.sin(2 * np.pi * 50.0 * t))),
                  "outputs": ["w0", "z", "u_rail"]},
        "Vehicle": {"parameters": vehicle_parameters(builtin("paper-fig8b"), InputMode.SAMPLE), "input_name": "u_rail",
                    "inputs": list(1e-4 * np.sin(2 * np.pi * 50.0 * t)), "outputs": ["P", "w[1]", "w[2]", "w[3]"]},
    }


def _c_host(tmp: Path, fmu: Path, case: dict[str, Any]) -> list[list[float]]:
    """The C host of tests/c_host on the native binary, without LD_PRELOAD or PYTHONPATH."""
    from fmpy import extract, read_model_description
    from native_support import compile_host, host_environment

    host = compile_host(tmp)
    md = read_model_description(fmu)
    vr = {v.name: v for v in md.modelVariables}
    unzipped = Path(extract(str(fmu), unzipdir=str(tmp / "unzipped")))
    np.savetxt(tmp / "in.txt", case["inputs"], fmt="%.17g")
    ident = md.coSimulation.modelIdentifier
    args = [str(host), str(unzipped / "binaries" / "linux64" / f"{ident}.so"), ident, md.guid,
            (unzipped / "resources").as_uri(), repr(STEP), str(N_STEPS), str(vr[case["input_name"]].valueReference),
            str(tmp / "in.txt"), str(tmp / "out.txt"), ",".join(str(vr[n].valueReference) for n in case["outputs"])]
    for name, value in case["parameters"].items():
        kind = {"String": "s", "Integer": "i"}.get(vr[name].type, "r")
        text = value if kind == "s" else int(value) if kind == "i" else repr(float(value))
        args.append(f"{kind}:{vr[name].valueReference}={text}")
    proc = subprocess.run(args, capture_output=True, text=True, env=host_environment(), cwd=tmp, timeout=300,
                          check=False)
    assert proc.returncode == 0 and "freed failures=0" in proc.stdout, proc.stdout + proc.stderr
    return np.loadtxt(tmp / "out.txt", ndmin=2)[:, 2:].tolist()


@pytest.mark.parametrize("name", ["Track", "Vehicle"])
def test_results_bit_identical_to_pythonfmu_binary(name: str, fmus, runs, tmp_path: Path) -> None:
    case = runs[name]
    args = [{**case, "path": str(fmus[kind][name]), "step": STEP} for kind in ("pythonfmu", "native")]
    with ThreadPoolExecutor(max_workers=2) as pool:
        procs = list(pool.map(lambda a: _python("run", a, tmp_path), args))
    # pythonfmu's binary may crash at exit (the bug this binary fixes): its results are
    # printed before, so only ours must exit cleanly
    stock = json.loads(procs[0].stdout.strip().splitlines()[-1])
    ours = _result(procs[1])
    assert len(ours) == N_STEPS + 1 and ours == stock
    host = _c_host(tmp_path, fmus["native"][name], case)
    assert host == [[float.fromhex(y) for y in row] for row in ours]

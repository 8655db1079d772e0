"""A standing fuzz test of the FMI API (issue 11, point 8): random sequences of FMI 2.0 calls on
every kind of FMU the package builds never crash or hang the host and return only documented
statuses.

Each FMU -- Track.fmu with one and with two contacts, the chain Vehicle.fmu (N = 3), the
Vehicle.fmu of a vehicle file with two wheels (wheelrail/model/vehicles/bogie.toml) and
WheelRail.fmu (paper-fig8c) -- is driven in its own subprocess by tests/fmi_call_fuzz_driver.py,
through ctypes (raw statuses), with EXAMPLES hypothesis examples of 4 to 40 calls each:
instantiate (right and wrong GUID, model exchange, resource URI forms), setup/enter/exit
initialisation, terminate, reset, freeInstance, set/get Real/Integer/Boolean/String on valid,
mistyped and unknown value references (NaN, infinite, huge, denormal values, junk strings, NULL
strings, a binary file as profile), doStep at the right, a wrong or a non-finite time with good,
zero, negative, NaN, infinite, huge and denormal step sizes, get/set/free FMU state, serialise and
deserialise (also truncated, without trailer, empty, garbage), the status functions, debug
logging, the unsupported functions, calls on a NULL component, two instances at once, every call
in and out of order.  The properties are in the driver's docstring: statuses only OK, Warning,
Discard or Error (never Fatal: nothing here makes an instance unusable), fmi2Error with a
message, out-of-order calls and unknown references refused with fmi2Error without changing the
state, every instance freed at the end of every example, and a clean life cycle afterwards.  A
crash fails the test with the calls that led to it (the driver logs each call before making
it), a hang after EXAMPLE_TIMEOUT (faulthandler) or PROCESS_TIMEOUT.

Cost: 5 subprocesses of EXAMPLES = 50 examples each (about 1,200 FMI calls per FMU), two at a
time: measured 0.5-1 s of fuzzing per FMU, about 10 s with the builds.  The seed is fixed in CI
and random locally (tests/seeds.py), shown in pytest's header and on failure;
WHEELRAIL_FMI_FUZZ_SEED and WHEELRAIL_FMI_FUZZ_EXAMPLES replay or extend a run (e.g. 1500
examples per FMU for a long hunt).

The regression tests below replay what the fuzz found (fixed with them):

* WheelRail.fmu's doStep(t, 1e300) ran ceil(1e300 / 8e-5) internal steps, i.e. for ever: now
  fmi2Discard above wheelrail.cosim.coupled.MAX_SUBSTEPS internal steps;
* an Integer output read while no component could be built (invalid parameters in
  initialisation mode) gave fmi2Error ("cannot convert float NaN to integer"), which put the
  instance into the error state so the parameter could no longer be corrected: now 0;
* Track.fmu with two contacts gave fmi2Error from fmi2GetReal after a NaN contact force was set
  (the multi-contact response refuses it), again the error state: now NaN, as with one contact,
  and the doStep is refused with fmi2Discard;
* setting a calculated parameter (the bogie's a[2]) gave fmi2Error with pythonfmu's bare
  "TypeError: 'NoneType' object is not callable": now a message that names it (still fmi2Error).
"""
from __future__ import annotations

import json
import math
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from fmu_src.native import unavailable_reason
from fmi_fuzz_support import EXAMPLES, checked_statuses, run_driver as _driver, explain as _explain
from seeds import FMI_FUZZ_SEED as SEED

OK, WARNING, DISCARD, ERROR = range(4)
BOGIE_TOML = Path(__file__).resolve().parents[1] / "wheelrail" / "model" / "vehicles" / "bogie.toml"
KINDS = ["Track-1-contact", "Track-2-contacts", "Vehicle-chain", "Vehicle-bogie-file", "WheelRail"]


@pytest.fixture(scope="module")
def fmus(fmu_build, coupled_fmu, tmp_path_factory) -> dict[str, Path]:
    reason = unavailable_reason()
    if reason:  # pythonfmu's fallback binary: unknown references are fmi2Fatal there (docs/fmus.md)
        pytest.skip(f"wheelrail's native FMI binary cannot be built here: {reason}")
    from fmu_src.build import build_fmus
    from wheelrail.io.scenario_files import load_vehicle_toml

    chain = fmu_build(3)
    track2, bogie = build_fmus(tmp_path_factory.mktemp("fuzz_bogie"), vehicle=load_vehicle_toml(BOGIE_TOML))
    return dict(zip(KINDS, [chain.track, track2, chain.vehicle, bogie, coupled_fmu]))


@pytest.fixture(scope="module")
def fuzzed(fmus, tmp_path_factory) -> dict[str, tuple[subprocess.CompletedProcess, Path]]:
    """Every FMU fuzzed in its own subprocess, two at a time (EXAMPLES examples, seed SEED)."""
    root = tmp_path_factory.mktemp("fmi_fuzz")

    def run(kind: str):  # noqa: ANN202
        folder = root / kind
        return _driver({"fmu": str(fmus[kind]), "examples": EXAMPLES, "seed": SEED}, folder), folder

    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(zip(KINDS, pool.map(run, KINDS)))


@pytest.mark.parametrize("kind", KINDS)
def test_random_call_sequences_never_crash_and_return_documented_statuses(kind: str, fuzzed) -> None:
    proc, folder = fuzzed[kind]
    statuses = checked_statuses(proc, folder, SEED)
    assert statuses["fmi2ExitInitializationMode"].get("0", 0) > 0, statuses


# -- what the fuzz found --------------------------------------------------------------------
def _replay(fmu: Path, ops: list, folder: Path, start: str = "stepping") -> list[list]:
    """[function, status, messages(, values)] of every call of ``ops`` after ``start``."""
    proc = _driver({"fmu": str(fmu), "replay": ops, "start": start}, folder)
    assert proc.returncode == 0, _explain(proc, folder)
    return json.loads(proc.stdout.strip().splitlines()[-1])["trace"]


def test_max_substeps_bounds_a_communication_step() -> None:
    from wheelrail.cosim.coupled import MAX_SUBSTEPS
    from wheelrail.errors import StepRefused
    from wheelrail.model.assemble import coupled_system
    from wheelrail.io.scenario_files import builtin

    system = coupled_system(builtin("paper-fig8c"))
    assert system.substeps(MAX_SUBSTEPS * system.h) == (MAX_SUBSTEPS, system.h)
    for H in (1e300, 1e6, 1.01 * MAX_SUBSTEPS * system.h):
        with pytest.raises(StepRefused, match="more than 1000000 internal steps"):
            system.substeps(H)


def test_coupled_fmu_refuses_a_huge_step_at_once_and_steps_on(fmus, tmp_path: Path) -> None:
    trace = _replay(fmus["WheelRail"], [["step", 0, "now", "huge", False], ["step", 0, "now", "h", False],
                                        ["get", 0, "Integer", ["steps"]]], tmp_path)
    assert [row[:2] for row in trace] == [["fmi2DoStep", DISCARD], ["fmi2DoStep", OK], ["fmi2GetInteger", OK]]
    assert "would take more than 1000000 internal steps" in trace[0][2][0]
    assert trace[2][3] == [1]  # the refused step took none


def test_integer_output_without_a_component_reads_zero_and_leaves_init_open(fmus, tmp_path: Path) -> None:
    trace = _replay(fmus["WheelRail"], [["set", 0, "Real", [["step", -1.0]]], ["get", 0, "Integer", ["steps"]],
                                        ["get", 0, "Real", ["P"]], ["set", 0, "Real", [["step", "start"]]],
                                        ["exit", 0], ["step", 0, "now", "h", False]], tmp_path,
                    start="initializationMode")
    assert [row[1] for row in trace] == [OK, OK, OK, OK, OK, OK], trace
    assert trace[1][3] == [0] and math.isnan(trace[2][3][0])  # nothing computed: 0, and NaN for a Real


def test_setting_a_calculated_parameter_is_refused_by_name(fmus, tmp_path: Path) -> None:
    """The bogie's wheel offset a[2] is a calculatedParameter: fmi2Error that says so (it was a
    bare "TypeError: 'NoneType' object is not callable" from pythonfmu)."""
    trace = _replay(fmus["Vehicle-bogie-file"], [["set", 0, "Real", [["a[2]", 3.0]]],
                                                 ["get", 0, "Real", ["a[2]"]]], tmp_path)
    assert [row[1] for row in trace] == [ERROR, OK], trace
    assert "`a[2]` is a calculated parameter and cannot be set" in " ".join(trace[0][2])
    assert trace[1][3] == [2.5]


def test_nan_contact_force_on_two_contacts_reads_nan_and_refuses_the_step(fmus, tmp_path: Path) -> None:
    trace = _replay(fmus["Track-2-contacts"], [["set", 0, "Real", [["P[1]", float("nan")]]],
                                               ["get", 0, "Real", ["w0[1]", "w0[2]"]],
                                               ["step", 0, "now", "h", False],
                                               ["set", 0, "Real", [["P[1]", "input0"]]],
                                               ["step", 0, "now", "h", False]], tmp_path, start="stepped")
    assert [row[1] for row in trace] == [OK, OK, DISCARD, OK, OK], trace
    assert all(w != w for w in trace[1][3])  # NaN in, NaN out (sample mode: outputs follow the input)
    assert "input `P[1]` must be finite" in " ".join(trace[2][2])

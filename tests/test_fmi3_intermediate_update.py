"""FMI 3.0 vehicle FMUs that take their rail input's rate through intermediate update (issue 23,
"Held-input vehicle FMUs, made accurate", the FMI 3.0 half; the FMI 2.0 half:
tests/test_held_inputs.py).

FMI 3.0 has no fmi2SetRealInputDerivatives.  An FMU that declares providesIntermediateUpdate and
its inputs intermediateUpdate="true" calls the importer's fmi3IntermediateUpdateCallback inside
fmi3DoStep; where it requests a set at t', the master sets u(t) + (t' - t) du/dt, the rate being
the one the FMI 2.0 path computes (wheelrail/host/input_derivatives.py, intermediate_update.py).

The vehicle: tests/c_vehicle3/wheel_chains3.c (written independently: other names, heights up
positive, kN, array inputs) built with -DINTERMEDIATE_UPDATE, which asks for the rail height at
each RK4 sub-step's midpoint and evaluates its Hertz contact at every stage.  Three FMUs:

* ``IU``: that build declaring intermediate update (the master passes the callback);
* ``HELD``: the same binary not declaring it (no callback: it holds the input set before the step);
* ``PLAIN``: the default build (input and contact force held from the step start, tests/test_fmi3_vehicle.py).

Against the monolithic reference of paper-fig8c (tests/reference/monolithic.py) over its
from-rest transient (0.05 s), the observed order log2(e(h) / e(h/2)) at h = 2e-5, 1e-5, 5e-6 s
(as tests/test_held_inputs.py), loop-solve:

* IU: 2.0003, 2.0002 (error 4.1e-4 at 2e-5 s); iterate 1.9998, 1.9999 (4.1e-4).  The remainder
  of a second-order error is O(h^3), so 2 +- 0.1;
* PLAIN: 1.0014, 1.0007, hence 1 +- 0.1 (test_fmi3_vehicle.py's bound);
* HELD: 0.898, 0.948, pre-asymptotic from below (C1 h + C2 h^2, C2 < 0, the held input seen by a
  contact evaluated at every stage: the numbers of the FMI 2.0 C vehicle held, to the digits),
  hence 1 -0.15/+0.1 (test_held_inputs.py's bound).
"""
from __future__ import annotations

import ctypes

import json
import logging
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmi3_vehicle_support import Variant, compile_wheel_chains, model_description, vehicle_map, wheel_chains_fmu
from wheelrail.cli import main
from wheelrail.cosim.master import SimulationResult
from wheelrail.errors import FMUError, InterfaceError
from wheelrail.host.fmpy3_subsystem import FMU3Subsystem
from wheelrail.host.input_derivatives import HELD, INTERPOLATED, interpolates_inputs
from wheelrail.host.subsystems import open_subsystem
from wheelrail.io.scenario_files import builtin, replaced
from wheelrail.run import run_scenario
from wheelrail.run.coupling_error import estimate_coupling_error

from reference.monolithic import paper_case, reference_run

P0 = 98100.0  #: the paper's static load (m1 + m2 + m3) g [N]
TEND = 0.05  #: [s] the from-rest transient of paper-fig8c: where the coupling error is largest
STEPS = (2e-5, 1e-5, 5e-6)
SECOND_ORDER = (1.9, 2.1)
FIRST_ORDER = (0.9, 1.1)
HELD_ORDER = (0.85, 1.1)
IU, PLAIN = "intermediate-update", "plain"
H_SUB = 2.5e-4  #: a communication step of 3 internal sub-steps (at most 1e-4 s each)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("wheel_chains3_iu")
    lib = compile_wheel_chains(folder, intermediate_update=True)
    plain = tmp_path_factory.mktemp("wheel_chains3_plain")
    return {IU: wheel_chains_fmu(lib, folder / "IU.fmu", variant=Variant(intermediate_update=True)),
            HELD: wheel_chains_fmu(lib, folder / "Held.fmu"),
            PLAIN: wheel_chains_fmu(compile_wheel_chains(plain), plain / "Plain.fmu")}


def case(fmu: Path, **changes):
    s = replaced(builtin("paper-fig8c"), x_obs=[], vehicle_fmu=str(fmu), vehicle_fmu_map=vehicle_map(),
                 vehicle_fmu_P0=P0, vehicle_file="", tend=TEND, backend="direct")
    return s.replace(**changes) if changes else s


def true_error(result: SimulationResult, w_static: float) -> float:
    """max |w0_bar - w0_bar_ref| over the run against the monolithic reference."""
    ref = reference_run(**{**paper_case("fig8c"), "t_end": float(result.t[-1])}, t_eval=result.t)
    return float(np.max(np.abs(result.w0[0] / w_static - ref["w_bar"])))


def orders(fmu: Path, coupling: str = "loop-solve") -> tuple[list[float], list[float]]:
    errors = []
    for h in STEPS:
        s = case(fmu, step=h, coupling=coupling)
        errors.append(true_error(run_scenario(s).result, s.w_static))
    return errors, [math.log2(a / b) for a, b in zip(errors, errors[1:])]


def vehicle(fmu: Path) -> FMU3Subsystem:
    """An instance of the one-wheel vehicle (start values), its input rail_height set to 0."""
    sub = open_subsystem(fmu, ["rail_height"], {}, "Vehicle")
    sub.set_inputs([0.0])
    sub.start()
    return sub


@pytest.mark.parametrize("n_wheels", [1, 2])
def test_the_intermediate_update_fmu_is_a_valid_fmi3_fmu(tmp_path, n_wheels) -> None:
    from fmpy.validation import validate_fmu

    lib = compile_wheel_chains(tmp_path, n_wheels, intermediate_update=True)
    fmu = wheel_chains_fmu(lib, tmp_path / "IU.fmu", n_wheels, Variant(intermediate_update=True))
    assert validate_fmu(str(fmu)) == []


def test_intermediate_update_is_second_order_held_inputs_first(fmus) -> None:
    iu, p_iu = orders(fmus[IU])
    plain, p_plain = orders(fmus[PLAIN])
    held, p_held = orders(fmus[HELD])
    print(f"\nmax |w0_bar error| over {TEND} s at {STEPS} s: intermediate update {iu}, orders {p_iu}; "
          f"default build {plain}, orders {p_plain}; the same binary held {held}, orders {p_held}")
    assert all(SECOND_ORDER[0] < p < SECOND_ORDER[1] for p in p_iu), p_iu
    assert all(FIRST_ORDER[0] < p < FIRST_ORDER[1] for p in p_plain), p_plain
    assert all(HELD_ORDER[0] < p < HELD_ORDER[1] for p in p_held), p_held
    assert iu[-1] < plain[-1] / 5  # measured 2.6e-5 against 3.1e-4 at 5e-6 s


def test_intermediate_update_can_be_iterated_at_second_order(fmus) -> None:
    """With the rate to the step-end iterate (StepEndRate) the midpoint value is (u(t) + u(t + h)) / 2:
    implicit in the input, stable, second order.  Without intermediate update it is refused."""
    errors, p = orders(fmus[IU], "iterate")
    print(f"\niterate: {errors}, orders {p}")
    assert all(SECOND_ORDER[0] < x < SECOND_ORDER[1] for x in p), p
    with pytest.raises(InterfaceError, match=r"Held.fmu holds its input `rail_height` over each step"):
        run_scenario(case(fmus[HELD], coupling="iterate", tend=0.004))


@pytest.mark.parametrize("coupling", ["loop-solve", "iterate"])
def test_track_fmu_and_the_in_process_track_give_the_same_run(fmus, fmu_dir, coupling) -> None:
    """The studies above (in-process track, for time) hold for Track.fmu, bit for bit."""
    s = case(fmus[IU], tend=0.01, coupling=coupling)
    via_fmu = run_scenario(s, backend="fmu", fmu_dir=fmu_dir)
    direct = run_scenario(s, backend="direct").result
    assert via_fmu.notes["inputs"] == INTERPOLATED
    np.testing.assert_array_equal(via_fmu.result.P, direct.P)
    np.testing.assert_array_equal(via_fmu.result.w0, direct.w0)


def test_the_callback_sets_the_line_at_each_requested_time_only(fmus) -> None:
    """Over doStep(0, 2.5e-4 s) (3 sub-steps of dt) the FMU calls back 6 times: at each
    sub-step's midpoint requesting a set, at its end (intermediateStepFinished) not.  The master
    sets u(0) + t' rate at the 3 midpoints, nothing else (the FMU refuses, fmi3Error, a set it
    did not request); its own counters agree.  A step without a rate sets nothing (held)."""
    sub = vehicle(fmus[IU])
    try:
        u0, rate = 1e-5, 0.04  # [m], [m/s] (their units: heights up positive)
        sub.set_inputs([u0])
        seen: list[list[float]] = []
        original, original_inputs = sub._set_float, sub._set_inputs

        def recording(c, vr, nvr, values, n):  # noqa: ANN001  (the bare call: values is an address)
            seen.append(list((ctypes.c_double * n).from_address(values)))
            return original(c, vr, nvr, values, n)

        def recording_inputs() -> int:  # set_inputs' call (hot_calls.array_call: its batch's values)
            seen.append(list(sub._in.values))
            return original_inputs()

        sub._set_float, sub._set_inputs = recording, recording_inputs
        sub.set_input_derivatives([rate])
        sub.do_step(0.0, H_SUB)
        dt = H_SUB / 3
        assert [len(v) for v in seen] == [1, 1, 1]
        assert [v[0] for v in seen] == pytest.approx([u0 + (k + 0.5) * dt * rate for k in range(3)], rel=1e-12)
        assert (sub.intermediate.calls, sub.intermediate.sets) == (6, 3)
        assert sub.get_outputs(["intermediate_requests", "intermediate_sets"]) == [3.0, 3.0]
        seen.clear()
        sub.set_inputs([2e-5])  # the next step, without a rate: held
        sub.do_step(H_SUB, H_SUB)
        assert seen == [[2e-5]]  # the set_inputs only
        assert (sub.intermediate.calls, sub.intermediate.sets) == (12, 3)
        assert sub.get_outputs(["intermediate_requests", "intermediate_sets"]) == [6.0, 3.0]
    finally:
        sub.terminate()


def test_a_step_redone_after_a_state_restore_is_the_same(fmus) -> None:
    """The rate is for the next step only: restored and given the same inputs and rate, the step
    gives the same state; without the rate another (the input held)."""
    sub = vehicle(fmus[IU])
    names = ["wheel_height", "bogie_height", "wheel_force"]
    try:
        saved = sub.get_state()
        runs = []
        for rate in (0.04, 0.04, None):
            sub.set_state(saved)
            sub.set_inputs([1e-5])
            if rate is not None:
                sub.set_input_derivatives([rate])
            sub.do_step(0.0, H_SUB)
            sub.set_inputs([1e-5])  # outputs for the same input
            runs.append(sub.get_outputs(names))
        sub.free_state(saved)
    finally:
        sub.terminate()
    assert runs[0] == runs[1] and runs[2] != runs[0], runs


def test_the_summary_says_interpolated_and_held_is_warned(fmus, caplog) -> None:
    with caplog.at_level(logging.WARNING):
        run = run_scenario(case(fmus[IU], tend=0.004))
    assert run.notes["inputs"] == INTERPOLATED and not caplog.records
    with caplog.at_level(logging.WARNING):
        held = run_scenario(case(fmus[HELD], tend=0.004))
    warned = [r.getMessage() for r in caplog.records if "holds its rail input" in r.getMessage()]
    assert held.notes["inputs"] == HELD and len(warned) == 1
    assert "(no intermediate update of its rail inputs)" in warned[0] and "first order in `step`" in warned[0]


def test_the_cli_summary_and_the_coupling_error_estimate(fmus, tmp_path) -> None:
    """`wheelrail run --estimate-coupling-error`: inputs "interpolated", Richardson of order 2;
    the estimate near the true error at the default 8e-5 s (second order: the remainder is
    O(h^3); measured ratio 1.000), within 5 %, as the FMI 2.0 test holds it."""
    toml = tmp_path / "iu.toml"
    toml.write_text(f'scenario = "paper-fig8c"\nvehicle_fmu = "{fmus[IU]}"\nvehicle_fmu_P0 = {P0}\ntend = {TEND}\n'
                    'backend = "direct"\nvehicle_file = ""\nx_obs = []\n[vehicle_fmu_map]\n'
                    'P = {name = "wheel_force", sign = -1}\nu_rail = {name = "rail_height", sign = -1}\n')
    out = tmp_path / "out"
    assert main(["run", str(toml), "--out", str(out), "--no-plot", "--estimate-coupling-error"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["vehicle_fmu"]["inputs"] == INTERPOLATED and summary["coupling_error"]["order"] == 2
    run = run_scenario(case(fmus[IU]))
    est = estimate_coupling_error(run)
    true = true_error(run.result, run.scenario.w_static)
    assert est.order == 2 and 1 / 1.05 < true / est.w0_bar < 1.05, (true, est)


def test_what_counts_as_intermediate_update(fmus, tmp_path) -> None:
    """providesIntermediateUpdate without intermediateUpdate inputs, or the reverse, is held."""
    from fmpy import read_model_description

    xml = model_description(1, Variant(intermediate_update=True))
    variants = {"both": xml, "no input attribute": xml.replace(' intermediateUpdate="true"', ""),
                "no capability": xml.replace('providesIntermediateUpdate="true"', 'providesIntermediateUpdate="false"')}
    found = {}
    for name, text in variants.items():
        path = tmp_path / f"{name}.fmu"
        with zipfile.ZipFile(path, "w") as z:
            z.writestr("modelDescription.xml", text)
        found[name] = interpolates_inputs(read_model_description(str(path)), path, ["rail_height"])
    assert found == {"both": True, "no input attribute": False, "no capability": False}
    assert interpolates_inputs(read_model_description(str(fmus[IU])), fmus[IU], ["rail_height[1]"])


def test_a_set_the_fmu_refuses_in_the_callback_is_an_fmu_error(fmus, capfd) -> None:
    """An infinite rate: the FMU refuses the non-finite set inside the callback (fmi3Error, which
    fmpy raises there); the host keeps it and raises FMUError in one line after doStep."""
    sub = vehicle(fmus[IU])
    try:
        sub.set_input_derivatives([math.inf])
        with pytest.raises(FMUError) as info:
            sub.do_step(0.0, H_SUB)
    finally:
        sub.terminate()
    message = str(info.value)
    assert message == (f"Vehicle: doStep(0.0, {H_SUB}): setting its inputs at t = {H_SUB / 6!r} s in "
                       "fmi3IntermediateUpdateCallback failed: fmi3SetFloat64: the value is not finite")
    assert "Exception ignored" not in capfd.readouterr().err


def test_an_exception_in_the_callback_does_not_escape_into_ctypes(fmus, capfd) -> None:
    """Any exception inside the callback: kept, later calls of the step do nothing, FMUError (one
    line) after doStep; an interrupt is raised as it was; the instance steps on afterwards."""
    sub = vehicle(fmus[IU])
    try:
        calls = []

        def failing(values) -> None:  # noqa: ANN001
            calls.append(1)
            raise (KeyboardInterrupt() if len(calls) > 1 else ValueError("no value\nfor you"))

        sub.intermediate._set_values = failing
        sub.set_input_derivatives([0.01])
        with pytest.raises(FMUError, match=r"^Vehicle: doStep\(0\.0, 0\.00025\): setting its inputs at t = "
                                           r"4\.16\d+e-05 s in fmi3IntermediateUpdateCallback failed: "
                                           r"ValueError: no value for you$"):
            sub.do_step(0.0, H_SUB)
        assert len(calls) == 1  # the two later requests of the step did nothing
        sub.set_input_derivatives([0.01])
        with pytest.raises(KeyboardInterrupt):
            sub.do_step(H_SUB, H_SUB)
        sub.do_step(2 * H_SUB, H_SUB)  # no rate: nothing set, the step taken
        assert sub.get_outputs(["time"]) == pytest.approx([3 * H_SUB], rel=1e-12)
    finally:
        sub.terminate()
    assert "Exception ignored" not in capfd.readouterr().err


def test_a_failing_callback_ends_the_run_with_an_fmu_error(fmus, monkeypatch) -> None:
    def refuse(self, values) -> None:  # noqa: ANN001
        raise RuntimeError("the input buffer is gone")

    monkeypatch.setattr(FMU3Subsystem, "_set_inputs_to", refuse)
    message = (r"^Vehicle: doStep\(0\.0, 8e-05\): setting its inputs at t = 4e-05 s in fmi3IntermediateUpdateCallback "
               r"failed: RuntimeError: the input buffer is gone$")
    with pytest.raises(FMUError, match=message):
        run_scenario(case(fmus[IU], tend=0.004))

"""Vehicle FMUs that hold their rail input over a step, and ones that take its rate (issue 23).

The C vehicle built with -DHONOUR_DERIVATIVES (tests/c_vehicle/chain_vehicle.c) evaluates its
Hertz contact at every RK4 stage on the linear input z_rail + (t' - t) dz_rail/dt, the rate set by
fmi2SetRealInputDerivatives.  The same binary is packed twice: declaring canInterpolateInputs
(the master gives it the backward difference of the last two communication points,
wheelrail/host/input_derivatives.py) and not (it holds its input: rate 0).  Against the monolithic
reference of paper-fig8c (tests/reference/monolithic.py) over its from-rest transient (0.05 s):

* held, the coupling is first order with a large constant (0.255 at 8e-5 s, as the issue found);
* interpolated, it is second order (3.7e-3 at 8e-5 s, the rate extrapolated by the loop solve);
  and it can be iterated with rollback (the rate to the step-end iterate), stable and second order
  with a smaller constant (7.4e-4 at 8e-5 s);
* the Richardson estimate from one extra run at h/2 is close to the true error and the step it
  names meets the target.
"""
from __future__ import annotations

import json
import logging
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vehicle_fmu_support import C_VEHICLE_MAP, Variant, chain_vehicle_fmu, compile_chain_vehicle
from wheelrail.cli import main
from wheelrail.cosim.master import SimulationResult
from wheelrail.errors import InterfaceError
from wheelrail.host.input_derivatives import HELD, INTERPOLATED, InputRate, StepEndRate
from wheelrail.io.scenario_files import builtin, replaced
from wheelrail.run import run_scenario
from wheelrail.run.coupling_error import DEFAULT_TARGET, estimate_coupling_error, richardson, suggested_step

from reference.monolithic import paper_case, reference_run

P0 = 98100.0  #: the paper's static load (m1 + m2 + m3) g [N]
TEND = 0.05  #: [s] the from-rest transient of paper-fig8c: where the coupling error is largest, fast to run
#: Steps of the order study [s].  Held, the error is C1 h + C2 h^2 with C2 < 0 (it saturates at
#: large h: 0.255 at 8e-5 s, not 4 x 0.078 at 2e-5 s), so the observed order rises to 1 from below:
#: measured 0.90 and 0.95 here, hence 1 -0.15/+0.1.  Interpolated, the remainder is O(h^3): measured
#: 2.000 and 2.000, hence 2 +- 0.1.
STEPS = (2e-5, 1e-5, 5e-6)
HELD_ORDER = (0.85, 1.1)
INTERPOLATED_ORDER = (1.9, 2.1)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("honour")
    lib = compile_chain_vehicle(folder, honour_derivatives=True)
    return {kind: chain_vehicle_fmu(lib, folder / f"{kind}.fmu", Variant(interpolate=kind == INTERPOLATED))
            for kind in (HELD, INTERPOLATED)}


def case(fmu: Path, **changes):
    s = replaced(builtin("paper-fig8c"), vehicle_fmu=str(fmu), vehicle_fmu_map=C_VEHICLE_MAP, vehicle_fmu_P0=P0,
                 tend=TEND, backend="direct")
    return s.replace(**changes) if changes else s


def true_error(result: SimulationResult, w_static: float) -> float:
    """max |w0_bar - w0_bar_ref| over the run against the monolithic reference."""
    ref = reference_run(**{**paper_case("fig8c"), "t_end": float(result.t[-1])}, t_eval=result.t)
    return float(np.max(np.abs(result.w0[0] / w_static - ref["w_bar"])))


def orders(fmu: Path) -> tuple[list[float], list[float]]:
    errors = []
    for h in STEPS:
        s = case(fmu, step=h)
        errors.append(true_error(run_scenario(s).result, s.w_static))
    return errors, [math.log2(a / b) for a, b in zip(errors, errors[1:])]


def test_the_interpolating_fmu_is_a_valid_fmi2_fmu(fmus) -> None:
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmus[INTERPOLATED])) == []


def test_held_inputs_are_first_order_interpolated_second(fmus) -> None:
    held, p_held = orders(fmus[HELD])
    interpolated, p_interpolated = orders(fmus[INTERPOLATED])
    print(f"\nmax |w0_bar error| over {TEND} s at {STEPS} s: held {held}, orders {p_held}; "
          f"interpolated {interpolated}, orders {p_interpolated}")
    assert all(HELD_ORDER[0] < p < HELD_ORDER[1] for p in p_held), p_held
    assert all(INTERPOLATED_ORDER[0] < p < INTERPOLATED_ORDER[1] for p in p_interpolated), p_interpolated
    assert interpolated[0] < held[-1] / 50  # measured 2.3e-4 at 2e-5 s against 2.2e-2 held at 5e-6 s


def test_an_interpolating_fmu_can_be_iterated_at_second_order(fmus) -> None:
    """Step iteration with rollback over a held input is refused (unstable, test_vehicle_fmu_c.py);
    with the rate to the latest step-end iterate the converged step is implicit in the input:
    stable, second order, and within the project's 1e-3 at the default 8e-5 s (measured 9.8e-4
    over the whole 0.6 s)."""
    errors = []
    for h in (8e-5, 4e-5):
        s = case(fmus[INTERPOLATED], step=h, coupling="iterate")
        run = run_scenario(s)
        assert run.result.status == "ok" and run.notes["coupling"] == "iterate"
        errors.append(true_error(run.result, s.w_static))
    assert errors[0] < 1e-3 and INTERPOLATED_ORDER[0] < math.log2(errors[0] / errors[1]) < INTERPOLATED_ORDER[1], errors
    with pytest.raises(InterfaceError, match=r"held.fmu holds its input `z_rail` over each step"):
        run_scenario(case(fmus[HELD], coupling="iterate", tend=0.004))


@pytest.mark.parametrize("coupling", ["loop-solve", "iterate"])
def test_track_fmu_and_the_in_process_track_give_the_same_run(fmus, fmu_dir, coupling) -> None:
    """The rate reaches the vehicle FMU whatever runs the track: the studies above (in-process
    track, for time) hold for Track.fmu, bit for bit."""
    s = case(fmus[INTERPOLATED], tend=0.01, coupling=coupling)
    via_fmu = run_scenario(s, backend="fmu", fmu_dir=fmu_dir).result
    direct = run_scenario(s, backend="direct").result
    np.testing.assert_array_equal(via_fmu.P, direct.P)
    np.testing.assert_array_equal(via_fmu.w0, direct.w0)


def test_the_summary_says_how_it_takes_its_input_and_held_is_warned(fmus, caplog) -> None:
    with caplog.at_level(logging.WARNING):
        held = run_scenario(case(fmus[HELD], tend=0.004))
    warned = [r.getMessage() for r in caplog.records if "holds its rail input" in r.getMessage()]
    assert held.notes["inputs"] == HELD and len(warned) == 1
    assert "first order in `step`" in warned[0] and "--estimate-coupling-error" in warned[0]
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        interpolated = run_scenario(case(fmus[INTERPOLATED], tend=0.004))
    assert interpolated.notes["inputs"] == INTERPOLATED and not caplog.records


def test_input_rate_is_the_backward_difference_of_the_step_starts() -> None:
    rate = InputRate(2)
    assert rate.step(0.0, 0.5, [1.0, 2.0]) == ((1.0, 2.0), (0.0, 0.0))  # no earlier point: held
    saved = rate.memory()
    assert rate.step(0.5, 0.5, [2.0, 1.0]) == ((2.0, 1.0), (2.0, -2.0))
    rate.restore(saved)  # a step redone after a rollback gets the same rate
    assert rate.step(0.5, 0.5, [2.0, 1.0]) == ((2.0, 1.0), (2.0, -2.0))
    assert rate.step(1.0, 0.5, [2.5, 1.0]) == ((2.5, 1.0), (1.0, 0.0))


def test_step_end_rate_starts_each_step_from_the_end_of_the_one_before() -> None:
    """Iterate: the inputs set are the step-end iterates; every try of a step (after a rollback)
    starts from the same u(t)."""
    rate = StepEndRate(1)
    rate.start([1.0])  # u(t0)
    saved = rate.memory()
    assert rate.step(0.0, 0.5, [2.0]) == ((1.0,), (2.0,))  # first iterate of u(0.5)
    rate.restore(saved)
    assert rate.step(0.0, 0.5, [1.5]) == ((1.0,), (1.0,))  # second iterate, after the rollback
    assert rate.step(0.5, 0.5, [1.5]) == ((1.5,), (0.0,))  # accepted: the next step starts from 1.5


def test_richardson_is_exact_for_an_error_c_h_to_the_p() -> None:
    """y_h = y + C h^p at every point: the estimate is C h^p for p = 1 and 2."""
    t = np.linspace(0.0, 1.0, 9)
    exact = np.sin(t)
    for p in (1, 2):
        h, C = 0.125, 3.0
        coarse = exact[::1] + C * h ** p * np.cos(t)
        fine_t = np.linspace(0.0, 1.0, 17)
        fine = np.sin(fine_t) + C * (h / 2) ** p * np.cos(fine_t)
        assert richardson(coarse, fine, p) == pytest.approx(C * h ** p, rel=1e-12)
    # the step for a target: error C h^p scaled to SAFETY x target, tend a whole number of steps
    h_new = suggested_step(1e-4, 0.4, 1e-3, 2, 0.05)
    assert h_new <= 1e-4 * math.sqrt(0.5e-3 / 0.4) and math.isclose(0.05 / h_new, round(0.05 / h_new))


@pytest.mark.parametrize("kind, factor", [(INTERPOLATED, 1.05), (HELD, 1.5)])
def test_the_estimate_is_near_the_true_error(fmus, kind, factor) -> None:
    """At 8e-5 s the estimate is within ``factor`` of the error against the monolithic
    reference: second order, the Richardson remainder is O(h^3) (measured 1.000); held, the
    run is not yet in its asymptotic range (observed order 0.86), so p = 1 underestimates
    (measured 1.11; 1.11 to 1.21 over the whole 0.6 s at 8e-5 to 2e-5 s)."""
    run = run_scenario(case(fmus[kind]))
    est = estimate_coupling_error(run)
    true = true_error(run.result, run.scenario.w_static)
    assert est.order == (2 if kind == INTERPOLATED else 1)
    assert 1 / factor < true / est.w0_bar < factor, (true, est)
    assert est.P == pytest.approx(est.w0_bar, rel=1e-6)  # quasi-static track: w0 = alpha0 P
    assert not est.meets_target


def test_the_estimate_for_wheelrails_own_vehicle_is_second_order_and_near_the_true_error() -> None:
    """Without a vehicle FMU the converged coupling is the trapezoidal rule (order 2): at the
    default 8e-5 s the estimate is the true error within 1e-3 relative (measured 3.37e-5 both), and
    the step it names for 1e-3 is longer than the one run."""
    run = run_scenario(builtin("paper-fig8c").replace(tend=TEND, backend="direct"))
    est = estimate_coupling_error(run)
    true = true_error(run.result, run.scenario.w_static)
    assert est.order == 2 and est.meets_target and est.suggested_step > run.scenario.run.step
    assert true / est.w0_bar == pytest.approx(1.0, abs=1e-3), (true, est)


@pytest.mark.parametrize("kind, target", [(INTERPOLATED, 1e-3), (HELD, 2e-2)])
def test_the_suggested_step_meets_the_target(fmus, kind, target) -> None:
    """The project's 1e-3 with interpolated inputs (suggested ~3e-5 s); a looser 2e-2 held (its
    1e-3 needs ~1.7e-7 s: test_the_suggested_step_meets_1e_3_held, slow)."""
    est = estimate_coupling_error(run_scenario(case(fmus[kind])), target)
    s = case(fmus[kind], step=est.suggested_step)
    assert true_error(run_scenario(s).result, s.w_static) < target


@pytest.mark.slow
def test_the_suggested_step_meets_1e_3_held(fmus) -> None:
    est = estimate_coupling_error(run_scenario(case(fmus[HELD])))
    s = case(fmus[HELD], step=est.suggested_step)
    assert true_error(run_scenario(s).result, s.w_static) < 1e-3


def test_the_cli_reports_the_estimate_and_warns_once(fmus, tmp_path) -> None:
    toml = tmp_path / "held.toml"
    toml.write_text(f'scenario = "paper-fig8c"\nvehicle_fmu = "{fmus[HELD]}"\nvehicle_fmu_P0 = {P0}\ntend = 0.01\n'
                    'backend = "direct"\n[vehicle_fmu_map]\nP = {name = "F_rail", sign = -1}\n'
                    'u_rail = {name = "z_rail", sign = -1}\n')
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "wheelrail.cli", "run", str(toml), "--out", str(out), "--no-plot",
                           "--estimate-coupling-error", "0.02"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    warnings = [line for line in proc.stderr.splitlines() if "holds its rail input" in line]
    assert len(warnings) == 1, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    est = summary["coupling_error"]
    assert summary["vehicle_fmu"]["inputs"] == HELD and est["order"] == 1 and est["target"] == 0.02
    assert est["half_step"] == 4e-5 and 0 < est["suggested_step"] < 8e-5 and est["meets_target"] is False
    line = next(line for line in proc.stdout.splitlines() if line.startswith("coupling error"))
    assert f"use step = {est['suggested_step']:.3g} s" in line and f"w0_bar {est['w0_bar']:.3g}" in line


def test_the_flag_without_a_target_uses_the_accuracy_target(tmp_path, capsys) -> None:
    """`--estimate-coupling-error` alone: the project's 1e-3 (wheelrail's own vehicle, order 2)."""
    out = tmp_path / "out"
    code = main(["run", "paper-fig8c", "--backend", "direct", "--tend", "0.004", "--out", str(out), "--no-plot",
                 "--estimate-coupling-error"])
    assert code == 0
    est = json.loads((out / "summary.json").read_text())["coupling_error"]
    assert est["target"] == DEFAULT_TARGET == 1e-3 and est["order"] == 2 and est["meets_target"] is True
    assert "target 0.001: meets it" in capsys.readouterr().out

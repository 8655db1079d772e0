"""A vehicle FMU written in C, not with pythonfmu, coupled with Track.fmu (issue 15).

tests/c_vehicle/chain_vehicle.c is the paper's damped 3-mass chain (Table 1) on a Hertz contact
(C_H = 98.92e9 N/m^1.5), a small fmi2Functions implementation compiled here with the system C
compiler (skipped without one).  Its variables are named and signed differently from wheelrail's
(heights up positive, the force on the rail up positive and in kN: [vehicle_fmu_map] in
tests/vehicle_fmu_support.py).  Its own scheme: the input is held over the step and so is the
contact force computed from the state at the step start and the input just set; between steps
the force follows the input set (direct feedthrough, declared).

* Convergence to paper-fig8c (the independent monolithic solve of tests/reference/monolithic.py)
  as the communication step is refined: first order, because the force is held over a step
  (lag h/2); within 1e-3 in w0_bar at h = 1e-5 s.
* The master knows its input semantics: iterating steps with rollback over it is refused in
  one line (and shown to be unstable when its semantics are declared falsely).
* FMUs that do not fit are refused before any run, naming the variable.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vehicle_fmu_support import C_VEHICLE_MAP, Variant, chain_vehicle_fmu, compile_chain_vehicle
from wheelrail.cli import main
from wheelrail.errors import InterfaceError, ScenarioError, SimulationError
from wheelrail.host.foreign_vehicle import P0_FROM_FMU, P0_FROM_KEY
from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import builtin, replaced

from reference.monolithic import paper_case, reference_run

#: The paper's static load (m1 + m2 + m3) g [N]: the normalisation of paper-fig8c.
P0 = 98100.0
#: Communication steps of the convergence study [s]; the last is the step at which the issue's
#: 1e-3 must hold (measured 8.6e-4: the error is ~86 h per second of step, first order).
STEPS = (4e-5, 2e-5, 1e-5)
TOLERANCE = 1e-3
#: First order expected (force held over the step): each halving must give a ratio in 2 +- 10 %.
ORDER_RANGE = (0.9, 1.1)


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> Path:
    return compile_chain_vehicle(tmp_path_factory.mktemp("c_vehicle"))


@pytest.fixture(scope="module")
def c_fmu(library, tmp_path_factory) -> Path:
    return chain_vehicle_fmu(library, tmp_path_factory.mktemp("their") / "Their.fmu")


def fig8c(fmu: Path, **changes):
    """paper-fig8c with the C vehicle FMU (from rest: P0 from the key)."""
    s = replaced(builtin("paper-fig8c"), vehicle_fmu=str(fmu), vehicle_fmu_map=C_VEHICLE_MAP, vehicle_fmu_P0=P0)
    return replaced(s, **changes) if changes else s  # a changed vehicle_fmu: checked by the I/O layer


def test_the_c_fmu_is_a_valid_fmi2_fmu(c_fmu) -> None:
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(c_fmu)) == []


def test_track_fmu_and_the_in_process_track_give_the_same_run(c_fmu, fmu_dir) -> None:
    """The C vehicle against Track.fmu equals it against the in-process track bit for bit, so
    the convergence study below (in-process track, for time) holds for Track.fmu."""
    s = fig8c(c_fmu, tend=0.6)
    via_fmu = run_scenario(s, backend="fmu", fmu_dir=fmu_dir).result
    direct = run_scenario(s, backend="direct").result
    np.testing.assert_array_equal(via_fmu.w0, direct.w0)
    np.testing.assert_array_equal(via_fmu.P, direct.P)


def test_converges_to_paper_fig8c_at_first_order(c_fmu) -> None:
    errors = []
    for h in STEPS:
        s = fig8c(c_fmu, step=h)
        r = run_scenario(s, backend="direct").result
        ref = reference_run(**paper_case("fig8c"), t_eval=r.t)
        errors.append(float(np.max(np.abs(r.w0 / s.w_static - ref["w_bar"]))))
        assert np.all(r.P[0, 1:] > 0)  # paper-fig8c stays in contact (P = 0 only at the start, from rest)
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    print("\nC vehicle FMU vs paper-fig8c (monolithic), max |w0_bar error| over 0.6 s:")
    for h, e in zip(STEPS, errors):
        print(f"  h = {h:.0e} s: {e:.3e}")
    print("  observed orders:", ", ".join(f"{p:.3f}" for p in orders))
    assert errors[-1] < TOLERANCE, errors
    assert all(ORDER_RANGE[0] < p < ORDER_RANGE[1] for p in orders), orders


def test_wheelrail_run_couples_it_with_track_fmu(c_fmu, fmu_dir, tmp_path) -> None:
    """`wheelrail run` of a scenario file naming the FMU relative to itself."""
    folder = tmp_path / "case"
    folder.mkdir()
    (folder / "Their.fmu").write_bytes(c_fmu.read_bytes())
    (folder / "their.toml").write_text(
        'scenario = "paper-fig8c"\nvehicle_fmu = "Their.fmu"\nvehicle_fmu_P0 = 98100.0\nm = [1.0, 2.0, 3.0]\n'
        '[vehicle_fmu_map]\nP = {name = "F_rail", sign = -1}\nu_rail = {name = "z_rail", sign = -1}\n'
        'outputs = [{name = "z_wheel", sign = -1}, {name = "z_bogie", sign = -1}, {name = "z_body", sign = -1}]\n')
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "wheelrail.cli", "run", str(folder / "their.toml"), "--out", str(out),
                           "--fmu-dir", str(fmu_dir), "--no-plot"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "Their.fmu replaces the vehicle: scenario keys m are ignored" in proc.stderr  # m was set: warned
    summary = json.loads((out / "summary.json").read_text())
    assert summary["P0"] == P0 and summary["vehicle_fmu"]["P0_source"] == P0_FROM_KEY
    assert summary["vehicle_fmu"]["coupling"] == "loop-solve" and "m" in summary["vehicle_fmu"]["ignored_keys"]
    direct = run_scenario(fig8c(c_fmu), backend="direct").result
    assert summary["w0_bar_max"] == pytest.approx(float(np.max(direct.w0)) / fig8c(c_fmu).w_static, rel=1e-12)
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[:5] == ["t", "w0", "w1", "w2", "w3"]


def test_P0_from_the_fmu_on_a_rigid_rail(c_fmu) -> None:
    s = replaced(builtin("paper-fig8c"), vehicle_fmu=str(c_fmu), vehicle_fmu_map=C_VEHICLE_MAP,
                 vehicle_fmu_parameters={"start_static": 1, "m_body": 5875.0}, tend=0.004)
    assert math.isnan(s.P0)
    out = run_scenario(s, backend="direct")
    assert out.scenario.P0 == pytest.approx((1125.0 + 2000.0 + 5875.0) * 9.81, rel=1e-12)
    assert out.notes["P0_source"] == P0_FROM_FMU
    # started in equilibrium on the rail: the force stays at P0 (to the RK4 round-off)
    assert np.max(np.abs(out.result.P / out.scenario.P0 - 1.0)) < 1e-9
    with pytest.raises(InterfaceError, match=r"vehicle_fmu_P0"):  # from rest its force is 0
        run_scenario(s.replace(vehicle_fmu_parameters={}), backend="direct")


def test_iterate_is_refused_in_one_line(c_fmu, capsys, tmp_path) -> None:
    with pytest.raises(InterfaceError, match=r"Their.fmu holds its input `z_rail` over each step.*use --coupling "
                                             r"loop-solve$"):
        run_scenario(fig8c(c_fmu, coupling="iterate", tend=0.004), backend="direct")
    toml = tmp_path / "s.toml"
    toml.write_text(f'scenario = "paper-fig8c"\nvehicle_fmu = "{c_fmu}"\nvehicle_fmu_P0 = 98100.0\n'
                    '[vehicle_fmu_map]\nP = {name = "F_rail", sign = -1}\nu_rail = {name = "z_rail", sign = -1}\n')
    code = main(["run", str(toml), "--coupling", "iterate", "--backend", "direct", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "use --coupling loop-solve" in err, err


def test_iterating_steps_over_a_held_input_is_unstable(c_fmu) -> None:
    """Why iterate is refused: declared falsely as "step-end", the C FMU under step iteration
    converges every step, yet the run chatters (fmi.md: negative damping of order k_H h)."""
    s = fig8c(c_fmu, tend=0.1, step=1e-4)
    good = run_scenario(s, backend="direct").result
    lie = s.replace(coupling="iterate", vehicle_fmu_map={**C_VEHICLE_MAP, "input_semantics": "step-end"})
    bad = run_scenario(lie, backend="direct").result
    assert bad.status == "ok"  # every step converged ...
    assert good.P[0, 1:].min() > 0 and good.P.max() < 1.6 * P0
    assert bad.P.max() > 2.5 * P0 and np.mean(bad.P[0, 1:] <= 0) > 0.2  # ... and the wheel bounces (measured 3.7, 0.40)


# -- FMUs that do not fit ---------------------------------------------------------------------
@pytest.mark.parametrize("variant, vmap, coupling, message", [
    (Variant(force_unit="kg"), C_VEHICLE_MAP, "loop-solve",
     r"`F_rail` \(\[vehicle_fmu_map\] P\) has unit 'kg', not convertible to 'N'"),
    (Variant(rail_unit="s"), C_VEHICLE_MAP, "loop-solve", r"`z_rail` .* has unit 's', not convertible to 'm'"),
    (Variant(), {**C_VEHICLE_MAP, "P": "F_wheel_rail"}, "loop-solve",
     r"has no output `F_wheel_rail` \(\[vehicle_fmu_map\] P\)"),
    (Variant(), {**C_VEHICLE_MAP, "outputs": ["z_axle"]}, "loop-solve", r"has no output `z_axle`"),
    (Variant(), {k: v for k, v in C_VEHICLE_MAP.items() if k != "u_rail"}, "loop-solve",
     r"has no input `u_rail` \(\[vehicle_fmu_map\] u_rail\)"),
    (Variant(), {**C_VEHICLE_MAP, "u_rail": "F_rail", "P": "z_rail"}, "loop-solve", r"`z_rail` .* must be an output"),
    (Variant(feedthrough=False, state=False), C_VEHICLE_MAP, "loop-solve",
     r"`F_rail` \(P\) does not depend directly on `z_rail` \(u_rail\).* and it has no state save"),
    (Variant(feedthrough=False), C_VEHICLE_MAP, "loop-solve", r"`F_rail` \(P\) does not depend directly on `z_rail`"),
    (Variant(state=False), C_VEHICLE_MAP, "iterate", r"Their.fmu has no state save \(canGetAndSetFMUstate\): "
                                                    r"use --coupling loop-solve$"),
])
def test_fmus_that_do_not_fit_are_refused(library, tmp_path, variant, vmap, coupling, message) -> None:
    fmu = chain_vehicle_fmu(library, tmp_path / "Their.fmu", variant)
    s = replaced(builtin("paper-fig8c"), vehicle_fmu=str(fmu), vehicle_fmu_map=vmap, vehicle_fmu_P0=P0,
                 coupling=coupling, tend=0.004)
    with pytest.raises(InterfaceError, match=message) as info:
        run_scenario(s, backend="direct")
    assert "\n" not in str(info.value)


def test_bad_start_values_and_maps_are_refused(c_fmu) -> None:
    with pytest.raises(InterfaceError, match=r"has no parameter `m_axle`, which \[vehicle_fmu_parameters\] sets"):
        run_scenario(fig8c(c_fmu, vehicle_fmu_parameters={"m_axle": 1.0}, tend=0.004), backend="direct")
    with pytest.raises(InterfaceError, match=r"parameter `start_static` is Integer; .* gives 0.5"):
        run_scenario(fig8c(c_fmu, vehicle_fmu_parameters={"start_static": 0.5}, tend=0.004), backend="direct")
    for vmap, text in (({"P": {"name": "F", "sign": 2}}, r"`P` sign must be 1 or -1, got 2"),
                       ({"Q": "x"}, r"unknown entry `Q`"), ({"P": ["a", "b"]}, r"2 contact force\(s\)"),
                       ({"P": ["a", "b"], "u_rail": ["c", "d"]}, r"`positions` is required for 2 contacts")):
        with pytest.raises(ScenarioError, match=text) as info:
            fig8c(c_fmu, vehicle_fmu_map=vmap)
        assert info.value.key == "vehicle_fmu_map"
    with pytest.raises(ScenarioError, match=r"`vehicle_fmu` must name an existing .fmu file"):
        fig8c(c_fmu, vehicle_fmu=str(c_fmu.with_name("missing.fmu")))


def test_a_convertible_unit_gives_the_same_run(c_fmu, tmp_path) -> None:
    """A build of the C vehicle that takes z_rail in mm, declared so (BaseUnit m, factor 0.001):
    converted, it gives the run of the metre build, to the round-off of the factor."""
    mm_fmu = chain_vehicle_fmu(compile_chain_vehicle(tmp_path, rail_in_mm=True), tmp_path / "Their.fmu",
                               Variant(rail_unit="mm"))
    m = run_scenario(fig8c(c_fmu, tend=0.1), backend="direct").result
    mm = run_scenario(fig8c(mm_fmu, tend=0.1), backend="direct").result
    assert np.max(np.abs(mm.P - m.P)) / P0 < 1e-9
    assert np.max(np.abs(mm.w0 - m.w0)) < 1e-9 * np.max(m.w0)


def test_no_feedthrough_and_no_state_gets_a_warned_explicit_coupling(c_fmu, tmp_path) -> None:
    """A build whose force between steps ignores the input just set, declaring no feedthrough
    and no state save: refused by default (above); with explicit = true in its map, coupled by
    one exchange per step, warned in the result.  On the dynamic track (a weak loop) that
    converges at first order to the loop solve of the feedthrough build (measured differences
    0.157 and 0.067 P0 at 2e-5 and 1e-5 s over 0.05 s); on the quasi-static Hertz loop (gain ~70)
    it chatters at every step and is refused as unstable."""
    fmu = chain_vehicle_fmu(compile_chain_vehicle(tmp_path, feedthrough=False), tmp_path / "Their.fmu",
                            Variant(feedthrough=False, state=False))
    explicit = {**C_VEHICLE_MAP, "explicit": True}
    base = replaced(builtin("paper-fig8c-dynamic"), vehicle_fmu=str(fmu), vehicle_fmu_map=explicit, vehicle_fmu_P0=P0,
                    tend=0.05)
    differences = []
    for h in (2e-5, 1e-5):
        run = run_scenario(base.replace(step=h), backend="direct")
        assert run.result.status == "warning" and "explicit first-order coupling" in run.result.message
        assert run.notes["coupling"].startswith("explicit")
        loop = run_scenario(replaced(base, step=h, vehicle_fmu=str(c_fmu), vehicle_fmu_map=C_VEHICLE_MAP),
                            backend="direct").result
        differences.append(float(np.max(np.abs(run.result.P - loop.P))) / P0)
    assert differences[1] < 0.1 and differences[0] / differences[1] > 1.6, differences
    with pytest.raises(SimulationError, match=r"Their.fmu: the explicit first-order coupling is unstable"):
        run_scenario(base.replace(track_model="quasi-static", tend=0.01), backend="direct")

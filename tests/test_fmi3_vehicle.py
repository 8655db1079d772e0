"""An FMI 3.0 vehicle FMU written in C, not by wheelrail, coupled with wheelrail's FMI 2.0
Track.fmu (issue 23, "Bring your own FMI 3.0 vehicle").

tests/c_vehicle3/wheel_chains3.c is n_wheels independent copies of the paper's damped 3-mass
chain (Table 1) on Hertz contacts (C_H = 98.92e9 N/m^1.5), written fresh against its own FMI 3.0
header: other names than wheelrail's and than the FMI 2.0 C vehicle's (tests/c_vehicle), heights
up positive, the force on the rail up positive in kN, and arrays: the rail heights in, the forces
out, one element per wheel (n_wheels a structural parameter).  Its scheme is the FMI 2.0 C
vehicle's: the input and the contact force from the step start held over the step (first
order, lag h/2), the force between steps following the input set (feedthrough, declared).

Tolerances (as tests/test_vehicle_fmu_c.py reasons them): against the independent monolithic
solve of paper-fig8c the error is first order, ~86 h per second of step, so within 1e-3 in w0_bar
at h = 1e-5 s, each halving of h halving it (ratio 2 +- 10 %).  The same scheme as the FMI 2.0 C
vehicle, so the two give the same run to the round-off (1e-12 relative).  Two wheels: against the
built-in two-wheel-fig8c (its own implicit vehicle, second order) at the same step, the difference
is this vehicle's first-order error, within 1e-3 in w0_bar at 1e-5 s (measured 7.4e-4).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from fmi3_vehicle_support import Variant, compile_wheel_chains, vehicle_map, wheel_chains_fmu
from vehicle_fmu_support import C_VEHICLE_MAP, chain_vehicle_fmu, compile_chain_vehicle
from wheelrail.errors import InterfaceError
from wheelrail.host.foreign_vehicle import P0_FROM_FMU
from wheelrail.io.scenario_files import builtin, replaced
from wheelrail.run import run_scenario

from reference.monolithic import paper_case, reference_run

P0 = 98100.0  # N: (1125 + 2000 + 6875) kg x 9.81, the paper's static wheel load
STEPS = (2e-5, 1e-5)  # communication steps of the convergence study [s]
TOLERANCE = 1e-3  # in w0_bar at the finest step (issue 15's, for the FMI 2.0 C vehicle)
ORDER_RANGE = (0.9, 1.1)  # first order: each halving gives a ratio 2 +- 10 %


@pytest.fixture(scope="module")
def fmu3(tmp_path_factory):
    """FMI 3.0 vehicle FMUs by number of wheels (compiled once each)."""
    built = {}

    def make(n_wheels: int = 1, variant: Variant = Variant()):
        if (n_wheels, variant) not in built:
            folder = tmp_path_factory.mktemp(f"wheel_chains3_{n_wheels}")
            lib = compile_wheel_chains(folder, n_wheels)
            built[n_wheels, variant] = wheel_chains_fmu(lib, folder / "Their3.fmu", n_wheels, variant)
        return built[n_wheels, variant]

    return make


def fig8c(fmu, n_wheels: int = 1, **changes):
    """paper-fig8c (two-wheel-fig8c for 2) with the FMI 3.0 vehicle (from rest: P0 from the key)."""
    base = builtin("paper-fig8c" if n_wheels == 1 else "two-wheel-fig8c").replace(x_obs=[])
    s = replaced(base, vehicle_fmu=str(fmu), vehicle_fmu_map=vehicle_map(n_wheels), vehicle_fmu_P0=P0, vehicle_file="")
    return s.replace(**changes) if changes else s


@pytest.mark.parametrize("n_wheels", [1, 2])
def test_it_is_a_valid_fmi3_fmu(fmu3, n_wheels) -> None:
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu3(n_wheels))) == []


def test_track_fmu_and_the_in_process_track_give_the_same_run(fmu3, fmu_dir) -> None:
    """The FMI 3.0 vehicle against the FMI 2.0 Track.fmu (Python FMUs) equals it against the
    in-process track bit for bit, so the studies below (in-process track, for time) hold for it."""
    s = fig8c(fmu3(), tend=0.1)
    via_fmu = run_scenario(s, backend="fmu", fmu_dir=fmu_dir).result
    direct = run_scenario(s, backend="direct").result
    np.testing.assert_array_equal(via_fmu.w0, direct.w0)
    np.testing.assert_array_equal(via_fmu.P, direct.P)


def test_it_gives_the_run_of_the_fmi2_c_vehicle(fmu3, tmp_path) -> None:
    """The same scheme as the FMI 2.0 C vehicle, written independently: the same run to round-off."""
    fmi2 = chain_vehicle_fmu(compile_chain_vehicle(tmp_path), tmp_path / "Their2.fmu")
    s = fig8c(fmu3(), tend=0.2)
    three = run_scenario(s, backend="direct").result
    two = run_scenario(replaced(s, vehicle_fmu=str(fmi2), vehicle_fmu_map=C_VEHICLE_MAP), backend="direct").result
    assert np.max(np.abs(three.P - two.P)) <= 1e-12 * P0
    assert np.max(np.abs(three.w0 - two.w0)) <= 1e-12 * np.max(np.abs(two.w0))
    np.testing.assert_allclose(three.w, two.w, rtol=0, atol=1e-12 * np.max(np.abs(two.w)))


def test_one_contact_converges_to_paper_fig8c_at_first_order(fmu3) -> None:
    errors = []
    for h in STEPS:
        s = fig8c(fmu3(), step=h)
        r = run_scenario(s, backend="direct").result
        ref = reference_run(**paper_case("fig8c"), t_eval=r.t)
        errors.append(float(np.max(np.abs(r.w0[0] / s.w_static - ref["w_bar"]))))
    order = math.log2(errors[0] / errors[1])
    print(f"\nFMI 3.0 C vehicle vs paper-fig8c (monolithic): {errors}, order {order:.3f}")
    assert errors[-1] < TOLERANCE, errors
    assert ORDER_RANGE[0] < order < ORDER_RANGE[1], order


def test_two_contacts_match_two_wheel_fig8c(fmu3) -> None:
    """Two wheels through arrays of size 2 against the built-in two-wheel-fig8c (the same two
    chains, wheelrail's vehicle) at 1e-5 s."""
    h = 1e-5
    s = fig8c(fmu3(2), 2, step=h)
    assert s.n_contacts == 2 and s.trailing == (0.0, 2.5)
    theirs = run_scenario(s, backend="direct").result
    own = builtin("two-wheel-fig8c").replace(x_obs=[], step=h)
    ours = run_scenario(own, backend="direct").result
    error = float(np.max(np.abs(theirs.w0 - ours.w0))) / own.w_static
    print(f"\nFMI 3.0 C vehicle (2 wheels) vs two-wheel-fig8c at h = {h:g} s: {error:.3e} in w0_bar")
    assert error < TOLERANCE
    assert np.all(theirs.P[:, 1:] > 0)  # in contact throughout (P = 0 only at the start, from rest)


def test_a_map_of_the_elements_equals_the_map_of_the_arrays(fmu3) -> None:
    """"P[i]" = "wheel_force[i]" entries read the arrays as `P = "wheel_force"` does."""
    s = fig8c(fmu3(2), 2, tend=0.05)
    arrays = run_scenario(s, backend="direct").result
    elements = run_scenario(s.replace(vehicle_fmu_map=vehicle_map(2, elements=True)), backend="direct").result
    np.testing.assert_array_equal(arrays.P, elements.P)
    np.testing.assert_array_equal(arrays.w, elements.w)


def test_two_contacts_with_track_fmu(fmu3, tmp_path) -> None:
    """The two-wheel FMI 3.0 vehicle against the two-contact FMI 2.0 Track.fmu (the cache's):
    the run of the in-process track, bit for bit."""
    s = fig8c(fmu3(2), 2, tend=0.02)
    via_fmu = run_scenario(s, backend="fmu").result
    direct = run_scenario(s, backend="direct").result
    np.testing.assert_array_equal(via_fmu.P, direct.P)


def test_P0_from_the_fmu_through_a_boolean_start_value(fmu3) -> None:
    s = replaced(builtin("paper-fig8c"), vehicle_fmu=str(fmu3()), vehicle_fmu_map=vehicle_map(),
                 vehicle_fmu_parameters={"start_static": True, "m_body": 5875.0}, tend=0.004)
    out = run_scenario(s, backend="direct")
    assert out.scenario.P0 == pytest.approx((1125.0 + 2000.0 + 5875.0) * 9.81, rel=1e-12)
    assert out.notes["P0_source"] == P0_FROM_FMU
    assert np.max(np.abs(out.result.P / out.scenario.P0 - 1.0)) < 1e-9  # in equilibrium on the rail


def test_iterate_is_refused_in_one_line(fmu3) -> None:
    with pytest.raises(InterfaceError, match=r"Their3.fmu holds its input `rail_height` over each step.*use "
                                             r"--coupling loop-solve$"):
        run_scenario(fig8c(fmu3(), coupling="iterate", tend=0.004), backend="direct")


# -- maps and FMUs that do not fit --------------------------------------------------------------
@pytest.mark.parametrize("n_wheels, vmap, variant, message", [
    (2, vehicle_map(1), Variant(), r"`wheel_force` is an array of 2 elements; name one of them"),
    (1, vehicle_map(2), Variant(), r"`wheel_force\[2\]`: the array `wheel_force` has 1 element\(s\), numbered "
                                   r"from 1 \(\[vehicle_fmu_map\] P\[2\]; 2 contact\(s\)\)"),
    (2, {**vehicle_map(2, elements=True), "P[2]": {"name": "wheel_force[1]", "sign": -1},
         "P[1]": {"name": "wheel_force[2]", "sign": -1}}, Variant(), None),
    (1, {**vehicle_map(1), "outputs": ["body_height[3]"]}, Variant(),
     r"`body_height\[3\]`: the array `body_height` has 1 element\(s\), numbered from 1 \(\[vehicle_fmu_map\] "
     r"outputs\[1\]\)"),
    (1, {**vehicle_map(1), "outputs": ["axle_height[1]"]}, Variant(), r"has no output `axle_height\[1\]`"),
    (1, vehicle_map(1), Variant(force_unit="kg"), r"`wheel_force` \(\[vehicle_fmu_map\] P\) has unit 'kg', not "
                                                  r"convertible to 'N'"),
    (1, {**vehicle_map(1), "u_rail": "wheel_force", "P": "rail_height"}, Variant(),
     r"`rail_height` .* must be an output"),
])
def test_maps_that_do_not_fit_are_refused_in_one_line(fmu3, n_wheels, vmap, variant, message) -> None:
    s = replaced(builtin("paper-fig8c"), vehicle_fmu=str(fmu3(n_wheels, variant)), vehicle_fmu_map=vmap,
                 vehicle_fmu_P0=P0, tend=0.002)
    if message is None:  # the element-by-element map of the right size runs
        assert run_scenario(s, backend="direct").result.status == "ok"
        return
    with pytest.raises(InterfaceError, match=message) as info:
        run_scenario(s, backend="direct")
    assert "\n" not in str(info.value)


def test_wheelrail_run_reads_the_map_with_arrays_from_a_toml(fmu3, tmp_path) -> None:
    """`wheelrail run` of a scenario file naming the two-wheel FMI 3.0 vehicle relative to itself,
    its map naming the arrays: the run of the same scenario built in Python."""
    import json

    from wheelrail.cli import main

    folder = tmp_path / "case"
    folder.mkdir()
    (folder / "Their3.fmu").write_bytes(fmu3(2).read_bytes())
    (folder / "their3.toml").write_text(
        'scenario = "two-wheel-fig8c"\nvehicle_file = ""\nx_obs = []\ntend = 0.02\nvehicle_fmu = "Their3.fmu"\n'
        'vehicle_fmu_P0 = 98100.0\n[vehicle_fmu_map]\npositions = [0.0, 2.5]\n'
        'P = {name = "wheel_force", sign = -1}\nu_rail = {name = "rail_height", sign = -1}\n'
        'outputs = [{name = "wheel_height[2]", sign = -1}]\n')
    out = tmp_path / "out"
    assert main(["run", str(folder / "their3.toml"), "--backend", "direct", "--out", str(out), "--no-plot"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["vehicle_fmu"]["variables"]["P[2]"] == "wheel_force[2]"
    s = fig8c(fmu3(2), 2, tend=0.02, vehicle_fmu_map={**vehicle_map(2), "outputs": [
        {"name": "wheel_height[2]", "sign": -1}]})
    direct = run_scenario(s, backend="direct").result
    assert summary["P_max"] == pytest.approx(float(np.max(direct.P)), rel=1e-12)

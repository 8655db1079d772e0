"""Vehicle files (wheelrail.vehicle_file), the external load of vehicle_model.load, and the
scenario key vehicle_file in the direct backend."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wheelrail.cosim.component import InputMode
from vehicle_model.vehicle import VehicleSetup
from wheelrail.cosim.direct import vehicle_component as make_vehicle_component
from vehicle_model.linear import LinearVehicle, chain_vehicle, gravity_loads
from vehicle_model.load import ExtraLoad
from vehicle_model.newmark import NewmarkStepper, initial_state
from vehicle_model.params import ChainParams, ContactParams, Gravity, InitialState
from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import builtin, load_toml, replaced
from wheelrail.io.scenario_files import load_vehicle_toml
from wheelrail.model.vehicle_file import spec_from_dict

from conftest import RESILIENT_WHEEL_TOML

TWO_DOF = {"dofs": ["body", "wheel"], "wheel": 2, "M": [1000.0, 100.0],
           "K": [[1e6, -1e6], [-1e6, 1e6]], "C": [[1e3, -1e3], [-1e3, 1e3]]}


def test_example_loads_with_the_documented_values():
    spec = load_vehicle_toml(RESILIENT_WHEEL_TOML)
    assert spec.dofs == ("body", "bogie", "axle", "tyre")
    assert spec.wheel == 3 and spec.body == 0  # 0-based; the file says "tyre" and "body"
    vehicle = spec.linear_vehicle()
    np.testing.assert_allclose(vehicle.G, np.diag(vehicle.M) * 9.81, rtol=1e-15)
    assert vehicle.total_load == pytest.approx(98.1e3, rel=1e-12)  # the paper's P0 per wheel
    # a free chain: one rigid-body mode, and the tyre on the rubber spring near 200 Hz
    lam = np.sort(np.linalg.eigvals(np.linalg.solve(vehicle.M, vehicle.K)).real)
    assert abs(lam[0]) < 1e-6 and 180 < np.sqrt(lam[-1]) / (2 * np.pi) < 220
    # shipped examples are found by bare name
    assert load_vehicle_toml("resilient_wheel_vehicle.toml") == spec


def test_wheel_by_one_based_index_or_name():
    assert spec_from_dict(TWO_DOF).wheel == 1
    assert spec_from_dict({**TWO_DOF, "wheel": "wheel"}).wheel == 1
    assert spec_from_dict({**TWO_DOF, "wheel": 1}).wheel == 0


def test_static_loads_explicit_or_from_gravity():
    each = spec_from_dict({**TWO_DOF, "gravity": "each", "g": 10.0}).static_loads()
    np.testing.assert_array_equal(each, [10e3, 1e3])
    wheel = spec_from_dict({**TWO_DOF, "gravity": "wheel", "g": 10.0}).static_loads()
    np.testing.assert_array_equal(wheel, [0.0, 11e3])
    np.testing.assert_array_equal(spec_from_dict({**TWO_DOF, "G": [1.0, 2.0]}).static_loads(), [1.0, 2.0])


def test_general_vehicle_reproduces_the_chain():
    chain = chain_vehicle(ChainParams(gravity="each"))
    spec = spec_from_dict({"dofs": ["w", "b", "c"], "wheel": 1, "M": chain.M.tolist(), "K": chain.K.tolist(),
                           "C": chain.C.tolist(), "gravity": "each", "g": 9.81})
    np.testing.assert_array_equal(spec.linear_vehicle().G, chain.G)


@pytest.mark.parametrize(
    "change, key",
    [
        ({"wheel": 0}, "`wheel`"),
        ({"wheel": 3}, "`wheel`"),
        ({"wheel": "axle"}, "`wheel`"),
        ({"body": 9}, "`body`"),
        ({"M": [[1.0, 0.0]]}, "`M`"),
        ({"M": [1.0, -1.0]}, "`M`"),
        ({"K": [[1.0, 2.0], [0.0, 1.0]]}, "`K`"),
        ({"C": [[-1.0, 0.0], [0.0, 0.0]]}, "`C`"),
        ({"G": [1.0]}, "`G`"),
        ({"G": [1.0, 2.0], "gravity": "each"}, "`G`"),
        ({"gravity": "moon"}, "`gravity`"),
        ({"g": -1.0}, "`g`"),
        ({"colour": "red"}, "`colour`"),
        ({"contact": {"law": "glue"}}, "`contact`"),
        ({"contact": {"C_H": 1.0, "mu": 0.3}}, "`contact.mu`"),
        ({"dofs": ["a", "a"]}, "`dofs`"),
        ({"format": 2}, "`format`"),
    ],
)
def test_bad_values_name_the_key(change, key):
    with pytest.raises(ValueError) as err:
        spec_from_dict({**TWO_DOF, **change})
    message = str(err.value)
    assert key in message and "\n" not in message


def test_missing_key_and_file_errors_name_the_file(tmp_path):
    path = tmp_path / "v.toml"
    path.write_text('dofs = ["a"]\nwheel = 1\nM = [1.0]\nK = [[0.0]]\n')
    with pytest.raises(ValueError, match=r"^vehicle file v.toml: missing key `C`$"):
        load_vehicle_toml(path)
    with pytest.raises(ValueError, match="does not exist"):
        load_vehicle_toml(tmp_path / "none.toml")


# -- the external load -------------------------------------------------------------------
def _run(setup: VehicleSetup, u: float, steps: int, h: float = 1e-4) -> np.ndarray:
    comp = make_vehicle_component(setup, InputMode.STEP_END)
    comp.set_input(u)
    comp.start()
    for k in range(steps):
        comp.do_step(k * h, h)
    return comp.current().X


@pytest.mark.parametrize("initial", ["rest", "static"])
def test_zero_external_load_is_bit_identical(initial):
    vehicle, contact = chain_vehicle(ChainParams()), ContactParams()
    plain = _run(VehicleSetup(vehicle, contact, initial), -1e-4, 200)
    loaded = _run(VehicleSetup(vehicle, contact, initial, ExtraLoad(2, lambda t: 0.0)), -1e-4, 200)
    np.testing.assert_array_equal(plain, loaded)


@pytest.mark.parametrize("initial", ["rest", "static"])
def test_constant_external_load_equals_a_static_load(initial):
    vehicle, contact = chain_vehicle(ChainParams()), ContactParams()
    G = vehicle.G.copy()
    G[2] += 20e3
    heavier = LinearVehicle(vehicle.M, vehicle.C, vehicle.K, G, 0)
    expected = _run(VehicleSetup(heavier, contact, initial), 0.0, 300)
    got = _run(VehicleSetup(vehicle, contact, initial, ExtraLoad(2, lambda t: 20e3)), 0.0, 300)
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12 * np.abs(expected).max())


def test_static_start_carries_the_external_load():
    vehicle, contact = chain_vehicle(ChainParams()), ContactParams(law="linear")
    setup = VehicleSetup(vehicle, contact, InitialState.STATIC, ExtraLoad(2, lambda t: 5e3))
    comp = make_vehicle_component(setup)
    assert comp.outputs()["P"] == pytest.approx(vehicle.total_load + 5e3, rel=1e-12)


def test_external_load_is_checked():
    vehicle = chain_vehicle(ChainParams())
    with pytest.raises(ValueError, match="`dof`"):
        NewmarkStepper(vehicle, ContactParams(), ExtraLoad(3, lambda t: 0.0))
    with pytest.raises(ValueError, match="`dof`"):
        ExtraLoad(-1, lambda t: 0.0)
    stepper = NewmarkStepper(vehicle, ContactParams(), ExtraLoad(2, lambda t: float("nan")))
    with pytest.raises(ValueError, match="finite"):
        stepper.advance(initial_state(vehicle, ContactParams(), InitialState.REST), 0.0, 1e-4, 1e-4)


def test_gravity_loads_of_a_lumped_mass_matrix():
    M = np.diag([1.0, 2.0])
    np.testing.assert_array_equal(gravity_loads(M, 10.0, Gravity.EACH, 0), [10.0, 20.0])
    np.testing.assert_array_equal(gravity_loads(M, 10.0, Gravity.WHEEL, 1), [0.0, 30.0])


# -- the scenario key --------------------------------------------------------------------
def test_scenario_vehicle_file_relative_to_the_scenario(tmp_path):
    (tmp_path / "veh.toml").write_text(RESILIENT_WHEEL_TOML.read_text())
    path = tmp_path / "s.toml"
    path.write_text('scenario = "paper-fig8c"\nvehicle_file = "veh.toml"\ninitial = "static"\n')
    s = load_toml(path)
    assert Path(s.vehicle.vehicle_file).is_absolute() and s.n_masses == 4 and s.body_dof() == 0
    assert s.P0 == pytest.approx(98.1e3, rel=1e-12)
    with pytest.raises(ValueError, match="vehicle file"):
        replaced(builtin("paper-fig8c"), vehicle_file="missing.toml")


def test_direct_run_with_the_resilient_wheel():
    s = replaced(builtin("paper-fig8c"), vehicle_file=str(RESILIENT_WHEEL_TOML), initial="static", tend=0.24)
    r = run_scenario(s, backend="direct").result
    assert r.w.shape == (4, r.t.size) and r.status == "ok"
    # static start: the tyre is pressed in by the full weight, P(0) = P0
    assert r.P[0, 0] == pytest.approx(98.1e3, rel=1e-9)
    # smooth rail until 0.2 s: nothing moves; on the corrugation the contact force varies
    assert np.ptp(r.P[0, r.t < 0.19]) < 1e-6 * 98.1e3
    assert np.ptp(r.P[0, r.t > 0.2]) > 1e3

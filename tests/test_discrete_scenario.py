"""The discrete track behind the scenario: its keys, the track file, the direct backend
(one and several wheels, every vehicle kind (another tool's FMU too), contact law and irregularity), the bay columns
and the gauges (issue 22, integration)."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from track_model.discrete.frequency import static_compliance
from track_model.discrete.params import DiscreteTrackParams, RailKind
from wheelrail.errors import ScenarioError
from wheelrail.io.scenario_files import from_keys, replaced

sys.path.insert(0, str(Path(__file__).parent))
from test_discrete_moving import C_H, P0, _wheel_run  # noqa: E402 -- the independent wheel harness

EB = {"track_model": "discrete", "rail_beam": "euler-bernoulli"}  # the EB ring sets up in ~1 s
WHEEL = {**EB, "vehicle_file": "single_wheel_100kN.toml", "initial": "static", "v": 50.0, "step": 2e-5,
         "backend": "direct"}


def test_keys_build_the_physics_and_the_track_file_is_the_default():
    s = from_keys({"track_model": "discrete", "track_file": "ballasted-uic60.toml"})
    assert s.track.discrete == DiscreteTrackParams()
    s = from_keys({"track_model": "discrete", "rail_beam": "euler-bernoulli", "pad_k": 3e8, "rail_density": 7800.0,
               "sleeper_spacing": 0.65, "bay_x0": 0.3})
    assert s.track.discrete == DiscreteTrackParams(rail=RailKind.EULER_BERNOULLI, k_p=3e8, rho=7800.0, d=0.65)
    assert s.alpha0 == pytest.approx(static_compliance(s.track.discrete, [0.3])[0], rel=1e-14)


def test_the_scenario_keys_win_over_the_track_file_and_to_dict_leaves_its_values_out():
    s = from_keys({"track_model": "discrete", "track_file": "ballasted-uic60.toml", "pad_k": 1.5e8})
    assert s.track.discrete.k_p == 1.5e8 and s.track.discrete.E == 2.1e11
    d = s.to_dict()
    assert d["pad_k"] == 1.5e8 and "rail_E" not in d and d["track_file"] == "ballasted-uic60.toml"
    assert from_keys(d) == s
    assert s.replace(bay_x0=0.1).track.discrete == s.track.discrete


def test_a_track_file_of_other_keys_is_refused(tmp_path):
    bad = tmp_path / "t.toml"
    bad.write_text('pad_k = 1e8\nK0 = 1e7\n')
    with pytest.raises(ScenarioError, match=r"track file t.toml: unknown key `K0`"):
        from_keys({"track_model": "discrete", "track_file": str(bad)})
    with pytest.raises(ScenarioError, match=r"`track_file`: track file 'nope.toml' does not exist"):
        from_keys({"track_model": "discrete", "track_file": "nope.toml"})


@pytest.mark.parametrize("key, value, unit, rng", [
    ("pad_k", -1.0, "N/m", "> 0"), ("rail_kappa", 1.5, "1", "<= 1"), ("sleeper_spacing", 0.0, "m", "> 0"),
    ("rail_beta", -1e-6, "s", ">= 0"), ("rail_density", math.inf, "kg/m^3", "> 0"),
])
def test_bad_values_name_the_key_unit_and_range(key, value, unit, rng):
    with pytest.raises(ScenarioError) as err:
        from_keys({"track_model": "discrete", key: value})
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"scenario key `{key}`") and unit in msg and rng in msg
    assert err.value.key == key


@pytest.mark.parametrize("data, key", [
    ({"pad_k": 1e8}, "pad_k"), ({"track_model": "dynamic", "bay_x0": 0.3}, "bay_x0"),
    ({"track_file": "ballasted-uic60.toml"}, "track_file"),
    ({"track_model": "discrete", "rho": 70.0}, "rho"), ({"track_model": "discrete", "K0": 1e7}, "K0"),
    ({"track_model": "discrete", "coupling_tol": 1e-3}, "coupling_tol"),
])
def test_keys_of_the_other_track_models_are_refused(data, key):
    with pytest.raises(ScenarioError, match=rf"^scenario key `{key}` applies to") as err:
        from_keys(data)
    assert err.value.key == key


def test_direct_backend_one_wheel_equals_the_independent_harness():
    """The co-simulated Hertzian wheel against the test's own implicit loop on the same response."""
    from wheelrail.model.assemble import discrete_response
    from wheelrail.run.scenario import run_scenario

    s = from_keys({**WHEEL, "tend": 0.002})
    assert s.P0 == P0 and s.contact.C_H == C_H
    r = run_scenario(s).result
    assert r.P[0, 0] == P0 and r.w0[0, 0] == pytest.approx(s.w_static, rel=1e-12)
    ref = _wheel_run(discrete_response(s), s.run.step, r.t.size - 1)
    assert np.max(np.abs(r.P[0, 1:] - ref)) < 1e-6 * P0


@pytest.mark.parametrize("extra", [
    {"vehicle_file": "", "contact": "linear", "irregularity": "corrugation"},  # the paper's chain
    {"contact": "permanent", "initial": "rest"},
    {"flat_length": [0.06], "flat_x0": [0.02]},
    {"irregularity": "psd", "psd": "fra-6", "lambda_min": 1.0},
])
def test_every_vehicle_law_and_irregularity_runs(extra):
    from wheelrail.run.scenario import run_scenario

    s = from_keys({**WHEEL, "tend": 0.001, **extra})
    r = run_scenario(s).result
    assert r.t.size == 51 and np.all(np.isfinite(r.P)) and np.all(np.isfinite(r.w0))
    if s.run.initial == "static":
        assert r.w0[0, 0] == pytest.approx(s.w_static, rel=1e-12)


def test_two_wheels_bay_columns_and_gauges_replay_the_run():
    from wheelrail.io.gauges import gauges
    from wheelrail.io.results import timeseries_csv
    from wheelrail.run.scenario import run_scenario

    s = from_keys({**WHEEL, "vehicle_file": "two_wheels_100kN.toml", "tend": 0.002, "bay_x0": 0.1,
               "x_obs": [0.1, 0.6]})
    r = run_scenario(s).result
    g = gauges(s, r)
    rows = np.genfromtxt(timeseries_csv(s, r, g).decode().splitlines(), delimiter=",", names=True)
    t = rows["t"]
    np.testing.assert_allclose(rows["s_bay_1"], np.mod(0.1 + 50.0 * t, 0.6), atol=1e-12)
    np.testing.assert_allclose(rows["s_bay_2"], np.mod(0.1 + 50.0 * t - 2.5, 0.6), atol=1e-12)
    # gauge 1 starts under wheel 1: the retained modes' deflection there is the wheel's (less
    # the residual flexibility, a few 1e-4), and the pads carry the load
    assert g.w[0, 0] == pytest.approx(r.w0[0, 0], rel=2e-3)
    assert np.all(g.F_sleeper > 0) and np.all(np.isfinite(g.M))
    assert set(rows.dtype.names) >= {"F_sleeper_obs_1", "F_sleeper_obs_2", "w_obs_2", "M_obs_1"}


def test_the_ring_modes_come_back_from_the_disk_cache_bit_for_bit(tmp_path, monkeypatch):
    from wheelrail.model import fit_cache

    monkeypatch.setenv("WHEELRAIL_CACHE", str(tmp_path))
    p = DiscreteTrackParams(rail=RailKind.EULER_BERNOULLI)
    fresh = fit_cache.cached_ring_modes.__wrapped__(p)  # set up and written
    assert len(list((tmp_path / "fits").glob("ring-*.npz"))) == 1
    again = fit_cache.cached_ring_modes.__wrapped__(p)  # read back
    for name in ("lam", "bloch", "weight", "out", "inp", "residual", "sleeper"):
        np.testing.assert_array_equal(getattr(again, name), getattr(fresh, name))
    assert again.n_bays == fresh.n_bays and again.cell.n_el == fresh.cell.n_el


def test_the_batch_backend_refuses_the_discrete_track():
    from wheelrail.run.scenario import run_scenario

    with pytest.raises(ScenarioError, match=r"^scenario key `track_model`: the batch backend") as err:
        run_scenario(from_keys({**WHEEL, "tend": 0.001}), backend="batch")
    assert err.value.key == "track_model"


def test_another_tools_vehicle_fmu_on_the_discrete_track_converges_to_wheelrails_chain(tmp_path):
    """The C vehicle FMU of tests/c_vehicle (the paper's chain, its own first-order held-input
    scheme, kN and up-positive heights) on the discrete track, against wheelrail's own chain
    (second order) on the same track: the difference halves with the step (first order, the
    FMU's), so the FMU is coupled to the ring as the chain is."""
    from vehicle_fmu_support import C_VEHICLE_MAP, chain_vehicle_fmu, compile_chain_vehicle
    from wheelrail.run.scenario import run_scenario

    fmu = chain_vehicle_fmu(compile_chain_vehicle(tmp_path), tmp_path / "Their.fmu")
    from wheelrail.io.scenario_files import builtin

    chain = builtin("paper-fig8c").replace(**EB, v=50.0, tend=0.02, x_obs=[], backend="direct")
    differences = []
    for h in (4e-5, 2e-5, 1e-5):
        ours = run_scenario(chain.replace(step=h)).result
        s = replaced(chain, step=h, vehicle_fmu=str(fmu), vehicle_fmu_map=C_VEHICLE_MAP, vehicle_fmu_P0=98100.0)
        theirs = run_scenario(s).result
        assert theirs.t.size == ours.t.size and np.all(theirs.P[0, 1:] > 0)
        differences.append(float(np.max(np.abs(theirs.P - ours.P))) / 98100.0)
    orders = [math.log2(a / b) for a, b in zip(differences, differences[1:])]
    print(f"\nC vehicle FMU vs wheelrail's chain on the discrete EB track, max |dP|/P0 at 40, 20, 10 us: "
          f"{differences}, orders {orders}")
    assert all(0.8 < p < 1.25 for p in orders), (differences, orders)  # first order: ratio 2 +- 20 %


def test_a_measured_profile_on_the_discrete_track_gives_the_corrugations_run(tmp_path):
    """A profile CSV sampled every mm from Eq. 18's corrugation (written here from the formula)
    gives the corrugation's run on the discrete track: their z differ by the linear
    interpolation's (dx^2/8) z'' <= 1e-9 m, which a Hertz contact of ~1.5e9 N/m turns into ~1 N;
    bound 1e-4 P0."""
    from wheelrail.run.scenario import run_scenario

    e, wavelength, x_end = 1e-4, 0.5, 1.0
    x = np.linspace(0.0, x_end, 1001)
    z = -0.5 * e * (1.0 - np.cos(2.0 * np.pi * x / wavelength))
    profile = tmp_path / "corrugation.csv"
    profile.write_text("x, z\n" + "\n".join(f"{float(a)!r}, {float(b)!r}" for a, b in zip(x, z)))
    base = from_keys({**WHEEL, "tend": 0.02})
    corrugated = run_scenario(base.replace(irregularity="corrugation", e=e, x_z1=0.0, x_z2=x_end,
                                           wavelength=wavelength)).result
    profiled = run_scenario(replaced(base, irregularity="profile", profile_file=str(profile))).result
    smooth = run_scenario(base).result
    felt, apart = (float(np.max(np.abs(a.P - b.P))) / P0 for a, b in ((corrugated, smooth), (profiled, corrugated)))
    print(f"\ncorrugation vs smooth {felt:.3e} P0, profile vs corrugation {apart:.3e} P0")
    assert felt > 1e-2 and apart < 1e-4

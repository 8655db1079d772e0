"""The vehicle-FMU path against wheelrail's own vehicles (issue 15): wheelrail's Vehicle.fmu,
named as "another tool's" FMU through [vehicle_fmu_map], must give the built-in run bit for bit
(both coupling modes, one contact and two), so the adapter adds nothing but names, signs and
units.  Plus the map's parsing and the scenario keys."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wheelrail.cosim.component import InputMode
from wheelrail.errors import ScenarioError
from wheelrail.host.cache import ensure_fmus
from wheelrail.run import run_scenario
from wheelrail.io.ssp import export_ssp, load_ssp
from wheelrail.model.fmu_parameters import vehicle_parameters
from wheelrail.io.scenario_files import builtin, load_toml, replaced
from wheelrail.model.vehicle_fmu import IGNORED_KEYS, VEHICLE_FMU_KEYS, Mapped, parse_map


def _as_vehicle_fmu(s, vehicle: Path, iterate: bool, **map_entries):
    """``s`` with its own Vehicle FMU brought in as a vehicle FMU (its parameters as start values)."""
    mode = InputMode.STEP_END if iterate else InputMode.SAMPLE
    params = vehicle_parameters(s, mode)
    outputs = [f"w[{i}]" for i in range(1, s.n_masses + 1)]
    vmap = {"outputs": outputs, "input_semantics": mode.value, **map_entries}
    return replaced(s, vehicle_fmu=str(vehicle), vehicle_fmu_map=vmap, vehicle_fmu_parameters=params,
                    vehicle_fmu_P0=s.P0, vehicle_file="", coupling="iterate" if iterate else "loop-solve")


@pytest.mark.parametrize("iterate", [False, True], ids=["loop-solve", "iterate"])
def test_wheelrails_vehicle_fmu_as_a_vehicle_fmu_gives_the_same_run(fmu_dir, iterate) -> None:
    s = builtin("paper-fig8c").replace(tend=0.1, coupling="iterate" if iterate else "loop-solve")
    own = run_scenario(s, backend="fmu", fmu_dir=fmu_dir).result
    theirs = run_scenario(_as_vehicle_fmu(s, fmu_dir / "Vehicle.fmu", iterate), backend="fmu", fmu_dir=fmu_dir)
    for name in ("P", "w0", "w", "iterations"):
        np.testing.assert_array_equal(getattr(theirs.result, name), getattr(own, name), err_msg=name)
    assert theirs.notes["state_save"] and theirs.notes["feedthrough"]


def test_two_contacts(tmp_path, monkeypatch) -> None:
    """bogie-like: wheelrail's two-wheel Vehicle.fmu (two_chains.toml) with P[i]/u_rail[i]."""
    s = builtin("two-wheel-fig8c").replace(tend=0.03, x_obs=[])
    track, vehicle = ensure_fmus(s)
    own = run_scenario(s, backend="fmu", fmu_dir=track.parent).result  # the Python pair it maps
    theirs = _as_vehicle_fmu(s, vehicle, False, positions=list(s.trailing),
                             **{"P[1]": "P[1]", "P[2]": "P[2]", "u_rail[1]": "u_rail[1]", "u_rail[2]": "u_rail[2]"})
    assert theirs.n_contacts == 2 and theirs.trailing == s.trailing
    run = run_scenario(theirs, backend="fmu", fmu_dir=track.parent)
    np.testing.assert_array_equal(run.result.P, own.P)
    np.testing.assert_array_equal(run.result.w0, own.w0)
    # and through SSP: every P[i] and u_rail[i] connected, read back as the same two-contact map
    monkeypatch.setenv("WHEELRAIL_CACHE", str(tmp_path / "cache"))
    loaded = load_ssp(export_ssp(theirs, tmp_path / "two.ssp", track.parent))
    assert loaded.vehicle.fmu_spec == theirs.vehicle.fmu_spec  # the same map, in list form
    assert replaced(loaded, vehicle_fmu=theirs.vehicle.vehicle_fmu,
                    vehicle_fmu_map=theirs.vehicle.vehicle_fmu_map) == theirs


def test_map_forms() -> None:
    one = parse_map({})
    assert one.P == (Mapped("P"),) and one.u_rail == (Mapped("u_rail"),) and one.positions == (0.0,)
    listed = parse_map({"P": ["F1", {"name": "F2", "sign": -1}], "u_rail": ["z1", "z2"], "positions": [0, 2.5]})
    indexed = parse_map({"P[1]": "F1", "P[2]": {"name": "F2", "sign": -1}, "u_rail[1]": "z1", "u_rail[2]": "z2",
                         "positions": [0.0, 2.5]})
    assert listed == indexed and listed.n_contacts == 2 and listed.P[1] == Mapped("F2", -1.0)
    assert set(listed.variables()) == {"P[1]", "P[2]", "u_rail[1]", "u_rail[2]"}
    for bad, text in (({"P": "F", "u_rail": "F"}, "mapped 2 times"), ({"P[2]": "F"}, "numbered 1..n"),
                      ({"input_semantics": "later"}, '"sample" | "step-end"'), ({"explicit": 1}, "true or false"),
                      ({"P": ["a", "b"], "u_rail": ["c", "d"], "positions": [0.0, -1.0]},
                       "starting at 0 and increasing"),
                      ({"outputs": "x"}, "must be a list")):
        with pytest.raises(ScenarioError, match=text):
            parse_map(bad)


def test_scenario_keys(tmp_path) -> None:
    s = builtin("paper-fig8c")
    assert not set(VEHICLE_FMU_KEYS) & set(s.to_dict())  # the other scenarios' dicts stay as they were
    fmu = tmp_path / "sub" / "Their.fmu"
    fmu.parent.mkdir()
    fmu.write_bytes(b"not checked before a run")
    (tmp_path / "sub" / "s.toml").write_text('scenario = "paper-fig8c"\nvehicle_fmu = "Their.fmu"\n'
                                             '[vehicle_fmu_map]\noutputs = ["a", "b"]\n'
                                             '[vehicle_fmu_parameters]\nx = 1\n')
    t = load_toml(tmp_path / "sub" / "s.toml")
    assert t.vehicle.vehicle_fmu == str(fmu.resolve()) and t.n_masses == 2 and t.n_contacts == 1
    assert set(VEHICLE_FMU_KEYS) <= set(t.to_dict()) and t.replace(tend=0.1).vehicle.vehicle_fmu_parameters == {"x": 1}
    assert np.isnan(t.P0) and t.replace(vehicle_fmu_P0=5e4).P0 == 5e4
    assert set(IGNORED_KEYS) <= set(t.to_dict())
    for changes, key in (({"vehicle_fmu_P0": -1.0}, "vehicle_fmu_P0"), ({"vehicle_fmu_map": []}, "vehicle_fmu_map"),
                         ({"vehicle_fmu_parameters": {"x": [1]}}, "vehicle_fmu_parameters")):
        with pytest.raises(ScenarioError) as info:
            t.replace(**changes)
        assert info.value.key == key
    with pytest.raises(ScenarioError, match="`vehicle_fmu_parameters` is set but `vehicle_fmu` is not"):
        s.replace(vehicle_fmu_parameters={"x": 1})
    with pytest.raises(ScenarioError, match="WheelRail.fmu couples wheelrail's own vehicles"):
        t.body_dof()
    # scenarios are dict keys (the report's case table): the dicts stay out of the hash, not of equality
    assert len({s: 1, builtin("paper-fig8c"): 2, t: 3, t.replace(vehicle_fmu_parameters={"x": 2}): 4}) == 3


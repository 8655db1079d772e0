"""Another tool's vehicle FMU in a sweep (issue 15): its start values are sweep axes
(``vehicle_fmu_parameters.NAME``), and its cases reproduce from their TOML files."""
from __future__ import annotations

from pathlib import Path

import pytest

from vehicle_fmu_support import chain_vehicle_fmu, compile_chain_vehicle
from wheelrail.errors import ScenarioError
from wheelrail.io.scenario_files import from_dict, load_toml
from wheelrail.sweep.run import SweepOptions, run_sweep
from wheelrail.sweep.spec import expand, load_sweep, parse_sweep
from wheelrail.sweep.stats import sweep_stats
from wheelrail.sweep.store import StoreFormat, read_results

THEIR_TOML = """scenario = "paper-fig8c"
vehicle_fmu = "Their.fmu"
tend = 0.01
[vehicle_fmu_map]
P = {name = "F_rail", sign = -1}
u_rail = {name = "z_rail", sign = -1}
outputs = [{name = "z_wheel", sign = -1}]
[vehicle_fmu_parameters]
start_static = 1
"""


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("vehicle_fmu_sweep")
    chain_vehicle_fmu(compile_chain_vehicle(d), d / "Their.fmu")
    (d / "their.toml").write_text(THEIR_TOML)
    return d


def test_start_values_are_sweep_axes(folder, tmp_path) -> None:
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'scenario = "{folder / "their.toml"}"\nvehicle_fmu_parameters.c_primary = 20e3\n'
                     "[grid]\nvehicle_fmu_parameters.m_body = [5875.0, 6875.0]\n")
    spec = load_sweep(sweep)
    assert spec.param_keys == ("vehicle_fmu_parameters.m_body",)
    cases = expand(spec)
    assert [c.scenario["vehicle_fmu_parameters"] for c in cases] == [
        {"start_static": 1, "c_primary": 20e3, "m_body": m} for m in (5875.0, 6875.0)]
    out = tmp_path / "out"
    report = run_sweep(spec, SweepOptions(out, StoreFormat.CSV, backend="direct", workers=1, progress=False))
    assert (report.total, report.ok, report.errors) == (2, 2, 0)
    rows, keys = read_results(out)
    assert keys == ("vehicle_fmu_parameters.m_body",)
    for row in rows:  # started static: the contact force stays at P0 = (m_wheel + m_bogie + m_body) g
        P0 = (1125.0 + 2000.0 + row["vehicle_fmu_parameters.m_body"]) * 9.81
        assert row["P_max"] == pytest.approx(P0, rel=1e-9)
        assert row["P0"] == pytest.approx(P0, rel=1e-9)  # as run: the FMU's, which its scenario does not know
    stats = sweep_stats(out, plot=False)  # so the statistics need no P0 in the scenario
    assert [g.P_max.tolist() for g in stats] == [pytest.approx([1.0], rel=1e-9)] * 2
    for case in expand(spec.with_overrides(backend="direct")):  # each case's TOML file reproduces its scenario
        assert load_toml(out / "cases" / f"{case.case_id}.toml") == from_dict(case.scenario)


def test_random_ranges_and_bad_start_values(folder) -> None:
    base = {"scenario": str(folder / "their.toml")}
    spec = parse_sweep({**base, "random": {"samples": 3,
                                           "vehicle_fmu_parameters": {"m_body": {"min": 5e3, "max": 7e3}}}})
    values = [c.scenario["vehicle_fmu_parameters"]["m_body"] for c in expand(spec)]
    assert len(set(values)) == 3 and all(5e3 <= v <= 7e3 for v in values)
    with pytest.raises(ScenarioError, match=r"`m_body` must be a number, true/false or a string"):
        parse_sweep({**base, "grid": {"vehicle_fmu_parameters": {"m_body": [[1.0]]}}})

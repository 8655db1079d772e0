"""Several contacts through the FMUs (issue 12): Track.fmu with n contacts and the multi-wheel
Vehicle.fmu (interfaces, ModelStructure, validation), runs equal to the in-process backend, the
host's refusals of FMUs that do not fit, ``wheelrail build --contacts`` and ``--coupled``,
WheelRail.fmu of the bogie under libcosim, and the bogie's SSP under libcosim.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmu_src.build import build_scenario_fmus
from wheelrail.cli import main
from wheelrail.errors import InterfaceError
from wheelrail.host.interface import check_contact_positions, vehicle_offsets
from wheelrail.run import run_scenario
from wheelrail.io.ssp import export_ssp
from wheelrail.io.scenario_files import builtin

#: An FMU run and a direct run solve the same equations with the same code in the same order:
#: they agree to the last bit in practice; 1e-12 of the scale allows a different libm call.
SAME = 1e-12


@pytest.fixture(scope="module")
def bogie_fmus(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("bogie-fmus")
    build_scenario_fmus(builtin("bogie-fig8c"), folder)
    return folder


def _structure(path: Path) -> dict[str, set[str]]:
    md = read_model_description(str(path))
    return {u.variable.name: {d.name for d in (u.dependencies or [])} for u in md.outputs}


def test_track_fmu_with_two_contacts(bogie_fmus: Path) -> None:
    path = bogie_fmus / "Track.fmu"
    md = read_model_description(str(path))
    by_name = {v.name: v for v in md.modelVariables}
    for i in (1, 2):
        assert by_name[f"P[{i}]"].causality == "input" and by_name[f"P[{i}]"].unit == "N"
        for name in ("w0", "z", "u_rail"):
            assert by_name[f"{name}[{i}]"].causality == "output" and by_name[f"{name}[{i}]"].unit == "m"
    assert "P" not in by_name and by_name["a[2]"].causality == "parameter" and by_name["a[2]"].unit == "m"
    deps = _structure(path)
    for i in (1, 2):  # the rail couples the wheels; z depends on no input
        assert deps[f"u_rail[{i}]"] == deps[f"w0[{i}]"] == {"P[1]", "P[2]"}
        assert deps[f"z[{i}]"] == set()
    assert validate_fmu(str(path)) == []


def test_vehicle_fmu_with_two_wheels(bogie_fmus: Path) -> None:
    path = bogie_fmus / "Vehicle.fmu"
    md = read_model_description(str(path))
    by_name = {v.name: v for v in md.modelVariables}
    assert [by_name[f"u_rail[{i}]"].causality for i in (1, 2)] == ["input", "input"]
    assert [by_name[f"P[{i}]"].causality for i in (1, 2)] == ["output", "output"]
    assert {f"w[{i}]" for i in range(1, 6)} <= set(by_name)
    assert vehicle_offsets(md) == (0.0, 2.5)
    deps = _structure(path)
    assert deps["P[1]"] == deps["P[2]"] == {"u_rail[1]", "u_rail[2]"}
    assert validate_fmu(str(path)) == []


@pytest.mark.parametrize("coupling", ["loop-solve", "iterate"])
def test_bogie_through_the_fmus_equals_the_direct_run(bogie_fmus: Path, coupling: str) -> None:
    """Into the corrugation (20 m at 0.2 s) and on, both couplings."""
    s = builtin("bogie-fig8c").replace(tend=0.25, coupling=coupling)
    fmu = run_scenario(s, backend="fmu", fmu_dir=bogie_fmus).result
    direct = run_scenario(s, backend="direct").result
    assert np.max(np.abs(fmu.P - direct.P)) <= SAME * s.P0
    assert np.max(np.abs(fmu.w - direct.w)) <= SAME * np.abs(direct.w).max()
    assert np.max(np.abs(fmu.u_rail - direct.u_rail)) <= SAME * np.abs(direct.u_rail).max()
    assert np.array_equal(fmu.iterations, direct.iterations)


def test_fmus_of_another_vehicle_or_contact_count_are_refused(bogie_fmus: Path) -> None:
    """A mismatched FMU never runs silently: the car's scenario with the bogie's FMUs is
    refused by the build records, naming both; contact positions that differ are refused
    naming both lists (the check the host runs on any pair, with or without records)."""
    with pytest.raises(InterfaceError, match=r"2 contact\(s\).*4 contact\(s\)"):
        run_scenario(builtin("car-fig8c-dynamic").replace(tend=0.0096), backend="fmu", fmu_dir=bogie_fmus)
    md = read_model_description(str(bogie_fmus / "Vehicle.fmu"))
    with pytest.raises(InterfaceError, match=r"Track.fmu's contacts trail the first by \[0.0, 3.0\] m, "
                                             r"Vehicle.fmu's wheels by \[0.0, 2.5\] m"):
        check_contact_positions("Track.fmu", (0.0, 3.0), "Vehicle.fmu", vehicle_offsets(md))
    with pytest.raises(InterfaceError, match="has 4 contact"):
        check_contact_positions("Track.fmu", (0.0, 2.5, 18.0, 20.5), "Vehicle.fmu", vehicle_offsets(md))


def test_build_contacts_option(tmp_path: Path, capsys) -> None:
    assert main(["build", "--contacts", "3", "--out", str(tmp_path / "t")]) == 0
    assert sorted(p.name for p in (tmp_path / "t").iterdir()) == ["Track.fmu"]  # no chain: it has one wheel
    names = {v.name for v in read_model_description(str(tmp_path / "t" / "Track.fmu")).modelVariables}
    assert {"P[3]", "u_rail[3]", "a[3]"} <= names
    assert main(["build", "--vehicle", "bogie.toml", "--contacts", "2", "--out", str(tmp_path / "b")]) == 0
    capsys.readouterr()
    for argv, word in ((["--vehicle", "bogie.toml", "--contacts", "3"], "has 2 wheel"),
                       (["--contacts", "2", "--masses", "3"], "--masses"),
                       (["--contacts", "2", "--coupled", "bogie-fig8c"], "--coupled"),
                       (["--contacts", "0"], "--contacts must be an integer in 1..32")):
        assert main(["build", *argv, "--out", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and word in err[0] and "Traceback" not in err[0]


def test_wheelrail_fmu_of_the_bogie_under_libcosim(tmp_path: Path) -> None:
    """``wheelrail build --coupled bogie-fig8c``: WheelRail.fmu with P[i], w0[i], z[i],
    u_rail[i] outputs; libcosim (no loop solver) runs it in host steps of 5 internal steps
    and gets wheelrail's direct run (1e-6: the FMI double round trip is exact, the margin is
    for the host's time arithmetic)."""
    pytest.importorskip("libcosimpy")
    from test_coupled_fmu import Cosim

    assert main(["build", "--coupled", "bogie-fig8c", "--out", str(tmp_path)]) == 0
    path = tmp_path / "WheelRail.fmu"
    assert validate_fmu(str(path)) == []
    s = builtin("bogie-fig8c").replace(tend=0.3)
    direct = run_scenario(s, backend="direct").result
    every = 5
    cosim = Cosim(every * s.run.step)
    index, refs = cosim.add(path, "wheelrail")
    n = round(s.run.tend / cosim.step_size)
    names = ["P[1]", "P[2]", "w0[1]", "w0[2]", "u_rail[2]", "w[1]", "w[5]"]
    got = cosim.run(index, refs, names, n)
    k = np.arange(1, n + 1) * every
    for i in (1, 2):
        assert np.max(np.abs(got[f"P[{i}]"] - direct.P[i - 1, k])) <= 1e-6 * np.abs(direct.P).max()
        assert np.max(np.abs(got[f"w0[{i}]"] - direct.w0[i - 1, k])) <= 1e-6 * np.abs(direct.w0).max()
    assert np.max(np.abs(got["w[5]"] - direct.w[4, k])) <= 1e-6 * np.abs(direct.w).max()
    assert direct.P.max() > 1.3 * s.P0


def test_libcosim_runs_the_bogie_ssp(tmp_path: Path, monkeypatch) -> None:
    """export-ssp connects every P[i]/u_rail[i] pair; libcosim's own loading of the archive runs
    the bogie on the dynamic track with its explicit coupling (first order in the step: 4e-6 s,
    an eighth of the bogie's 3.2e-5 s; 5e-6 s for one wheel in tests/test_ssp.py) and follows
    wheelrail's iterating master to a few per cent (measured 0.025 in P_i/P0 and 0.019 in w0_i;
    one wheel at 5e-6 s: 0.029 and 0.024)."""
    pytest.importorskip("libcosimpy")
    from libcosim_support import run, ssp_execution

    monkeypatch.setenv("WHEELRAIL_CACHE", str(tmp_path / "cache"))
    base = builtin("bogie-fig8c-dynamic").replace(tend=0.02, x_obs=[])
    step = 4e-6
    ssp = export_ssp(base.replace(step=step), tmp_path / "bogie.ssp")
    execution = ssp_execution(ssp)
    track = execution.slave_index_from_instance_name("Track")
    vehicle = execution.slave_index_from_instance_name("Vehicle")
    observed = {f"P{i}": (vehicle, f"P[{i}]") for i in (1, 2)} | {f"w0{i}": (track, f"w0[{i}]") for i in (1, 2)}
    series = run(execution, observed, base.run.tend, step)
    assert series.completed and series.all_finite()
    reference = run_scenario(base, backend="direct").result
    every = round(base.run.step / step)
    for i in (1, 2):
        dP = np.max(np.abs(series[f"P{i}"][::every] - reference.P[i - 1])) / base.P0
        dw = np.max(np.abs(series[f"w0{i}"][::every] - reference.w0[i - 1])) / np.max(np.abs(reference.w0))
        assert dP < 0.05 and dw < 0.05, (i, dP, dw)


@pytest.fixture(scope="module")
def dynamic_bogie_track(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("bogie-dynamic-fmus")
    build_scenario_fmus(builtin("bogie-fig8c-dynamic"), folder)
    return folder / "Track.fmu"


def test_dynamic_two_contact_track_state_round_trips_and_reads_alike(dynamic_bogie_track: Path, open_fmu) -> None:
    """The two-contact dynamic Track.fmu keeps a step's evaluations lazily (StepEnd): its
    serialised FMU state, restored into the same and into a fresh instance, continues bit for
    bit; and one fmi2GetReal of outputs mixed with other variables (the slave's per-variable
    path) reads what the outputs-only fast path reads."""
    from wheelrail.cosim.component import InputMode
    from wheelrail.model.fmu_parameters import track_parameters

    params = track_parameters(builtin("bogie-fig8c-dynamic"), InputMode.SAMPLE)
    h, outputs = 8e-5, [f"{q}[{i}]" for q in ("w0", "z", "u_rail") for i in (1, 2)]

    def drive(inst, k0: int, n: int) -> np.ndarray:
        rows = []
        for k in range(k0, k0 + n):
            t = k * h
            for trial in (1.02, 1.0):  # a rejected evaluation, then the one kept: the loop solve's pattern
                inst.set({"P[1]": trial * 98.1e3 * (1 + 0.1 * np.sin(300 * t)),
                          "P[2]": 98.1e3 * (1 - 0.1 * np.cos(200 * t))})
                inst.get(["u_rail[1]", "u_rail[2]"])
            rows.append(inst.get(outputs))
            inst.step(t, h)
        return np.array(rows)

    original = open_fmu(dynamic_bogie_track, values=params)
    original.init()
    drive(original, 0, 40)
    state = original.fmu.getFMUstate()
    data = original.fmu.serializeFMUstate(state)
    continuation = drive(original, 40, 40)
    restored = original.fmu.deSerializeFMUstate(data)
    original.fmu.setFMUstate(restored)
    np.testing.assert_array_equal(drive(original, 40, 40), continuation)
    fresh = open_fmu(dynamic_bogie_track, values=params)
    fresh.init()
    fresh.fmu.setFMUstate(fresh.fmu.deSerializeFMUstate(data))
    np.testing.assert_array_equal(drive(fresh, 40, 40), continuation)

    mixed = ["u_rail[2]", "a[2]", "w0[1]", "P[1]", "z[2]"]
    one_call = fresh.get(mixed)
    assert one_call == [fresh.get([name])[0] for name in mixed]
    assert one_call[1] == 2.5 and fresh.get(["u_rail[2]", "w0[1]", "z[2]"]) == [one_call[0], one_call[2], one_call[4]]
    assert original.errors() == [] and fresh.errors() == []

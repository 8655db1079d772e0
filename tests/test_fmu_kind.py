"""The fmu backend's default kind of FMU, ``fmus = "auto"`` (wheelrail.host.fmu_kind): the kind
of the pair in ``--fmu-dir``, else the standalone (C) pair where there is a C compiler, else
the Python pair (logged once); an FMI 3.0 run always standalone.  The run records the kind it
took.  Tolerances: the Python FMUs are the in-process backend's own code (the same bits); the C
FMUs sum in another order (1e-9 relative on P, the bound of issue 20).
"""
from __future__ import annotations

import logging

import numpy as np
import pytest

import wheelrail.host.fmu_kind as fmu_kind
from fmu_src.standalone_build import build_standalone_fmus
from native_support import NO_COMPILER, without_compiler
from wheelrail.cli import main
from wheelrail.host.cache import ensure_fmus
from wheelrail.io.scenario_files import builtin
from wheelrail.model.choices import FmiVersion, FmuKind
from wheelrail.run import run_scenario

SCENARIO = builtin("paper-fig7c").replace(tend=0.06)


@pytest.fixture(scope="module")
def direct():
    return run_scenario(SCENARIO, backend="direct").result


@pytest.fixture
def no_compiler():
    with without_compiler(fmu_kind, "compiler_command", "_compiler"):
        yield


def test_the_default_is_auto_and_runs_the_standalone_pair(direct) -> None:
    if not fmu_kind._compiler():
        pytest.skip("no C compiler: auto runs the Python FMUs")
    assert SCENARIO.run.fmus is FmuKind.AUTO
    out = run_scenario(SCENARIO, backend="fmu")
    assert out.scenario.run.fmus is FmuKind.STANDALONE and out.result.status == "ok"
    assert np.abs(out.result.P - direct.P).max() <= 1e-9 * np.abs(direct.P).max()


def test_a_python_pair_in_fmu_dir_runs_as_python(direct) -> None:
    track, _ = ensure_fmus(SCENARIO)
    out = run_scenario(SCENARIO, backend="fmu", fmu_dir=track.parent)
    assert out.scenario.run.fmus is FmuKind.PYTHON
    assert np.array_equal(out.result.P, direct.P) and np.array_equal(out.result.w0, direct.w0)


def test_a_standalone_pair_in_fmu_dir_runs_as_standalone(tmp_path) -> None:
    if not fmu_kind._compiler():
        pytest.skip("no C compiler")
    build_standalone_fmus(SCENARIO, tmp_path, "2")
    out = run_scenario(SCENARIO, backend="fmu", fmu_dir=tmp_path)
    assert out.scenario.run.fmus is FmuKind.STANDALONE and out.result.status == "ok"


def test_an_fmu_dir_without_a_pair_is_refused_as_before(tmp_path) -> None:
    from wheelrail.errors import ScenarioError

    assert fmu_kind.resolve_kind(FmuKind.AUTO, SCENARIO, tmp_path) is FmuKind.PYTHON
    with pytest.raises(ScenarioError, match="holds no Track.fmu"):
        run_scenario(SCENARIO, backend="fmu", fmu_dir=tmp_path)


def test_without_a_compiler_auto_runs_the_python_pair(no_compiler, caplog, direct) -> None:
    with caplog.at_level(logging.WARNING, logger=fmu_kind.__name__):
        out = run_scenario(SCENARIO, backend="fmu")
        assert fmu_kind.resolve_kind(FmuKind.AUTO, SCENARIO, None) is FmuKind.PYTHON
    assert out.scenario.run.fmus is FmuKind.PYTHON and np.array_equal(out.result.P, direct.P)
    assert [r.getMessage() for r in caplog.records].count(
        f'fmus = "auto": {NO_COMPILER} to build the standalone FMUs; running the Python FMUs') == 1


def test_an_fmi3_run_is_standalone_and_explicit_kinds_stay(no_compiler) -> None:
    fmi3 = SCENARIO.replace(fmi=FmiVersion.FMI3.value)
    assert fmu_kind.resolve_kind(FmuKind.AUTO, fmi3, None) is FmuKind.STANDALONE
    for kind in (FmuKind.PYTHON, FmuKind.STANDALONE):
        assert fmu_kind.resolve_kind(kind, SCENARIO, None) is kind


def test_the_cli_records_the_kind_it_ran(tmp_path) -> None:
    import json

    code = main(["run", "paper-fig7c", "--tend", "0.06", "--fmus", "python", "--out", str(tmp_path / "o"),
                 "--no-plot"])
    assert code == 0
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["scenario"]["fmus"] == "python"

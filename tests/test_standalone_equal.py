"""The standalone (C) pair run by wheelrail's master (wheelrail.host.standalone) equals the
direct backend within 1e-9 relative on P and w0, in both coupling modes, on the built-ins that
phase 1 covers; and the command builds it or refuses, naming the key."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wheelrail import run_scenario
from wheelrail.model.scenario_files import builtin

#: The coupling converges to 1e-10; C sums in another order than numpy.
RTOL = 1e-9


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("coupling", ["loop-solve", "iterate"])
@pytest.mark.parametrize("name", ["paper-fig7c", "paper-fig7c-dynamic", "paper-fig8c", "paper-fig5"])
def test_standalone_pair_equals_the_direct_backend(name: str, coupling: str) -> None:
    s = builtin(name).replace(coupling=coupling)
    ours = run_scenario(s, backend="fmu", fmus="standalone").result
    direct = run_scenario(s, backend="direct").result
    assert ours.status == "ok" and ours.t.size == direct.t.size
    assert _rel(ours.P, direct.P) <= RTOL
    assert _rel(ours.w0, direct.w0) <= RTOL


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "wheelrail.cli", *args], capture_output=True, text=True, timeout=600)


def test_build_standalone_command(tmp_path: Path) -> None:
    proc = _cli("build", "--standalone", "paper-fig5", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "Track.fmu").is_file() and (tmp_path / "Vehicle.fmu").is_file()


@pytest.mark.parametrize("scenario, key", [("bogie-fig8c-dynamic", "vehicle_file"),
                                           ("wheel-flat-dynamic", "flat_length")])
def test_build_standalone_refuses_what_phase_1_lacks(tmp_path: Path, scenario: str, key: str) -> None:
    proc = _cli("build", "--standalone", scenario, "--out", str(tmp_path))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and f"`{key}`" in lines[0] and "not yet supported" in lines[0]


def test_a_built_pair_runs_and_refuses_another_speed(tmp_path: Path) -> None:
    from fmu_src.standalone_build import build_standalone_fmus
    from wheelrail.errors import FMUError

    s = builtin("paper-fig8c").replace(tend=0.004)
    build_standalone_fmus(s, tmp_path)
    ours = run_scenario(s, backend="fmu", fmu_dir=tmp_path, fmus="standalone").result
    again = run_scenario(s, backend="fmu", fmus="standalone").result  # the same pair, built again
    assert np.array_equal(ours.P, again.P)
    with pytest.raises(FMUError, match=r"`v`.*rebuild"):
        run_scenario(s.replace(v=50.0), backend="fmu", fmu_dir=tmp_path, fmus="standalone")


def test_run_command_with_standalone_fmus(tmp_path: Path) -> None:
    proc = _cli("run", "paper-fig5", "--fmus", "standalone", "--tend", "0.004", "--no-plot", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "summary.json").is_file()

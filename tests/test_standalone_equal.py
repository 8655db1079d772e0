"""The standalone (C) pair run by wheelrail's master (wheelrail.host.standalone) equals the
direct backend within 1e-9 relative on P and w0 on every built-in (but those with another
tool's vehicle FMU), in both coupling modes; and the command builds it or refuses, naming the key.

CI runs each built-in up to :data:`QUICK_TEND` with the loop solve (past the start of the Eq. 18
corrugation at 20 m, 0.2 s at 100 m/s, and past the wheel flat's first impacts at 5 m, 0.17 s at
30 m/s: the start transient, the first excitation and loss of contact are what differ between
kinds of code) and up to :data:`ITERATE_TEND` with the step iteration (which rolls the
FMUs back with their states); the whole runs, both modes, are ``slow`` (``-m slow``), as is
the four-axle car (its far offsets' fits take minutes on an empty cache).
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fmu_src.standalone_build import build_standalone_fmus, track_data, track_table, vehicle_data, vehicle_table
from wheelrail import run_scenario
from wheelrail.cosim.component import InputMode
from wheelrail.model.fmu_parameters import track_parameters, vehicle_parameters
from wheelrail.io.scenario_files import builtin, builtin_names, replaced

#: The coupling converges to 1e-10; C sums in another order than numpy (seen: at most 8.0e-10
#: on P, paper-fig7a-dynamic's rigid permanent contact on the dynamic track; 3.4e-10 the car).
RTOL = 1e-9
#: [s] the CI runs' ends (module docstring).
QUICK_TEND, ITERATE_TEND = 0.22, 0.02
#: Built-ins whose fits cost minutes on an empty cache: in the slow runs only.
SLOW_BUILTINS = ("car-fig8c-dynamic",)
BUILTINS = [name for name in builtin_names() if not builtin(name).vehicle.vehicle_fmu
            and builtin(name).track.track_model != "discrete"]  # the discrete track: test_standalone_discrete.py
QUICK = [name for name in BUILTINS if name not in SLOW_BUILTINS]


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _build_key(name: str) -> tuple:
    """What a standalone pair is built from: the compiled data, and the start values the run
    does not set (or may not change: the build-time parameters).  Built-ins that share it share
    one pair (the contact law, the coupling and the like are run-time parameters)."""
    s = builtin(name)
    rows = []
    for table, given in ((track_table(s), track_parameters(s, InputMode.SAMPLE)),
                         (vehicle_table(s), vehicle_parameters(s, InputMode.SAMPLE))):
        rows += [(r.var.name, r.start) for r in table if r.var.name not in given or r.kind == "WR_BUILD"]
    return track_data(s), vehicle_data(s), tuple(rows)


@pytest.fixture(scope="module")
def pairs(tmp_path_factory) -> dict[str, Path]:
    """Each built-in's standalone pair, built once per build key (both coupling modes use it:
    the input mode is a parameter)."""
    root, built, out = tmp_path_factory.mktemp("standalone_pairs"), {}, {}
    for name in QUICK:
        key = _build_key(name)
        if key not in built:
            built[key] = build_standalone_fmus(builtin(name), root / name)[0].parent
        out[name] = built[key]
    return out


def _check(name: str, coupling: str, tend: float | None, fmu_dir: Path | None = None) -> None:
    s = builtin(name).replace(coupling=coupling)
    if tend is not None and tend < s.run.tend:
        s = s.replace(tend=tend)
    ours = run_scenario(s, backend="fmu", fmus="standalone", fmu_dir=fmu_dir).result
    direct = run_scenario(s, backend="direct").result
    assert ours.status == "ok" and ours.t.size == direct.t.size
    assert _rel(ours.P, direct.P) <= RTOL
    assert _rel(ours.w0, direct.w0) <= RTOL


@pytest.fixture(scope="module")
def pairs3(tmp_path_factory) -> dict[str, Path]:
    """Each built-in's FMI 3.0 standalone pair, built once per build key (as :func:`pairs`)."""
    root, built, out = tmp_path_factory.mktemp("standalone_pairs_fmi3"), {}, {}
    for name in QUICK:
        key = _build_key(name)
        if key not in built:
            built[key] = build_standalone_fmus(builtin(name), root / name, fmi_version="3")[0].parent
        out[name] = built[key]
    return out


#: FMI 3.0 and FMI 2.0 run the same C core (fmu_src/standalone/wr_api.c) behind two API layers:
#: the issue's bound is 1e-12 relative; what is measured is bit-identical results.
RTOL_FMI3 = 1e-12


@pytest.mark.parametrize("coupling", ["loop-solve", "iterate"])
@pytest.mark.parametrize("name", QUICK)
def test_fmi3_pair_equals_the_fmi2_pair(name: str, coupling: str, pairs, pairs3) -> None:
    """On every built-in the standalone FMI 3.0 pair (per-contact arrays) gives the FMI 2.0
    pair's P and w0, in both coupling modes, to ITERATE_TEND (the whole runs: ``-m slow``)."""
    _check_fmi3(name, coupling, ITERATE_TEND, pairs[name], pairs3[name])


@pytest.mark.slow
@pytest.mark.parametrize("coupling", ["loop-solve", "iterate"])
@pytest.mark.parametrize("name", BUILTINS)
def test_fmi3_pair_equals_the_fmi2_pair_over_the_whole_run(name: str, coupling: str) -> None:
    _check_fmi3(name, coupling, None, None, None)


def _check_fmi3(name: str, coupling: str, tend: float | None, dir2: Path | None, dir3: Path | None) -> None:
    s = builtin(name).replace(coupling=coupling, fmus="standalone")
    if tend is not None and tend < s.run.tend:
        s = s.replace(tend=tend)
    two = run_scenario(s, backend="fmu", fmu_dir=dir2).result
    three = run_scenario(s.replace(fmi="3"), backend="fmu", fmu_dir=dir3).result
    assert two.status == three.status == "ok" and three.t.size == two.t.size
    assert _rel(three.P, two.P) <= RTOL_FMI3
    assert _rel(three.w0, two.w0) <= RTOL_FMI3


@pytest.mark.parametrize("name", QUICK)
def test_standalone_pair_equals_the_direct_backend(name: str, pairs) -> None:
    _check(name, "loop-solve", QUICK_TEND, pairs[name])


@pytest.mark.parametrize("name", QUICK)
def test_standalone_pair_equals_the_direct_backend_iterating_steps(name: str, pairs) -> None:
    _check(name, "iterate", ITERATE_TEND, pairs[name])


@pytest.mark.slow
@pytest.mark.parametrize("coupling", ["loop-solve", "iterate"])
@pytest.mark.parametrize("name", BUILTINS)
def test_standalone_pair_equals_the_direct_backend_over_the_whole_run(name: str, coupling: str) -> None:
    _check(name, coupling, None)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "wheelrail.cli", *args], capture_output=True, text=True, timeout=600)


def test_build_standalone_command(tmp_path: Path) -> None:
    proc = _cli("build", "--standalone", "paper-fig5", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert all((tmp_path / name).is_file() for name in ("Track.fmu", "Vehicle.fmu", "WheelRail.fmu"))


#: A measured profile (x [m], z [m]): a 0.1 mm dip at 10 m and a 50 um bump at 30 m.
PROFILE_CSV = "x, z\n0, 0\n10, 0\n10.5, -1e-4\n11, 0\n30, 5e-5\n31, 0\n"


@pytest.mark.parametrize("base, keys", [
    ("paper-fig8c", {"irregularity": "profile"}),
    ("paper-fig8c-dynamic", {"irregularity": "psd", "psd": "fra-5"}),
    ("paper-fig7c-dynamic", {"irregularity": "corrugation", "psd": "fra-4", "seed": 3, "psd_ramp": 5.0}),
    ("bogie-fig8c-dynamic", {"irregularity": "profile", "psd": "fra-5", "psd_ramp": 0.0}),
    ("two-wheel-fig8c", {"flat_length": [0.0, 0.1], "flat_x0": [0.0, 3.0], "step": 5e-5}),
], ids=["profile", "psd", "corrugation+psd-ramped", "bogie-profile+psd", "flat-on-wheel-2"])
def test_every_irregularity_kind(base: str, keys: dict, tmp_path: Path) -> None:
    """The profile (numpy.interp's linear interpolation), the random realisation (its grid's
    cubic Hermite and, outside it, the direct sum, in the same operations: z is the same bits),
    their sums and ramps and the wheel flats under each wheel, to 0.3 s (the profile's dip at
    10 m, the flat's impacts from 3 m)."""
    if keys.get("irregularity") == "profile":
        (tmp_path / "profile.csv").write_text(PROFILE_CSV)
        keys = {**keys, "profile_file": str(tmp_path / "profile.csv")}
    s = replaced(builtin(base), tend=0.3, **keys)
    ours = run_scenario(s, backend="fmu", fmus="standalone").result
    direct = run_scenario(s, backend="direct").result
    assert ours.status == "ok" and np.array_equal(ours.z, direct.z)
    assert np.ptp(direct.z) > 0
    assert _rel(ours.P, direct.P) <= RTOL
    assert _rel(ours.w0, direct.w0) <= RTOL


def test_build_standalone_writes_track_alone_for_a_foreign_vehicle(vehicle_toml_fmu, tmp_path: Path) -> None:
    s = replaced(builtin("paper-fig8c"), vehicle_fmu=str(vehicle_toml_fmu), vehicle_fmu_P0=98100.0)
    (track,) = build_standalone_fmus(s, tmp_path)
    assert track.name == "Track.fmu" and not (tmp_path / "Vehicle.fmu").exists()
    proc = _cli("build", "--standalone", "no-such-scenario", "--out", str(tmp_path / "none"))
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1


def test_a_built_pair_runs_and_refuses_another_speed(tmp_path: Path) -> None:
    from wheelrail.errors import FMUError

    s = builtin("paper-fig8c").replace(tend=0.004)
    build_standalone_fmus(s, tmp_path)
    ours = run_scenario(s, backend="fmu", fmu_dir=tmp_path, fmus="standalone").result
    again = run_scenario(s, backend="fmu", fmus="standalone").result  # the same pair, built again
    assert np.array_equal(ours.P, again.P)
    with pytest.raises(FMUError, match=r"`v`.*rebuild"):
        run_scenario(s.replace(v=50.0), backend="fmu", fmu_dir=tmp_path, fmus="standalone")


def test_build_records_refuse_the_other_kind_and_another_vehicle(tmp_path: Path) -> None:
    """The build record says standalone: a standalone pair is refused by the Python FMUs' run
    and a Python pair by the standalone run, as a pair built for another vehicle is."""
    from wheelrail.errors import InterfaceError
    from wheelrail.host.cache import ensure_fmus
    from wheelrail.host.interface import read_build_record

    s = builtin("paper-fig8c").replace(tend=0.004)
    build_standalone_fmus(s, tmp_path)
    assert read_build_record(tmp_path / "Track.fmu").kind == "standalone"
    with pytest.raises(InterfaceError, match=r"a standalone FMU built for a track.*needs a python FMU"):
        run_scenario(s, backend="fmu", fmus="python", fmu_dir=tmp_path)
    bogie = builtin("bogie-fig8c").replace(tend=0.004)
    other = r"built for a track with 1 contact\(s\), the scenario needs a track with 2"
    with pytest.raises(InterfaceError, match=other):
        run_scenario(bogie, backend="fmu", fmus="standalone", fmu_dir=tmp_path)
    python_pair = ensure_fmus(s)[0].parent
    assert read_build_record(python_pair / "Track.fmu").kind == "python"
    with pytest.raises(InterfaceError, match=r"a python FMU built for a track.*needs a standalone FMU"):
        run_scenario(s, backend="fmu", fmus="standalone", fmu_dir=python_pair)


def test_run_command_with_standalone_fmus(tmp_path: Path) -> None:
    proc = _cli("run", "paper-fig5", "--fmus", "standalone", "--tend", "0.004", "--no-plot", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "summary.json").is_file()


def test_scenario_key_fmus_chooses_the_standalone_pair(tmp_path: Path) -> None:
    """`fmus = "standalone"` in a scenario file runs the C pair as `--fmus standalone` does (the same
    numbers, bit for bit: the same pair and master), `--fmus python` overrides it, and the key is
    checked against the backend with a one-line error (exit 2)."""
    scenario = tmp_path / "c.toml"
    scenario.write_text('scenario = "paper-fig7c"\nfmus = "standalone"\ntend = 0.02\n')
    by_key = _cli("run", str(scenario), "--out", str(tmp_path / "key"), "--no-plot")
    assert by_key.returncode == 0, by_key.stderr
    direct = run_scenario(builtin("paper-fig7c").replace(tend=0.02), backend="fmu", fmus="standalone").result
    rows = np.loadtxt(tmp_path / "key" / "timeseries.csv", delimiter=",", skiprows=1)
    header = (tmp_path / "key" / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert np.array_equal(rows[:, header.index("P")], direct.P[0])
    summary = json.loads((tmp_path / "key" / "summary.json").read_text())
    assert summary["scenario"]["fmus"] == "standalone"
    python = _cli("run", str(scenario), "--fmus", "python", "--out", str(tmp_path / "py"), "--no-plot")
    assert python.returncode == 0, python.stderr
    assert json.loads((tmp_path / "py" / "summary.json").read_text())["scenario"]["fmus"] == "python"
    bad = _cli("run", str(scenario), "--backend", "direct", "--out", str(tmp_path / "bad"))
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert bad.stderr.strip().splitlines() == [
        "wheelrail: error: scenario key `fmus` = \"standalone\" runs the fmu backend only, not backend = 'direct'"]

"""The builder and the modelDescription.xml it writes."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import fmpy
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmu_src.build import build_fmus
from wheelrail.model.fmu_variables import track_variables, vehicle_variables
from wheelrail.model.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("n", [1, 3, 4])
def test_validate_fmu_reports_nothing(fmu_build, n):
    built = fmu_build(n)
    assert validate_fmu(str(built.track)) == []
    assert validate_fmu(str(built.vehicle)) == []


def test_dump_is_clean(fmu_dir, capsys):
    for name in ("Track", "Vehicle"):
        fmpy.dump(str(fmu_dir / f"{name}.fmu"))
    out = capsys.readouterr().out
    assert "u_rail" in out and "w0" in out and "w[3]" in out


@pytest.mark.parametrize("name", ["Track", "Vehicle"])
def test_model_description(fmu_dir, name):
    md = read_model_description(str(fmu_dir / f"{name}.fmu"))
    table = track_variables(1) if name == "Track" else vehicle_variables(3)
    assert [v.name for v in md.modelVariables] == [v.name for v in table]
    units = {u.name for u in md.unitDefinitions}
    for var, row in zip(md.modelVariables, table):
        assert var.description, var.name
        assert var.unit == row.unit
        assert var.unit is None or var.unit in units
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    de, s = md.defaultExperiment, Scenario()  # the default scenario's step and end time
    grid = (float(de.startTime), float(de.stopTime), float(de.stepSize))
    assert grid == (0.0, s.run.tend, s.run.step) == (0.0, 0.6, 8e-5)
    assert "sample" in md.description and "step-end" in md.description


def test_output_dependencies(fmu_dir):
    def deps(path):
        md = read_model_description(str(path))
        return {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}, {
            u.variable.name for u in md.initialUnknowns}

    outputs, initial = deps(fmu_dir / "Track.fmu")
    assert outputs == {"w0": ["P"], "z": [], "u_rail": ["P"]}
    assert initial == {"w0", "z", "u_rail"}
    outputs, initial = deps(fmu_dir / "Vehicle.fmu")
    assert outputs == {name: ["u_rail"] for name in ("P", "w[1]", "w[2]", "w[3]")}
    assert initial == set(outputs)


def test_build_fmus_rejects_bad_n(tmp_path):
    with pytest.raises(ValueError, match="`n_masses`"):
        build_fmus(tmp_path, 0)


def test_build_leaves_the_process_clean(tmp_path):
    before = list(sys.path)
    build_fmus(tmp_path, 2)
    assert sys.path == before
    assert "wheelrail_track_slave" not in sys.modules and "wheelrail_vehicle_slave" not in sys.modules


def test_cli_builds_with_n_masses(tmp_path):
    run = subprocess.run(
        [sys.executable, "-m", "fmu_src.build", "--out", str(tmp_path), "--masses", "2"],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "Track.fmu").is_file()
    names = {v.name for v in read_model_description(str(tmp_path / "Vehicle.fmu")).modelVariables}
    assert {"m[1]", "m[2]", "k[1]", "c[1]", "w[2]"} <= names and "m[3]" not in names
    bad = subprocess.run(
        [sys.executable, "-m", "fmu_src.build", "--out", str(tmp_path), "--masses", "0"],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    assert bad.returncode == 2 and "`n_masses`" in bad.stderr


def test_fmus_run_from_their_own_resources(fmu_dir, tmp_path):
    """A host with numpy and scipy but without this project: the FMUs import the packages
    they carry in their resources."""
    script = textwrap.dedent(
        f"""
        import json, sys
        sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in type(f).__module__.lower()
                            and "editable" not in getattr(f, "__name__", "").lower()]
        sys.path_hooks[:] = [h for h in sys.path_hooks if "editable" not in repr(h).lower()]
        sys.path_importer_cache.clear()
        sys.path[:] = [p for p in sys.path if p not in ("", {str(ROOT)!r})]
        from fmpy import simulate_fmu
        res = {{}}
        for name, out in (("Track", ["w0", "u_rail"]), ("Vehicle", ["P", "w[1]"])):
            r = simulate_fmu({str(fmu_dir)!r} + "/" + name + ".fmu", stop_time=0.01, output=out)
            res[name] = [float(r[o][-1]) for o in out]
        res["files"] = {{m: sys.modules[m].__file__ for m in
                        ("track_model", "vehicle_model", "wheelrail", "wheelrail.cosim.component", "fmu_src")}}
        print(json.dumps(res))
        """
    )
    run = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    res = json.loads(run.stdout.strip().splitlines()[-1])
    for path in res["files"].values():
        assert not path.startswith(str(ROOT)) and "/resources/" in path, path
    assert all(abs(x) < 1e6 for x in res["Track"] + res["Vehicle"])
    assert res["Vehicle"][0] > 0.0

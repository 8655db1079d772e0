"""The command line: outputs of `run`, `list`, `build`, and one-line errors with exit code 2."""
from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from wheelrail.cli import main
from wheelrail.io.scenario_files import builtin, builtin_names

PAPER = [f"paper-fig{f}{c}" for f in (7, 8) for c in "abc"]


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "wheelrail.cli", *args], capture_output=True, text=True, timeout=300
    )


def test_list_names_every_builtin_with_one_line(capsys):
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == len(builtin_names())
    for name in PAPER + [p + "-dynamic" for p in PAPER] + ["paper-fig5", "paper-fig5-quasistatic"]:
        assert any(line.split()[0] == name for line in lines), name


def test_run_writes_timeseries_summary_and_plot(tmp_path, capsys):
    out = tmp_path / "fig7c"
    code = main(["run", "paper-fig7c", "--out", str(out), "--backend", "direct", "--tend", "0.25", "--step", "1e-4"])
    assert code == 0
    with open(out / "timeseries.csv") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    for col in ["t", "w0", "w1", "w2", "w3", "P", "z", "w0_bar", "w1_bar", "w2_bar", "w3_bar", "iterations"]:
        assert col in header
    data = np.array(rows[1:], dtype=float)
    assert data.shape[0] == 2501
    summ = json.loads((out / "summary.json").read_text())
    for key in ["P0", "w_static", "w0_bar_max", "w1_bar_max", "w2_bar_max", "w3_bar_max", "P_max",
                "contact_loss", "iterations_mean", "iterations_max", "steps", "wall_s", "scenario"]:
        assert key in summ, key
    s = builtin("paper-fig7c")
    assert summ["P0"] == pytest.approx(s.P0)
    assert summ["w_static"] == pytest.approx(s.w_static)
    col = {name: i for i, name in enumerate(header)}
    np.testing.assert_allclose(data[:, col["w0_bar"]], data[:, col["w0"]] / s.w_static, rtol=1e-12)
    assert summ["w0_bar_max"] == pytest.approx(data[:, col["w0_bar"]].max())
    assert summ["scenario"]["tend"] == 0.25 and summ["scenario"]["name"] == "paper-fig7c"
    assert summ["steps"] == 2500 and summ["contact_loss"] == []
    # the whole wait, in parts: the simulation is wall_s (stepping only); the parts add up to
    # no more than the total (which also holds the command's own overhead)
    t = summ["timings"]
    assert set(t) == {"resolve_s", "setup_s", "simulate_s", "postprocess_s", "write_s", "total_s"}
    assert all(v >= 0.0 for v in t.values()) and t["simulate_s"] == summ["wall_s"]
    assert sum(v for k, v in t.items() if k != "total_s") <= t["total_s"]
    assert f"in {t['total_s']:.2f} s" in capsys.readouterr().out.splitlines()[-1]
    png = (out / "plot.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_run_a_toml_scenario(tmp_path):
    f = tmp_path / "deep.toml"
    f.write_text('scenario = "paper-fig7c"\ne = 2e-3\ntend = 0.3\nstep = 1e-4\nbackend = "direct"\n')
    code = main(["run", str(f), "--out", str(tmp_path / "o"), "--no-plot"])
    assert code == 0
    summ = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summ["scenario"]["e"] == 2e-3
    # a 2 mm bump makes the undamped wheel jump (reference: tests/reference/monolithic.py)
    assert len(summ["contact_loss"]) >= 1


@pytest.mark.parametrize(
    "toml, needle",
    [
        ("vv = 3\n", "unknown scenario key `vv`"),
        ('contact = "glue"\n', "`contact` must be one of"),
        ("v = 700.0\n", "`v` must be"),
        ("m = [0.0, 1.0, 1.0]\n", "`m[1]` must be"),
        ('gravity = 3\n', "`gravity` must be"),
        ("tend = 0.10005\nstep = 1e-4\n", "whole number of steps"),
        ("e = -1\n", "`e` must be"),
        ("v = [1, 2\n", "invalid TOML"),
    ],
)
def test_bad_scenarios_give_one_line_and_exit_2(tmp_path, toml, needle):
    f = tmp_path / "bad.toml"
    f.write_text(toml)
    proc = run_cli("run", str(f), "--backend", "direct", "--out", str(tmp_path / "o"))
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip()
    assert needle in err and len(err.splitlines()) == 1 and "Traceback" not in err


@pytest.mark.parametrize(
    "args, needle",
    [
        (["run", "no-such-scenario"], "unknown scenario"),
        (["run", "paper-fig7c", "--step", "-1"], "--step"),
        (["run", "paper-fig7c", "--backend", "excel"], "--backend"),
        (["build", "--masses", "0"], "--masses"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(args, needle):
    proc = run_cli(*args)
    assert proc.returncode == 2
    err = proc.stderr.strip()
    assert needle in err and "Traceback" not in err


def test_build_writes_both_fmus(tmp_path):
    proc = run_cli("build", "--out", str(tmp_path), "--masses", "2")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "Track.fmu").is_file() and (tmp_path / "Vehicle.fmu").is_file()
    from fmpy import read_model_description

    names = {v.name for v in read_model_description(str(tmp_path / "Vehicle.fmu")).modelVariables}
    assert {"m[1]", "m[2]", "k[1]", "c[1]", "w[1]", "w[2]", "P", "u_rail"} <= names and "m[3]" not in names


#: batch vs direct: the tolerance of tests/test_batch.py (relative to each series' largest magnitude)
BATCH_RTOL = 1e-10


@pytest.mark.parametrize("name", ["paper-fig8c", "paper-fig7c-dynamic"])
def test_run_backend_batch_writes_what_direct_writes(name, tmp_path, capsys):
    outs = {}
    for backend in ("direct", "batch"):
        out = tmp_path / backend
        assert main(["run", name, "--out", str(out), "--backend", backend, "--tend", "0.05"]) == 0
        with open(out / "timeseries.csv") as f:
            rows = list(csv.reader(f))
        outs[backend] = (rows[0], np.array(rows[1:], dtype=float), json.loads((out / "summary.json").read_text()),
                         sorted(p.name for p in out.iterdir()))
    (h_d, d, s_d, files_d), (h_b, b, s_b, files_b) = outs["direct"], outs["batch"]
    assert files_b == files_d == ["plot.png", "summary.json", "timeseries.csv"]
    assert h_b == h_d and b.shape == d.shape
    scale = np.maximum(np.abs(d).max(axis=0), 1e-300)
    assert np.all(np.abs(b - d) <= BATCH_RTOL * scale), h_d
    assert s_b["scenario"] == {**s_d["scenario"], "backend": "batch"}
    assert s_b.keys() == s_d.keys()
    for key, value in s_d.items():
        if key in ("scenario", "wall_s") or not isinstance(value, (int, float)):
            continue
        assert s_b[key] == pytest.approx(value, rel=BATCH_RTOL, abs=0), key
    assert s_b["contact_loss"] == pytest.approx(s_d["contact_loss"], rel=BATCH_RTOL)

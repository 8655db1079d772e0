"""The command line under misuse (issue 11, point 5): one row per bad input, with the exit
code and the words the one-line message must contain.  Nothing is written for a refused
run, and no message is a traceback.

Rows run in-process through ``wheelrail.cli.main`` (fast); what needs a fresh process
(interrupts, startup) is in tests/test_interrupts.py.
"""
from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pytest

from conftest import RESILIENT_WHEEL_TOML
from wheelrail.cli import main

#: A resilient-wheel vehicle file with explicit static loads (for the G rows).
VEHICLE_WITH_G = """
dofs = ["body", "axle"]
wheel = "axle"
M = [6875.0, 1125.0]
K = [[1e6, -1e6], [-1e6, 1e6]]
C = [[1e4, -1e4], [-1e4, 1e4]]
G = {G}
"""


@dataclass(frozen=True)
class Row:
    """``args`` may hold "{tmp}"; ``setup(tmp)`` writes the files the row needs."""

    name: str
    args: tuple[str, ...]
    code: int
    words: tuple[str, ...]
    setup: Callable[[Path], None] = lambda tmp: None


def _write(name: str, text: str | bytes) -> Callable[[Path], None]:
    def setup(tmp: Path) -> None:
        path = tmp / name
        path.parent.mkdir(parents=True, exist_ok=True)
        (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)

    return setup


def _both(*setups: Callable[[Path], None]) -> Callable[[Path], None]:
    def setup(tmp: Path) -> None:
        for s in setups:
            s(tmp)

    return setup


def _garbage_fmus(tmp: Path) -> None:
    (tmp / "fmus").mkdir()
    (tmp / "fmus" / "Track.fmu").write_bytes(b"this is not a zip file")
    (tmp / "fmus" / "Vehicle.fmu").write_bytes(b"neither is this")


def _non_numeric_ssp(tmp: Path) -> None:
    """An exported SSP whose Track parameter v reads "fast"."""
    import re

    from wheelrail.io.ssp import export_ssp
    from wheelrail.io.scenario_files import builtin

    good = export_ssp(builtin("paper-fig8c"), tmp / "good.ssp")
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(tmp / "bad.ssp", "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                data = re.sub(rb'(name="v">\s*<ssv:Real value=")[^"]*"', rb'\1fast"', data)
                assert b'"fast"' in data
            dst.writestr(item, data)


DIRECT = ("--backend", "direct", "--no-plot")
ROWS = [
    Row("vehicle file with zero total static load", ("run", "{tmp}/s.toml", *DIRECT, "--out", "{tmp}/o"), 2,
        ("static loads must sum to > 0 N",),
        _both(_write("v.toml", VEHICLE_WITH_G.format(G="[0.0, 0.0]")),
              _write("s.toml", 'vehicle_file = "v.toml"\ntend = 0.01\n'))),
    Row("vehicle file with negative total static load", ("run", "{tmp}/s.toml", *DIRECT, "--out", "{tmp}/o"), 2,
        ("static loads must sum to > 0 N", "v.toml"),
        _both(_write("v.toml", VEHICLE_WITH_G.format(G="[-1000.0, -100.0]")),
              _write("s.toml", 'vehicle_file = "v.toml"\ntend = 0.01\n'))),
    Row("c = 0 on the dynamic track, direct backend", ("run", "{tmp}/s.toml", *DIRECT, "--out", "{tmp}/o"), 2,
        ("`c` must be > 0", "dynamic"), _write("s.toml", 'scenario = "paper-fig8c-dynamic"\nc = 0.0\n')),
    Row("c = 0 on the dynamic track, FMU backend", ("run", "{tmp}/s.toml", "--backend", "fmu", "--out", "{tmp}/o"), 2,
        ("`c` must be > 0", "dynamic"), _write("s.toml", 'scenario = "paper-fig8c-dynamic"\nc = 0.0\n')),
    Row("a binary TOML file", ("run", "{tmp}/s.toml", *DIRECT), 2, ("s.toml", "not UTF-8 text"),
        _write("s.toml", b"\x89PNG\r\n\x1a\n\xff\xfe\x00\x01")),
    Row("a binary profile CSV", ("run", "{tmp}/s.toml", *DIRECT, "--out", "{tmp}/o"), 2, ("p.csv", "not UTF-8 text"),
        _both(_write("p.csv", b"\xff\xfe\x00\x00binary"),
              _write("s.toml", 'irregularity = "profile"\nprofile_file = "p.csv"\ntend = 0.01\n'))),
    Row("a folder given as the scenario", ("run", "{tmp}/folder", *DIRECT), 2, ("folder", "is a folder"),
        lambda tmp: (tmp / "folder").mkdir()),
    Row("a .ssp that is not a zip archive", ("run", "{tmp}/x.ssp", *DIRECT), 2, ("x.ssp", "not an SSP archive"),
        _write("x.ssp", "<xml/>")),
    Row("a non-numeric SSP parameter", ("run", "{tmp}/bad.ssp", *DIRECT), 2,
        ("parameter 'v'", "fast", "ssv:Real", "bad.ssp"), _non_numeric_ssp),
    Row("garbage FMUs in --fmu-dir", ("run", "paper-fig8c", "--tend", "0.01", "--fmu-dir", "{tmp}/fmus",
                                      "--out", "{tmp}/o"), 2, ("Track.fmu", "is not an FMU"), _garbage_fmus),
    Row("--fmu-dir without the FMUs", ("run", "paper-fig8c", "--tend", "0.01", "--fmu-dir", "{tmp}",
                                       "--out", "{tmp}/o"), 2, ("--fmu-dir", "holds no Track.fmu")),
    Row("--step 1e-300", ("run", "paper-fig8c", "--step", "1e-300", *DIRECT, "--out", "{tmp}/o"), 2,
        ("steps would need", "GiB", "`step`")),
    Row("--tend 1e6", ("run", "paper-fig8c", "--tend", "1e6", *DIRECT, "--out", "{tmp}/o"), 2,
        ("steps would need", "GiB", "`tend`")),
    Row("run --out is a file", ("run", "paper-fig8c", "--tend", "0.01", *DIRECT, "--out", "{tmp}/f"), 2,
        ("--out", "is a file"), _write("f", "x")),
    Row("run --out below a file", ("run", "paper-fig8c", "--tend", "0.01", *DIRECT, "--out", "{tmp}/f/sub"), 2,
        ("--out", "is a file, not a folder"), _write("f", "x")),
    Row("build --out is a file", ("build", "--out", "{tmp}/f"), 2, ("--out", "is a file"), _write("f", "x")),
    Row("export-ssp --out is a folder", ("export-ssp", "paper-fig8c", "--out", "{tmp}/d.ssp"), 2,
        ("--out", "is a folder"), lambda tmp: (tmp / "d.ssp").mkdir()),
    Row("export-ssp --out another suffix", ("export-ssp", "paper-fig8c", "--out", "{tmp}/x.zip"), 2,
        ("--out", ".ssp")),
    Row("sweep --out is a file", ("sweep", "{tmp}/sw.toml", "--out", "{tmp}/f", "--no-progress"), 2,
        ("--out", "is a file"), _both(_write("f", "x"), _write("sw.toml", "[grid]\nv = [50.0]\n"))),
    Row("zero absolute tolerances", ("run", "{tmp}/s.toml", *DIRECT, "--out", "{tmp}/o"), 2,
        ("`atol_P` must be a finite number > 0 N",),
        _write("s.toml", "atol_P = 0.0\natol_u = 0.0\nrtol = 1e-300\ntend = 0.01\n")),
    Row("rtol with a stray unit", ("run", "{tmp}/s.toml", *DIRECT, "--out", "{tmp}/o"), 2,
        ("`rtol` must be a finite number >= 0, got -1.0",), _write("s.toml", "rtol = -1.0\n")),
    Row("--masses unreasonable", ("build", "--masses", "100000", "--out", "{tmp}"), 2,
        ("--masses must be an integer in 1..100",)),
    Row("unknown vehicle file", ("run", "{tmp}/s.toml", *DIRECT), 2, ("vehicle file", "nope.toml", "does not exist"),
        _write("s.toml", 'vehicle_file = "nope.toml"\n')),
    Row("vehicle file naming an unknown contact law", ("run", "{tmp}/s.toml", *DIRECT), 2,
        ("`contact` table", "glue"),
        _both(_write("v.toml", VEHICLE_WITH_G.format(G="[1.0, 1.0]") + '[contact]\nlaw = "glue"\n'),
              _write("s.toml", 'vehicle_file = "v.toml"\n'))),
    # every scenario key whose physics field has another name (wheelrail.model.scenario_keys.KEYS)
    Row("a negative vehicle dashpot names c_vehicle", ("run", "{tmp}/s.toml", *DIRECT, "--out", "{tmp}/o"), 2,
        ("scenario key `c_vehicle[1]` must be finite and >= 0",), _write("s.toml", "c_vehicle = [-23e3, 20e3]\n")),
    Row("too few vehicle dashpots names c_vehicle", ("run", "{tmp}/s.toml", *DIRECT, "--out", "{tmp}/o"), 2,
        ("`k` and `c_vehicle` must hold N-1 = 2 values",), _write("s.toml", "c_vehicle = [1.0]\n")),
    Row("an unknown contact law names contact", ("run", "{tmp}/s.toml", *DIRECT, "--out", "{tmp}/o"), 2,
        ("scenario key `contact` must be one of",), _write("s.toml", 'contact = "glue"\n')),
    Row("an unknown coupling names coupling", ("run", "{tmp}/s.toml", *DIRECT, "--out", "{tmp}/o"), 2,
        ("scenario key `coupling` must be one of",), _write("s.toml", 'coupling = "both"\n')),
    Row("run --backend batch with two wheels", ("run", "two-wheel-fig8c", "--backend", "batch", "--tend", "0.01",
                                                 "--out", "{tmp}/o"), 2,
        ("scenario key `vehicle_file`", "the batch backend runs vehicles with one wheel")),
    Row("an unknown key in a sweep file", ("sweep", "{tmp}/sw.toml", "--out", "{tmp}/o", "--no-progress"), 2,
        ("unknown scenario key `vv`",), _write("sw.toml", "[grid]\nvv = [50.0]\n")),
]


@pytest.mark.parametrize("row", ROWS, ids=[r.name for r in ROWS])
def test_misuse_gives_one_line_and_the_right_exit_code(row: Row, tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("WHEELRAIL_CACHE", str(tmp_path / "cache"))
    row.setup(tmp_path)
    code = main([a.replace("{tmp}", str(tmp_path)) for a in row.args])
    err = capsys.readouterr().err.strip()
    assert code == row.code, err
    assert len(err.splitlines()) == 1 and err.startswith("wheelrail: error:"), err
    for word in row.words:
        assert word in err, (word, err)
    assert not (tmp_path / "o").exists()  # a refused run writes nothing


@pytest.mark.parametrize("name, folder", [("../../x", "x"), ("/etc/absolute", "etc_absolute"), ("", "scenario"),
                                          ("..", "scenario")])
def test_the_default_output_folder_stays_inside_out(name: str, folder: str, tmp_path: Path, monkeypatch) -> None:
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    (work / "s.toml").write_text(f'name = "{name}"\ntend = 0.008\n')
    assert main(["run", "s.toml", *DIRECT]) == 0
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("summary.json"))
    assert written == [Path("a", "b", "out", folder, "summary.json")]


def test_a_relative_profile_file_is_relative_to_the_scenario_file(tmp_path: Path, monkeypatch) -> None:
    (tmp_path / "case").mkdir()
    (tmp_path / "case" / "p.csv").write_text("x, z\n0, 0\n1, -1e-4\n2, 0\n")
    (tmp_path / "case" / "s.toml").write_text('irregularity = "profile"\nprofile_file = "p.csv"\ntend = 0.02\n')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["run", str(tmp_path / "case" / "s.toml"), *DIRECT, "--out", "o"]) == 0
    summary = json.loads((elsewhere / "o" / "summary.json").read_text())
    assert summary["scenario"]["profile_file"] == str((tmp_path / "case" / "p.csv").resolve())


def test_outputs_follow_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        assert main(["run", "paper-fig8c", "--tend", "0.008", *DIRECT, "--out", str(tmp_path / "o")]) == 0
    finally:
        os.umask(old)
    for name in ("summary.json", "timeseries.csv"):
        assert (tmp_path / "o" / name).stat().st_mode & 0o777 == 0o644


def test_summary_json_is_strict_json(tmp_path: Path) -> None:
    assert main(["run", "paper-fig8c", "--tend", "0.008", *DIRECT, "--out", str(tmp_path / "o")]) == 0
    text = (tmp_path / "o" / "summary.json").read_text()
    json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in summary.json"))


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_an_unwritable_out_folder_is_refused_first(tmp_path: Path, capsys) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        assert main(["run", "paper-fig8c", *DIRECT, "--out", str(locked / "o")]) == 2
    finally:
        locked.chmod(0o755)
    assert "not writable" in capsys.readouterr().err


def test_a_sweep_whose_cases_all_fail_exits_1(tmp_path: Path, capsys) -> None:
    sweep = tmp_path / "sw.toml"
    sweep.write_text('backend = "direct"\ntend = 0.01\n[grid]\nv = [700.0, 800.0]\n')  # above v_cr
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "o"), "--workers", "1", "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "every case run failed (2)" in err


def test_an_unreachable_scheduler_leaves_no_folder(tmp_path: Path, capsys, monkeypatch) -> None:
    from wheelrail.sweep import executor

    monkeypatch.setattr(executor, "SCHEDULER_TIMEOUT_S", 2.0)  # the same refusal, without 30 s of waiting
    sweep = tmp_path / "sw.toml"
    sweep.write_text('backend = "direct"\ntend = 0.01\n[grid]\nv = [50.0]\n')
    out = tmp_path / "o"
    code = main(["sweep", str(sweep), "--out", str(out), "--scheduler", "tcp://127.0.0.1:9", "--no-progress"])
    assert code == 1 and not out.exists()
    assert "127.0.0.1:9" in capsys.readouterr().err


def test_vehicle_file_rows_use_the_shipped_example_by_name(tmp_path: Path) -> None:
    """(A control for the vehicle rows: the same scenario with a valid vehicle runs.)"""
    assert RESILIENT_WHEEL_TOML.is_file()
    (tmp_path / "s.toml").write_text('vehicle_file = "resilient_wheel_vehicle.toml"\ntend = 0.008\n')
    assert main(["run", str(tmp_path / "s.toml"), *DIRECT, "--out", str(tmp_path / "o")]) == 0

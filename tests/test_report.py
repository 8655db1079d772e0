"""`wheelrail report --quick` end to end (the CI check of issue 6): every figure, every row of
the claims table and every claims.json key is produced, and the numbers are finite and
consistent with a direct run of the same scenario."""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from wheelrail.cli import main
from wheelrail.cli.report import DEFAULT_OUT, new_report_folder
from wheelrail.errors import ScenarioError
from wheelrail.report.cases import QUICK_STEP
from wheelrail.report.markdown import FIGURES

TRACKS = ("quasi-static", "dynamic")
DAMPINGS = ("undamped", "damped")
PER_CASE_KEYS = (
    "hertz_vs_permanent_pct", "corrugation_contact_loss", "corrugation_contact_loss_s",
    "corrugation_rise_pct", "P_max_over_P0",
)
N_CLAIM_ROWS = 13
#: [s] the quick report (the module's fixture, timed with its first test) runs ~2 min on a quiet
#: 2-core machine, but 10 min and more beside other jobs: beyond the default 600 s.
pytestmark = pytest.mark.timeout(1800)


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    """The quick report as a user runs it, without --out: into ./wheelrail-report."""
    cwd = tmp_path_factory.mktemp("report")
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(cwd)
        assert main(["report", "--quick"]) == 0
    assert (cwd / DEFAULT_OUT / "claims.json").is_file() and not list(cwd.glob(f"{DEFAULT_OUT}-*"))
    return cwd / DEFAULT_OUT


@pytest.fixture(scope="module")
def claims(report) -> dict:
    return json.loads((report / "claims.json").read_text())


@pytest.fixture(scope="module")
def markdown(report) -> str:
    return (report / "paper-reproduction.md").read_text()


def _numbers(x, path=""):
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _numbers(v, f"{path}/{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _numbers(v, f"{path}[{i}]")
    elif isinstance(x, (int, float)) and not isinstance(x, bool):
        yield path, x


def test_every_figure_as_png_and_svg(report, claims):
    for stem, _ in FIGURES:
        png, svg = report / f"{stem}.png", report / f"{stem}.svg"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", stem
        assert b"<svg" in svg.read_bytes()[:2000], stem
        assert png.name in claims["figures"] and svg.name in claims["figures"]
    for stem in ("fig5", "fig7-quasi-static", "fig7-dynamic", "fig8-quasi-static", "fig8-dynamic"):
        assert (report / f"{stem}.png").stat().st_size > 20_000


def test_every_claims_table_row(markdown):
    ids = re.findall(r"^\| (C\d+) \|", markdown, flags=re.M)
    assert ids == [f"C{i}" for i in range(1, N_CLAIM_ROWS + 1)]
    for row in re.findall(r"^\| C\d+ \|.*$", markdown, flags=re.M):
        assert row.count("|") == 7 and "nan" not in row.lower(), row
    for heading in ("## The paper's statements beside ours", "## Definitions", "## Where the numbers differ, and why",
                    "## Parameter study", "### Corrugation wavelength", "### Corrugation depth",
                    "### Smallest depth that loses contact", "### Which setup would produce the paper's behaviour"):
        assert heading in markdown
    for stem, _ in FIGURES:
        assert f"]({stem}.png)" in markdown


def test_every_claims_key(claims):
    for t in TRACKS:
        for d in DAMPINGS:
            c = claims[t][d]
            for key in PER_CASE_KEYS:
                assert key in c, (t, d, key)
            assert isinstance(c["corrugation_contact_loss"], bool)
            assert c["corrugation_contact_loss"] == (c["corrugation_contact_loss_s"] > 0)
    assert claims["fig7c_wall_s"] > 0
    study = claims["parameter_study"]
    for key in ("rows", "critical_depth", "reproduces_contact_loss", "wavelengths"):
        assert key in study
    dims = {(r["dimension"], r["track_model"], r["damping"]) for r in study["rows"]}
    for dim in ("wavelength", "depth", "sign", "gravity", "initial"):
        for t in TRACKS:
            for d in DAMPINGS:
                assert (dim, t, d) in dims
    lams = {r["value"] for r in study["rows"] if r["dimension"] == "wavelength"}
    assert {1.0, 0.5, 0.2, 0.1} <= lams
    assert all(r["status"] == "ok" for r in study["rows"])
    assert len(study["critical_depth"]) == 4


def test_numbers_are_finite_and_consistent(claims):
    for path, x in _numbers(claims):
        assert math.isfinite(x), path
    for t in TRACKS:
        for d in DAMPINGS:
            c = claims[t][d]
            assert c["P_max_over_P0"] >= 1.0 > c["P_min_over_P0"] >= 0.0
            assert c["corrugation_contact_loss"] == (c["P_min_over_P0"] <= 0.0)
            assert c["approach_to_one"]["a"]["max_dev"] >= 0.0
    for r in claims["parameter_study"]["rows"]:
        assert r["contact_loss"] == (r["contact_loss_s"] > 0) == (r["P_min_over_P0"] <= 0.0)
    # the sampled profile with the printed sign reproduces the built-in corrugation
    rows = claims["parameter_study"]["rows"]
    for t in TRACKS:
        for d in DAMPINGS:
            def row(dimension, value):  # noqa: ANN001, ANN202
                return next(r for r in rows if (r["dimension"], r["value"], r["track_model"], r["damping"]) == (
                    dimension, value, t, d))

            a, b = row("wavelength", 1.0), row("sign", "printed-profile")
            assert b["P_min_over_P0"] == pytest.approx(a["P_min_over_P0"], abs=2e-3)
            assert b["P_max_over_P0"] == pytest.approx(a["P_max_over_P0"], abs=2e-3)
    # the dynamic track reproduces the finite-beam reference of Fig. 5
    assert max(claims["fig5"]["dynamic"]["w0_max_abs_diff"], claims["fig5"]["dynamic"]["w1_max_abs_diff"]) < 1e-2


def test_quasi_static_fig7c_matches_a_direct_run(claims):
    from wheelrail.run import run_scenario
    from wheelrail.io.scenario_files import builtin

    s = builtin("paper-fig7c").replace(step=QUICK_STEP)
    r = run_scenario(s, backend="direct").result
    W = (r.t >= 0.2 - 1e-9) & (r.t <= 0.4 + 1e-9)
    c = claims["quasi-static"]["undamped"]
    assert c["corrugation_contact_loss"] == bool(np.any(r.P[0, W] <= 0.0))
    assert c["P_max_over_P0"] == pytest.approx(float(np.max(r.P[0, W])) / s.P0, rel=1e-9)
    assert c["P_min_over_P0"] == pytest.approx(float(np.min(r.P[0, W])) / s.P0, rel=1e-9, abs=1e-12)
    assert claims["fig7c_timing"]["quasi-static"]["fmu_vs_direct_max_abs_diff_bar"] < 1e-9


def test_bad_workers_is_a_usage_error(tmp_path, capsys):
    assert main(["report", "--out", str(tmp_path), "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err


def test_without_out_a_new_folder_never_an_existing_one(tmp_path, monkeypatch, capsys):
    (tmp_path / DEFAULT_OUT).mkdir()
    (tmp_path / DEFAULT_OUT / "claims.json").write_text("{}")  # an earlier report: kept as it is
    (tmp_path / f"{DEFAULT_OUT}-3").mkdir()
    made = [new_report_folder(tmp_path) for _ in range(2)]
    assert [p.name for p in made] == [f"{DEFAULT_OUT}-2", f"{DEFAULT_OUT}-4"] and all(p.is_dir() for p in made)
    assert (tmp_path / DEFAULT_OUT / "claims.json").read_text() == "{}"
    before = sorted(p.name for p in tmp_path.iterdir())

    def fails(config):  # noqa: ANN001, ANN202 -- a report that fails before it writes anything
        assert config.out_dir == tmp_path / f"{DEFAULT_OUT}-5"
        raise ScenarioError("no cores today")

    monkeypatch.setattr("wheelrail.report.generate.generate_report", fails)
    monkeypatch.chdir(tmp_path)
    assert main(["report", "--quick"]) == 2 and "no cores today" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # and leaves no empty folder behind

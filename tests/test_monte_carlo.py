"""Monte Carlo over realisations (issue 13): the seeds axis of sweep files and
``wheelrail stats`` (wheelrail/sweep/stats.py), checked against numpy and scipy directly."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import binomtest

from wheelrail.cli import main
from wheelrail.errors import ScenarioError
from wheelrail.sweep.spec import expand, parse_sweep
from wheelrail.sweep.stats import clopper_pearson, group_stats, stats_table

BASE = {"scenario": "paper-fig8c-dynamic", "irregularity": "psd", "initial": "static"}


def test_seeds_axis_in_grid_and_random() -> None:
    spec = parse_sweep({**BASE, "grid": {"psd": ["fra-4", "fra-5"], "seed": {"count": 3, "start": 5}}})
    cases = expand(spec)
    assert [dict(c.params) for c in cases][:3] == [{"psd": "fra-4", "seed": s} for s in (5, 6, 7)]
    assert len(cases) == 6 and {c.scenario["seed"] for c in cases} == {5, 6, 7}
    spec = parse_sweep({**BASE, "psd": "fra-5", "random": {"samples": 2, "seed": {"count": 4},
                                                          "v": {"min": 60.0, "max": 100.0}}})
    cases = expand(spec)
    assert len(cases) == 8 and spec.param_keys == ("v", "seed")
    assert len({c.scenario["v"] for c in cases}) == 2 and {c.scenario["seed"] for c in cases} == {0, 1, 2, 3}
    same = parse_sweep({**BASE, "grid": {"psd": ["fra-4"], "seed": [5, 6, 7]}})  # a list works too
    assert [c.scenario["seed"] for c in expand(same)] == [5, 6, 7]


@pytest.mark.parametrize("value, word", [({"count": 0}, "count must be an integer >= 1"),
                                         ({"count": 2, "start": -1}, "start must be an integer >= 0"),
                                         ({"number": 3}, "{count = N")])
def test_bad_seeds_axis(value, word) -> None:
    with pytest.raises(ScenarioError, match=word):
        parse_sweep({**BASE, "grid": {"psd": ["fra-4"], "seed": value}})


def test_clopper_pearson_is_scipys_exact_interval() -> None:
    for k, n in ((0, 100), (5, 100), (100, 100), (1, 3), (37, 400)):
        ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
        assert clopper_pearson(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_group_statistics_against_numpy() -> None:
    """Synthetic rows: two groups of 50 realisations; P0 is the row's (98.1 kN)."""
    rng = np.random.default_rng(1)
    rows = []
    for psd in ("fra-4", "fra-5"):
        for seed in range(50):
            pmax, pmin = rng.uniform(1.2, 2.0), rng.uniform(-0.1, 0.9)
            rows.append({"psd": psd, "seed": seed, "status": "ok", "P0": 98100.0, "P_max": pmax * 98100.0,
                         "P_min": max(pmin, 0.0) * 98100.0, "contact_loss_s": 1e-3 if pmin <= 0 else 0.0,
                         "scenario": {"irregularity": "psd", "psd": psd, "seed": seed}})
    rows.append({"psd": "fra-5", "seed": 99, "status": "error", "scenario": {}})
    stats = group_stats(rows, ("psd", "seed"))
    assert [g.group for g in stats] == [(("psd", "fra-4"),), (("psd", "fra-5"),)]
    for g, psd in zip(stats, ("fra-4", "fra-5")):
        mine = [r for r in rows if r["psd"] == psd and r["status"] == "ok"]
        pmax = np.array([r["P_max"] for r in mine]) / 98100.0
        s = g.summary(g.P_max)
        assert s["mean"] == pytest.approx(pmax.mean(), rel=1e-12)
        assert s["std"] == pytest.approx(pmax.std(ddof=1), rel=1e-12)
        assert s["q95"] == pytest.approx(np.percentile(pmax, 95), rel=1e-12)
        k = sum(r["contact_loss_s"] > 0 for r in mine)
        assert g.losses == k and g.p_loss[0] == pytest.approx(k / 50)
    assert stats[1].errors == 1 and stats[1].n == 50
    assert "fra-5 | 50 (1 errors)" in stats_table(stats)
    with pytest.raises(ScenarioError, match="--by v: not a swept key"):
        group_stats(rows, ("psd", "seed"), by=["v"])
    old = [{k: v for k, v in r.items() if k != "P0"} for r in rows]  # a row of an earlier wheelrail
    with pytest.raises(ScenarioError, match="has no static load P0"):
        group_stats(old, ("psd", "seed"))


def test_a_small_monte_carlo_end_to_end(tmp_path: Path, capsys) -> None:
    """2 classes x 3 seeds, 0.05 s each: the sweep, then ``wheelrail stats`` writes its files;
    the better class gives the smaller peaks (the realisations of a class differ)."""
    sweep = tmp_path / "mc.toml"
    sweep.write_text('scenario = "paper-fig8c"\nirregularity = "psd"\ninitial = "static"\ntend = 0.05\n'
                     '[grid]\npsd = ["fra-3", "fra-6"]\nseed = {count = 3}\n')
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out), "--workers", "1", "--backend", "direct",
                 "--no-progress", "--format", "csv"]) == 0
    capsys.readouterr()
    assert main(["stats", str(out)]) == 0
    table = capsys.readouterr().out
    assert "psd = fra-3 | 3 |" in table and "psd = fra-6 | 3 |" in table
    assert {p.name for p in out.iterdir()} >= {"stats.csv", "stats.md", "exceedance.png"}
    with open(out / "stats.csv") as f:
        rows = {r["psd"]: r for r in csv.DictReader(f)}
    assert float(rows["fra-6"]["P_max_over_P0_mean"]) < float(rows["fra-3"]["P_max_over_P0_mean"])
    assert float(rows["fra-3"]["P_max_over_P0_std"]) > 0
    assert main(["stats", str(out), "--by", "v"]) == 2
    assert "not a swept key" in capsys.readouterr().err
    assert main(["stats", str(tmp_path)]) == 2  # not a sweep folder

"""`wheelrail sweep --backend batch` (issue 14): compatible cases in batches, one Dask task per
batch; every row equals the direct backend's, invalid and non-converging cases are error rows
that stop nobody, the progress bar counts cases, resume skips finished cases whatever the
batch size, a killed worker's batch is retried, and bad options are one-line errors."""
from __future__ import annotations

import functools
import math
import os
import signal
import sys
from pathlib import Path

import pytest

from wheelrail.cli import main
from wheelrail.io.scenario_files import from_dict
from wheelrail.sweep.batch import plan_batches, run_batch_records
from wheelrail.sweep.cases import METRIC_KEYS, run_case
from wheelrail.sweep.run import SweepOptions, run_sweep
from wheelrail.sweep.spec import expand, parse_sweep
from wheelrail.sweep.store import StoreFormat, read_results

SHORT = {"scenario": "paper-fig8c", "tend": 0.04, "x_z1": 1.0}
GRID = {"v": [60.0, 700.0, 100.0], "wavelength": [1.0, 0.1], "contact": ["hertz", "linear"], "max_iterations": [50, 3]}


def test_batch_sweep_rows_equal_direct_runs_and_resume(tmp_path, capfd):
    spec = parse_sweep({**SHORT, "grid": GRID}, name="mix")
    out = tmp_path / "out"
    options = SweepOptions(out, StoreFormat.CSV, backend="batch", workers=2, batch_size=5, progress=True)
    report = run_sweep(spec, options)
    assert report.total == 24 and report.ok + report.warnings + report.errors == 24
    assert "24/24" in capfd.readouterr().err  # the bar counts cases, not batches
    rows, _ = read_results(out)
    assert len(rows) == 24 and len({r["worker"] for r in rows}) == 2
    for row in rows:
        scenario = {**row["scenario"], "backend": "direct"}
        ref = run_case(scenario)
        assert row["status"] == ref["status"], row["scenario"]
        assert row["error"] == ref["error"]
        for key in METRIC_KEYS:
            if key == "wall_s":
                continue
            if key not in ref:  # an error: no metrics (NaN, or None in an int column)
                assert row[key] is None or math.isnan(row[key]), key
            else:
                assert row[key] == pytest.approx(ref[key], rel=1e-10, abs=0), key
        assert (out / "cases" / f"{row['case_id']}.toml").is_file()
    statuses = {(r["v"], r["max_iterations"]): r["status"] for r in rows}
    assert statuses[(700.0, 50)] == "error" and statuses[(60.0, 50)] == "ok"
    assert any("ConvergenceError" in r["error"] for r in rows)  # failed in its batch, the others ran on
    # resume: nothing to do; a longer grid with another batch size runs only the new cases
    again = run_sweep(spec, SweepOptions(out, StoreFormat.CSV, backend="batch", workers=2, progress=False))
    assert (again.skipped, again.ok + again.errors) == (24, 0)
    longer = parse_sweep({**SHORT, "grid": {**GRID, "v": [*GRID["v"], 80.0]}}, name="mix")
    more = run_sweep(longer, SweepOptions(out, StoreFormat.CSV, backend="batch", workers=2, batch_size=3,
                                          progress=False))
    assert more.skipped == 24 and more.ok + more.warnings + more.errors == 8 and len(read_results(out)[0]) == 32
    # a contact-loss map of one slice
    png = tmp_path / "map.png"
    assert main(["plot-sweep", str(out), "--x", "v", "--y", "wavelength", "--metric", "P_max",
                 "--where", "contact=hertz", "--where", "max_iterations=50", "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["plot-sweep", str(out), "--x", "v", "--y", "wavelength", "--metric", "P_max", "--where", "e=5"]) == 2
    assert "matches no row" in capfd.readouterr().err


def test_batches_group_compatible_cases():
    spec = parse_sweep({**SHORT, "grid": {"v": [60.0, 80.0, 100.0], "track_model": ["quasi-static", "dynamic"]}})
    cases = expand(spec.with_overrides(backend="batch"))
    batches = plan_batches(cases, batch_size=2)
    assert sorted(len(b) for b in batches) == [1, 1, 2, 2]
    assert all(len({c.scenario["track_model"] for c in b}) == 1 for b in batches)
    records = run_batch_records([dict(cases[0].scenario), {**cases[1].scenario, "v": 900.0}])
    assert records[0]["status"] == "ok" and records[1]["status"] == "error" and "v_cr" in records[1]["error"]


def _kill_worker_once(scenarios: list, fmu_dir: str | None, device: str, marker_dir: str) -> list:
    """A batch function that SIGKILLs its worker the first time it gets the batch holding v = 80."""
    marker = Path(marker_dir) / "killed"
    if any(s["v"] == 80.0 for s in scenarios) and not marker.exists():
        marker.write_text(f"{os.getpid()}\n")
        os.kill(os.getpid(), signal.SIGKILL)
    return run_batch_records(scenarios, fmu_dir, device)


def test_worker_killed_mid_batch_is_retried(tmp_path):
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers cannot import this file
    spec = parse_sweep({**SHORT, "tend": 0.02, "grid": {"v": [60.0, 80.0, 100.0, 120.0]}})
    hook = functools.partial(_kill_worker_once, marker_dir=str(tmp_path))
    out = tmp_path / "out"
    report = run_sweep(spec, SweepOptions(out, backend="batch", batch_size=2, workers=2, retries=1, progress=False),
                       batch_fn=hook)
    assert (report.ok, report.errors) == (4, 0) and (tmp_path / "killed").is_file()
    assert {r["v"] for r in read_results(out)[0]} == {60.0, 80.0, 100.0, 120.0}


@pytest.mark.parametrize("args, words", [
    (["--backend", "batch", "--batch-size", "0"], "--batch-size must be an integer >= 1"),
    (["--backend", "direct", "--batch-size", "4"], "--batch-size and --device apply to --backend batch"),
])
def test_bad_batch_options_are_one_line_errors(tmp_path, capsys, args, words):
    sweep = tmp_path / "s.toml"
    sweep.write_text('scenario = "paper-fig8c"\ntend = 0.01\n[grid]\nv = [60.0]\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "o"), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_gpu_device_without_cupy_is_a_one_line_error(tmp_path, capsys):
    from wheelrail.cosim.batch.device import gpu_available

    if gpu_available():
        pytest.skip("a GPU is available here")
    sweep = tmp_path / "s.toml"
    sweep.write_text('scenario = "paper-fig8c"\ntend = 0.01\n[grid]\nv = [60.0]\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "o"), "--backend", "batch", "--device", "gpu"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--device gpu" in err and "\n" not in err and not (tmp_path / "o").exists()


def test_a_batch_scenario_runs_from_the_command_line(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text('scenario = "paper-fig8c"\ntend = 0.02\nbackend = "batch"\n')
    assert main(["run", str(scenario), "--out", str(tmp_path / "r"), "--no-plot"]) == 0
    assert from_dict({"scenario": "paper-fig8c", "backend": "batch"}).run.backend == "batch"

"""Parameter sweeps on Dask distributed: expansion, the append-only store, equality with
serial runs, failing cases, killed workers, kill/Ctrl-C and resume, plot-sweep.

Cases are short (tend 0.02-0.1 s, direct backend) so the file runs in well under a minute
on 2 cores; most of the time is Dask starting local clusters.
"""
from __future__ import annotations

import functools
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib  # type: ignore[no-redef]

from wheelrail.cli import main
from wheelrail.io.results import summary
from wheelrail.run import run_scenario
from wheelrail.io.scenario_files import from_dict, load_toml
from wheelrail.sweep.run import METRIC_KEYS, SweepOptions, run_case, run_sweep
from wheelrail.sweep.spec import case_id, expand, load_sweep, parse_sweep, scenario_toml
from wheelrail.sweep.store import CsvStore, StoreFormat, columns_for, read_results

ISSUE_EXAMPLE = """\
scenario = "paper-fig8c"
tend = 0.3
[grid]
v = [60.0, 100.0]
wavelength = [1.0, 0.1]
"""
#: Short cases whose corrugation (from x = 1 m) is reached within tend, so cases differ.
SHORT = {"tend": 0.04, "x_z1": 1.0, "backend": "direct"}
V_CR = 622.125  # m/s, critical speed of the Table 1 track: v above it is an invalid case


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def by_id(rows: list[dict]) -> dict[str, dict]:
    return {r["case_id"]: r for r in rows}


# -- sweep files -----------------------------------------------------------------------------
def test_issue_example_parses_to_four_cases(tmp_path):
    spec = load_sweep(write(tmp_path / "study.toml", ISSUE_EXAMPLE))
    cases = expand(spec)
    assert [dict(c.params) for c in cases] == [
        {"v": 60.0, "wavelength": 1.0}, {"v": 60.0, "wavelength": 0.1},
        {"v": 100.0, "wavelength": 1.0}, {"v": 100.0, "wavelength": 0.1},
    ]
    for c in cases:
        scn = from_dict(c.scenario)  # every case is a valid scenario ...
        assert scn.name == "paper-fig8c" and scn.run.tend == 0.3 and scn.irregularity.kind == "corrugation"
        assert scn.to_dict() == dict(c.scenario)  # ... whose dict is the one hashed
        assert c.case_id == case_id(scn.to_dict())
    assert len({c.case_id for c in cases}) == 4
    assert [c.case_id for c in expand(load_sweep(tmp_path / "study.toml"))] == [c.case_id for c in cases]


@pytest.mark.parametrize(
    "text, message",
    [
        ('scenario = "paper-fig8c"\n[grid]\nwavelenght = [1.0]\n',
         "unknown scenario key `wavelenght`; did you mean `wavelength`?"),
        ('scenario = "paper-fig8c"\n[grid]\nvelocity = [1.0]\n',
         "unknown scenario key `velocity`; allowed keys: name, description, E,"),
        ('scenario = "paper-fig8c"\n[grid]\nv = ["fast"]\n', "scenario key `v` must be a number"),
        ('scenario = "paper-fig8c"\n[grid]\nv = 60.0\n', "`v` must be a non-empty list"),
        ('scenario = "paper-fig8c"\n[grid]\ncontact = ["hertz", "glue"]\n', "`contact` must be one of"),
        ('scenario = "paper-fig8c"\ntend = "long"\n', "scenario key `tend` must be a number"),
        ('scenario = "nope"\n', "unknown scenario 'nope'"),
        ('[grid]\nv = [1.0]\n[random]\nsamples = 2\nv = {min = 1.0, max = 2.0}\n', "either [grid] or [random]"),
        ('[random]\nv = {min = 1.0, max = 2.0}\n', "`samples` is required"),
        ('[random]\nsamples = 3\nv = {min = 2.0, max = 1.0}\n', "min <= max"),
        ('[random]\nsamples = 3\ncontact = {min = 2.0, max = 1.0}\n', "not a number key"),
        ('[grid]\nstatus = [{v = 60.0}]\n', "names a results column"),
        ('[sweep]\nv = 1\n', "unknown table [sweep]"),
    ],
)
def test_bad_sweep_files_give_one_line_errors(tmp_path, capsys, text, message):
    path = write(tmp_path / "bad.toml", text)
    with pytest.raises(ValueError, match=None) as info:
        load_sweep(path)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wheelrail: error:") and err.count("\n") == 1


def test_random_sampling_is_seeded_and_stable(tmp_path):
    text = """scenario = "paper-fig8c"
[random]
samples = {n}
seed = 7
v = {{min = 40.0, max = 120.0}}
wavelength = {{min = 0.05, max = 2.0, log = true}}
max_iterations = {{min = 20, max = 30}}
contact = ["hertz", "linear"]
"""
    a = expand(parse_sweep(tomllib.loads(text.format(n=20))))
    b = expand(parse_sweep(tomllib.loads(text.format(n=30))))
    assert len(a) == 20 and [c.case_id for c in b[:20]] == [c.case_id for c in a]  # more samples extend
    for c in a:
        p = dict(c.params)
        assert 40.0 <= p["v"] <= 120.0 and 0.05 <= p["wavelength"] <= 2.0
        assert isinstance(p["max_iterations"], int) and 20 <= p["max_iterations"] <= 30
        assert p["contact"] in ("hertz", "linear")
    assert {dict(c.params)["contact"] for c in a} == {"hertz", "linear"}


def test_linked_axis_sets_keys_together():
    spec = parse_sweep({
        "scenario": "paper-fig8c",
        "grid": {"v": [60.0, 100.0], "vehicle": [
            {"label": "light", "m": [900.0, 1500.0, 5000.0]}, {"label": "heavy", "m": [1200.0, 2500.0, 8000.0]},
        ]},
    })
    cases = expand(spec)
    assert [dict(c.params)["vehicle"] for c in cases] == ["light", "heavy", "light", "heavy"]
    assert cases[1].scenario["m"] == [1200.0, 2500.0, 8000.0] and cases[1].scenario["v"] == 60.0
    for key in ("m", "v"):  # --backend-style overrides of a swept key are refused
        with pytest.raises(ValueError, match=f"`{key}` is swept"):
            spec.with_overrides(**{key: 1.0})


def test_case_toml_round_trips(tmp_path):
    case = expand(parse_sweep({"scenario": "paper-fig8c", "description": 'quote " and é', "grid": {"v": [60.0]}}))[0]
    path = write(tmp_path / "case.toml", scenario_toml(case.scenario, ["header"]))
    assert load_toml(path).to_dict() == dict(case.scenario)


# -- the store -------------------------------------------------------------------------------
def test_csv_store_drops_torn_lines_and_repairs_the_tail(tmp_path):
    store = CsvStore(tmp_path / "results.csv", columns_for(()))
    store.prepare()
    for i in range(3):
        store.append({"case_id": f"id{i}", "status": "ok", "error": "", "P_max": 1.5 + i, "scenario": {"v": 1.0}})
    data = store.path.read_bytes()
    store.path.write_bytes(data[:-7])  # a write cut short by a kill
    assert set(store.statuses()) == {"id0", "id1"}
    lines = data.split(b"\n")
    store.path.write_bytes(b"\n".join([lines[0], lines[1].replace(b"1.5", b"9.5"), lines[2], b""]))  # corrupt
    assert set(store.statuses()) == {"id1"}
    store.path.write_bytes(data[:-7])
    store.prepare()  # the next writer cuts the torn tail off before it appends
    store.append({"case_id": "id9", "status": "error", "error": "a\nb", "scenario": {}})
    rows = store.rows()
    assert [r["case_id"] for r in rows] == ["id0", "id1", "id9"]
    assert rows[2]["error"] == "a b" and math.isnan(rows[2]["P_max"]) and rows[0]["scenario"] == {"v": 1.0}
    store.append({"case_id": "id9", "status": "ok", "error": "", "scenario": {}})  # a retried case
    assert [r["status"] for r in store.rows()] == ["ok", "ok", "ok"] and store.statuses()["id9"] == "ok"


def _parquet_rows(n: int, status: str = "ok") -> list[dict]:
    return [{"case_id": f"id{i:05d}", "status": status, "error": "", "P0": 98100.0, "P_max": 1.5e5 + i,
             "steps": i, "scenario": {"v": float(i)}} for i in range(n)]


def _parquet_store(path: Path):
    from wheelrail.sweep.parquet_store import ParquetStore
    from wheelrail.sweep.store import columns_for

    store = ParquetStore(path, columns_for(()))
    store.prepare()
    return store


def test_parquet_store_writes_a_part_per_append_and_merges_them(tmp_path, monkeypatch):
    """One-case appends (a sweep whose cases finish one at a time) leave a few files, not one
    per case: with PART_FAN = 4 and full parts of 64 rows, 100 appends leave 64 | 16 16 | 4;
    a batch is one part; the rows read back in order, bit for bit; a later row of a case wins."""
    from wheelrail.sweep import parquet_store

    monkeypatch.setattr(parquet_store, "PART_FAN", 4)
    monkeypatch.setattr(parquet_store, "MAX_PART_ROWS", 64)
    store = _parquet_store(tmp_path / "results.parquet")
    rows = _parquet_rows(100)
    for row in rows:
        store.append(row)
    assert [p.rows for p in store._parts] == [64, 16, 16, 4] and len(list(store.path.iterdir())) == 4
    got = store.rows()
    assert [r["case_id"] for r in got] == [r["case_id"] for r in rows]
    assert all(g["P_max"] == r["P_max"] and g["steps"] == r["steps"] and g["scenario"] == r["scenario"]
               for g, r in zip(got, rows))
    store.append_many(_parquet_rows(70, status="error"))  # a batch, full: it takes in the small parts
    assert [p.rows for p in store._parts] == [64, 106] and len(list(store.path.iterdir())) == 2
    statuses = store.statuses()
    assert len(store.rows()) == 100 and all(statuses[f"id{i:05d}"] == ("error" if i < 70 else "ok") for i in range(100))
    assert store.done_ids() == {r["case_id"] for r in rows}


def test_parquet_store_survives_a_merge_killed_before_it_removed_its_parts(tmp_path, monkeypatch):
    from wheelrail.sweep import parquet_store

    monkeypatch.setattr(parquet_store, "PART_FAN", 4)
    store = _parquet_store(tmp_path / "results.parquet")
    rows = _parquet_rows(4)
    for row in rows[:3]:
        store.append(row)
    with monkeypatch.context() as m:
        def killed(self, missing_ok=False):  # noqa: ANN001, ANN202 -- the merged part is durable, its parts not yet gone
            raise KeyboardInterrupt

        m.setattr(Path, "unlink", killed)
        with pytest.raises(KeyboardInterrupt):
            store.append(rows[3])
    assert len(list(store.path.iterdir())) == 5  # the merged part and the four it holds
    assert [r["case_id"] for r in store.rows()] == [r["case_id"] for r in rows]  # each once
    again = _parquet_store(store.path)  # the next writer finishes the merge
    assert [p.name for p in store.path.iterdir()] == ["part-00000001-00000004.parquet"]
    again.append(_parquet_rows(5)[4])
    assert len(again.rows()) == 5


def test_parquet_store_reads_the_one_case_parts_of_earlier_versions(tmp_path):
    """Before part files per batch, a part per case: ``part-<case_id>.parquet``, and no P0
    column.  Such a folder is still read (P0 NaN; stats then says why it cannot run), but not
    resumed."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from wheelrail.sweep.store import open_store

    out = tmp_path / "old"
    folder = out / "results.parquet"
    folder.mkdir(parents=True)
    columns = [(c.name, c.kind) for c in columns_for(()) if c.name != "P0"]
    for row in _parquet_rows(3):
        pq.write_table(pa.Table.from_pylist([{k: row.get(k) for k, _ in columns} | {"scenario": "{}"}]),
                       folder / f"part-{row['case_id']}.parquet")
    (out / "sweep.json").write_text(json.dumps({"manifest_version": 1, "format": "parquet", "columns": columns,
                                                "param_keys": []}))
    rows, _ = read_results(out)
    assert sorted(r["case_id"] for r in rows) == ["id00000", "id00001", "id00002"]
    assert all(r["P_max"] == 1.5e5 + i for i, r in enumerate(sorted(rows, key=lambda r: r["case_id"])))
    with pytest.raises(ValueError, match="earlier wheelrail .*no P0.*use another --out"):
        open_store(out, StoreFormat.PARQUET, (), {})
    assert main(["stats", str(out)]) == 2


# -- running -------------------------------------------------------------------------------
def eight_cases(tmp_path: Path) -> Path:
    return write(tmp_path / "eight.toml", """scenario = "paper-fig8c"
tend = 0.04
x_z1 = 1.0
[grid]
v = [60.0, 100.0]
wavelength = [1.0, 0.2]
e = [0.2e-3, 0.5e-3]
""")


def test_eight_cases_on_two_workers_equal_serial_runs(tmp_path):
    spec = load_sweep(eight_cases(tmp_path))
    out = tmp_path / "out"
    report = run_sweep(spec, SweepOptions(out, StoreFormat.PARQUET, backend="direct", workers=2, progress=False))
    assert (report.total, report.ok, report.errors) == (8, 8, 0)
    rows, keys = read_results(out)
    assert keys == ("v", "wavelength", "e") and len(rows) == 8
    rows = by_id(rows)
    cases = expand(spec.with_overrides(backend="direct"))
    assert set(rows) == {c.case_id for c in cases}
    assert len({r["worker"] for r in rows.values()}) == 2  # both workers took cases
    assert len({r["P_max"] for r in rows.values()}) > 4  # the cases do differ
    for case in cases:
        scn = from_dict(case.scenario)
        serial = summary(scn, run_scenario(scn).result)
        row = rows[case.case_id]
        for key in METRIC_KEYS:
            if key != "wall_s":
                assert row[key] == serial[key], key  # exactly, not approximately
        assert row["status"] == serial["status"] == "ok"
        assert json.loads(json.dumps(row["scenario"])) == scn.to_dict()
        assert (out / "cases" / f"{case.case_id}.toml").is_file()

    # a row is reproduced by `wheelrail run` on the stored scenario
    cid = cases[5].case_id
    assert main(["run", str(out / "cases" / f"{cid}.toml"), "--out", str(tmp_path / "rerun"), "--no-plot"]) == 0
    again = json.loads((tmp_path / "rerun" / "summary.json").read_text())
    assert all(again[k] == rows[cid][k] for k in METRIC_KEYS if k != "wall_s")

    # rerunning the same sweep recomputes nothing (and restores a lost case file)
    (out / "cases" / f"{cid}.toml").unlink()
    report = run_sweep(spec, SweepOptions(out, StoreFormat.PARQUET, backend="direct", workers=2, progress=False))
    assert (report.skipped, report.ok) == (8, 0) and (out / "cases" / f"{cid}.toml").is_file()
    png = tmp_path / "map.png"
    assert main(["plot-sweep", str(out), "--x", "v", "--y", "wavelength", "--metric", "P_max", "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert main(["plot-sweep", str(out), "--x", "v", "--y", "e", "--metric", "contact_loss_s"]) == 0
    assert (out / "contact_loss_s_v_e.png").is_file()
    assert main(["plot-sweep", str(out), "--x", "speed", "--y", "e", "--metric", "P_max"]) == 2


@pytest.fixture(scope="module")
def scheduler_address():
    """An existing cluster, as `dask scheduler` + `dask worker` would give."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        yield cluster.scheduler_address


def test_failing_case_is_recorded_and_the_sweep_goes_on(tmp_path, scheduler_address):
    spec = parse_sweep({"scenario": "paper-fig8c", **SHORT, "grid": {"v": [60.0, 700.0, 100.0], "wavelength": [1.0]}})
    out = tmp_path / "out"
    report = run_sweep(spec, SweepOptions(out, StoreFormat.CSV, scheduler=scheduler_address, progress=False))
    assert (report.ok, report.errors) == (2, 1)
    rows = {r["v"]: r for r in read_results(out)[0]}
    assert set(rows) == {60.0, 700.0, 100.0}
    bad = rows[700.0]
    assert bad["status"] == "error" and "ScenarioError" in bad["error"] and "v_cr" in bad["error"]
    assert math.isnan(bad["P_max"]) and bad["scenario"]["v"] == 700.0
    assert rows[60.0]["status"] == rows[100.0]["status"] == "ok" and rows[60.0]["error"] == ""
    # the error is reproduced by `wheelrail run` on the stored scenario: exit 2, one line
    assert main(["run", str(out / "cases" / f"{bad['case_id']}.toml"), "--out", str(tmp_path / "r")]) == 2

    # a longer grid resumes into the same folder; other fixed settings do not
    longer = parse_sweep({"scenario": "paper-fig8c", **SHORT,
                          "grid": {"v": [60.0, 700.0, 100.0, 80.0], "wavelength": [1.0]}})
    report = run_sweep(longer, SweepOptions(out, StoreFormat.CSV, scheduler=scheduler_address, progress=False))
    assert (report.skipped, report.ok, len(read_results(out)[0])) == (3, 1, 4)
    other = parse_sweep({"scenario": "paper-fig8c", **SHORT, "tend": 0.02, "grid": {"v": [60.0]}})
    with pytest.raises(ValueError, match=r"other fixed settings \(tend: 0.04 -> 0.02\)"):
        run_sweep(other, SweepOptions(out, StoreFormat.CSV, scheduler=scheduler_address, progress=False))
    with pytest.raises(ValueError, match="holds csv results; pass --format csv"):
        run_sweep(longer, SweepOptions(out, StoreFormat.PARQUET, scheduler=scheduler_address, progress=False))
    # --retry-errors runs the error case again (still an error) and leaves one row per case
    retry = SweepOptions(out, StoreFormat.CSV, scheduler=scheduler_address, progress=False, retry_errors=True)
    report = run_sweep(longer, retry)
    assert (report.skipped, report.errors) == (3, 1)
    rows = read_results(out)[0]
    assert len(rows) == 4 and len(out.joinpath("results.csv").read_text().splitlines()) == 1 + 5


def _kill_worker_once(scenario: dict, fmu_dir: str | None, marker_dir: str, victims: tuple[float, ...],
                      always: tuple[float, ...]) -> dict:
    """A case function that SIGKILLs its own worker: once for v in victims, every time for v in always."""
    marker = Path(marker_dir) / f"{scenario['v']}.killed"
    if scenario["v"] in always or (scenario["v"] in victims and not marker.exists()):
        with marker.open("a") as f:
            f.write(f"{os.getpid()}\n")
        os.kill(os.getpid(), signal.SIGKILL)
    return run_case(scenario, fmu_dir)


def test_worker_killed_mid_case_is_retried(tmp_path):
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers cannot import this file
    spec = parse_sweep({"scenario": "paper-fig8c", **SHORT, "tend": 0.02, "grid": {"v": [60.0, 80.0, 100.0]}})
    hook = functools.partial(_kill_worker_once, marker_dir=str(tmp_path), victims=(80.0,), always=(100.0,))
    out = tmp_path / "out"
    report = run_sweep(spec, SweepOptions(out, workers=2, retries=1, progress=False), case_fn=hook)
    rows = {r["v"]: r for r in read_results(out)[0]}
    killed = (tmp_path / "80.0.killed").read_text().split()
    assert len(killed) == 1 and rows[80.0]["status"] == "ok"  # killed once, retried, finished
    assert rows[80.0]["worker"].split(":")[1] != killed[0]
    assert rows[60.0]["status"] == "ok"
    # a case that kills every worker it lands on ends as an error row after the retries
    assert len((tmp_path / "100.0.killed").read_text().split()) == 2
    assert rows[100.0]["status"] == "error" and "KilledWorker" in rows[100.0]["error"]
    assert (report.ok, report.errors) == (2, 1)


# -- interrupting and resuming the CLI -----------------------------------------------------
def _cli(sweep: Path, out: Path, fmt: str) -> list[str]:
    return [sys.executable, "-m", "wheelrail.cli", "sweep", str(sweep), "--out", str(out), "--workers", "2",
            "--backend", "direct", "--format", fmt, "--no-progress"]


def _wait_for_rows(out: Path, proc: subprocess.Popen, n: int, timeout: float = 60.0) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, "the sweep ended before it could be interrupted"
        try:
            done = len(read_results(out)[0])
        except (ValueError, OSError):
            done = 0
        if done >= n:
            return done
        time.sleep(0.05)
    raise AssertionError(f"fewer than {n} rows after {timeout} s")


#: The profile a gated case reads from its FIFO once the test lets it (x, z in m).
GATE_PROFILE = "x, z\n0, 0\n10, -1e-4\n20, 0\n"


def _gated_cases(tmp_path: Path) -> tuple[Path, Path, set[str]]:
    """Eight cases: four "open" ones, then four "gated" ones whose profile file is a FIFO
    nobody writes to, so they cannot finish: while they wait, the sweep is provably still
    running, whatever the machine's speed.  Before the resume the FIFO becomes a file."""
    fifo = tmp_path / "gate.csv"
    os.mkfifo(fifo)
    path = write(tmp_path / "gated.toml", f"""scenario = "paper-fig8c"
tend = 0.05
[grid]
gate = [{{label = "open", irregularity = "corrugation"}},
        {{label = "gated", irregularity = "profile", profile_file = "{fifo}"}}]
v = [40.0, 60.0, 80.0, 100.0]
""")
    return path, fifo, {c.case_id for c in expand(load_sweep(path).with_overrides(backend="direct"))}


@pytest.mark.parametrize("how, fmt", [("SIGKILL", "csv"), ("SIGKILL", "parquet"), ("SIGINT", "parquet")])
def test_interrupted_sweep_resumes_without_duplicates_or_gaps(tmp_path, how, fmt):
    sweep, fifo, expected = _gated_cases(tmp_path)
    out = tmp_path / "out"
    proc = subprocess.Popen(_cli(sweep, out, fmt), start_new_session=True, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_rows(out, proc, 3)  # the gated cases cannot have finished: no one wrote to the FIFO
        if how == "SIGKILL":
            os.kill(proc.pid, signal.SIGKILL)  # the sweep process only: no clean-up at all
        else:
            os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C in a terminal reaches the whole group
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == (-signal.SIGKILL if how == "SIGKILL" else 130), err
    first = by_id(read_results(out)[0])
    assert 3 <= len(first) <= 4 and set(first) <= expected
    assert all(r["gate"] == "open" for r in first.values())

    deadline = time.monotonic() + 20  # the workers die with their parent, not left running
    while time.monotonic() < deadline:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.2)
    else:
        raise AssertionError("worker processes outlived the interrupted sweep")

    fifo.unlink()  # open the gate: the same path, now a plain file
    fifo.write_text(GATE_PROFILE)
    done = subprocess.run(_cli(sweep, out, fmt), capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"{len(first)} already done, {8 - len(first)} run" in done.stdout
    rows = read_results(out)[0]
    if fmt == "csv":  # the raw file, not the reader (which would hide a duplicate)
        ids = [line.split(",", 1)[0] for line in (out / "results.csv").read_text().splitlines()[1:]]
    else:  # every row of every part file, as pyarrow or pandas would read the folder
        import pyarrow.dataset as ds

        ids = ds.dataset(out / "results.parquet", format="parquet").to_table(columns=["case_id"])["case_id"].to_pylist()
    assert len(ids) == len(set(ids)) == 8 and set(ids) == expected  # no duplicate, no gap
    assert {r["case_id"] for r in rows} == expected and all(r["status"] == "ok" for r in rows)
    again = by_id(rows)
    assert all(again[cid] == row for cid, row in first.items())  # finished cases were not rerun
    assert sorted(p.stem for p in (out / "cases").glob("*.toml")) == sorted(expected)


# -- the FMU backend, once the FMU builder is there -------------------------------------------
def test_fmu_backend_sweep_equals_serial_fmu_runs(tmp_path, request):
    pytest.importorskip("fmu_src.build", reason="the FMU builder (fmu_src.build) is not available")
    fmu_dir = request.getfixturevalue("fmu_dir")  # built once per session by conftest
    spec = parse_sweep({"scenario": "paper-fig8c", **SHORT, "backend": "fmu", "grid": {"v": [60.0, 100.0]}})
    out = tmp_path / "out"
    options = SweepOptions(out, StoreFormat.CSV, workers=2, fmu_dir=str(fmu_dir), progress=False)
    assert run_sweep(spec, options).ok == 2
    rows = by_id(read_results(out)[0])
    for case in expand(spec):
        scn = from_dict(case.scenario)
        serial = summary(scn, run_scenario(scn, fmu_dir=fmu_dir).result)
        assert all(rows[case.case_id][k] == serial[k] for k in METRIC_KEYS if k != "wall_s")

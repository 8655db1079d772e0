"""Parameter sweeps on Dask distributed: expand a sweep file, run each case on a worker,
append one row per finished case, resume where an interrupted sweep stopped.

The client is the only writer.  For the cases that finished since it last looked it
writes ``DIR/cases/<id>.toml`` and then appends their rows (the commit point, one write and
one fsync per batch), so a case counts as done exactly when its row exists, and rerunning
the same command skips it.  Cases run as Dask tasks with
``retries=`` (an exception the worker does not turn into an error row, i.e. OSError or
MemoryError, is retried) and the scheduler's ``allowed-failures`` (a worker that dies
mid-case gets the case rescheduled on another worker); a case still failing after that is
recorded with status "error" like any other failure.
"""
from __future__ import annotations

import contextlib
import datetime as _dt
import logging
import os
import socket
import sys
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

from .output import summary
from .sweep_spec import FIELD_TYPES, Axis, Case, SweepSpec, expand, load_sweep, parse_sweep, scenario_toml
from .sweep_store import (
    Column, StoreFormat, SweepLock, open_store, read_manifest, read_results, remove_stale_temporaries, replace_file,
)

__all__ = [
    "SweepOptions", "SweepReport", "run_sweep", "run_case", "load_sweep", "parse_sweep", "expand",
    "read_results", "StoreFormat",
]

log = logging.getLogger(__name__)

#: Summary numbers copied into each row (see sweep_store.METRIC_COLUMNS for units).
METRIC_KEYS = (
    "w0_bar_max", "P_max", "P_min", "contact_loss_s", "iterations_mean", "iterations_max",
    "steps", "flagged_steps", "wall_s",
)
#: Tasks kept in flight per worker thread: enough to keep workers busy between
#: completions, few enough that Ctrl-C and a lost scheduler drop little queued work.
IN_FLIGHT_PER_THREAD = 4
MIN_IN_FLIGHT = 8  # before any worker has joined an external cluster
CLUSTER_CHECK_S = 5.0  # how often the in-flight target follows the cluster's size [s]

CaseFunction = Callable[[Mapping[str, Any], "str | None"], dict]


@dataclass(frozen=True)
class SweepOptions:
    """Where and how a sweep runs.  ``workers``: local worker processes (default: one per
    core); ``scheduler``: the address of an existing cluster instead; ``retries``: extra
    attempts per case (Dask ``retries=`` and, locally, ``allowed-failures``)."""

    out_dir: Path
    fmt: StoreFormat = StoreFormat.PARQUET
    backend: str | None = None
    scheduler: str | None = None
    workers: int | None = None
    retries: int = 2
    fmu_dir: str | None = None
    progress: bool = True
    retry_errors: bool = False  # run the cases whose row says "error" again

    def __post_init__(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"--workers must be >= 1, got {self.workers}")
        if self.workers is not None and self.scheduler:
            raise ValueError("--workers sizes the local cluster; with --scheduler, start the workers with `dask worker`")
        if self.retries < 0:
            raise ValueError(f"--retries must be >= 0, got {self.retries}")
        if self.backend not in (None, "fmu", "direct"):
            raise ValueError(f'--backend must be "fmu" or "direct", got {self.backend!r}')


@dataclass(frozen=True)
class SweepReport:
    name: str
    results: Path
    total: int
    skipped: int  # already done before this run
    ok: int
    warnings: int
    errors: int
    wall_s: float

    def line(self) -> str:
        ran = self.ok + self.warnings + self.errors
        return (
            f"sweep {self.name}: {self.total} cases, {self.skipped} already done, {ran} run "
            f"({self.ok} ok, {self.warnings} warning, {self.errors} error) in {self.wall_s:.1f} s -> {self.results}"
        )


# -- on the worker ---------------------------------------------------------------------------
def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def error_record(exc: BaseException, case_s: float = float("nan")) -> dict[str, Any]:
    message = " ".join(f"{type(exc).__name__}: {exc}".split())
    return {"status": "error", "error": message, "case_s": case_s, "finished_at": _now()}


def run_case(scenario: Mapping[str, Any], fmu_dir: str | None = None) -> dict[str, Any]:
    """Run one case and return its record (status, error, metrics, timings).  Failures of
    the case itself become an "error" record; OSError and MemoryError (the machine, not the
    case) propagate so that Dask retries the case."""
    from .runner import run_scenario
    from .scenario import from_dict

    start = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        scn = from_dict(scenario)
        s = summary(scn, run_scenario(scn, fmu_dir=fmu_dir).result)
    except (OSError, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 -- any failure of the case is a result
        return {**error_record(exc, time.perf_counter() - start), "worker": worker}
    record = {k: s[k] for k in METRIC_KEYS}
    record.update(
        status=s["status"], error=s["message"], case_s=time.perf_counter() - start,
        worker=worker, finished_at=_now(),
    )
    return record


# -- on the client ---------------------------------------------------------------------------
def _axis_column(axis: Axis) -> Column:
    if axis.linked:
        return Column(axis.name, "string" if all(isinstance(x, str) for x in axis.labels) else "int")
    if axis.sample_range is not None:
        return Column(axis.name, "int" if axis.sample_range.integer else "float")
    kind = FIELD_TYPES[axis.name]
    return Column(axis.name, {"float": "float", "int": "int", "str": "string"}.get(kind, "json"))


def param_columns(spec: SweepSpec) -> tuple[Column, ...]:
    return tuple(_axis_column(a) for a in spec.axes)


def make_row(case: Case, record: Mapping[str, Any]) -> dict[str, Any]:
    return {"case_id": case.case_id, **dict(case.params), **record, "scenario": dict(case.scenario)}


def _local_workers(options: SweepOptions, n_cases: int) -> int:
    from dask.system import CPU_COUNT

    return max(1, min(options.workers or CPU_COUNT, n_cases))


@contextlib.contextmanager
def _workers_ignore_sigint() -> Iterator[None]:
    """Start worker processes with SIGINT ignored (an ignored signal stays ignored across
    exec), so that Ctrl-C in a terminal, which reaches the whole process group, stops the
    client, which then shuts the cluster down, instead of every worker at once."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def local_cluster(n_workers: int, retries: int = 2) -> Iterator[Any]:
    """A LocalCluster of single-threaded worker processes set up for sweeps.

    allowed-failures: deaths of a worker running a case before the case counts as failed;
    worker-saturation 1.0: a worker holds only the case it runs, so a case that kills its
    worker costs no other case one of its attempts; no profiler: its 10 ms stack sampling
    costs a case ~4 % (measured with bench/bench_sweep.py)."""
    import dask
    from distributed import LocalCluster

    config = {
        "distributed.scheduler.allowed-failures": retries,
        "distributed.scheduler.worker-saturation": 1.0,
        "distributed.worker.profile.enabled": False,
    }
    with dask.config.set(config), _workers_ignore_sigint():
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=":0")
    with cluster:
        yield cluster


@contextlib.contextmanager
def _client(options: SweepOptions, n_cases: int) -> Iterator[Any]:
    from distributed import Client

    if options.scheduler:
        with Client(options.scheduler, timeout="30s") as client:
            log.info("connected to %s (%d threads)", options.scheduler, sum(client.nthreads().values()))
            yield client
        return
    n = _local_workers(options, n_cases)
    with local_cluster(n, options.retries) as cluster, Client(cluster) as client:
        log.info("local cluster: %d worker processes, dashboard %s", n, client.dashboard_link)
        yield client


def _prebuild_fmus(cases: Sequence[Case], options: SweepOptions) -> None:
    """Build (or find) the FMUs once, before local workers would race to build them."""
    from .fmu_backend import ensure_fmus

    sizes = sorted({len(c.scenario["m"]) for c in cases if c.scenario.get("backend") == "fmu"})
    for n in sizes:
        log.info("FMUs for N = %d: %s", n, ensure_fmus(n, options.fmu_dir)[0].parent)


def _write_case_file(out_dir: Path, name: str, case: Case) -> None:
    header = (f"case {case.case_id} of sweep {name}", "reproduce: wheelrail run THIS_FILE")
    replace_file(out_dir / "cases" / f"{case.case_id}.toml", scenario_toml(case.scenario, header).encode())


def _restore_case_files(out_dir: Path, name: str, done: Sequence[Case]) -> None:
    """Write again the TOML files of done cases that a crash lost (they are not fsync'd)."""
    for case in done:
        if not (out_dir / "cases" / f"{case.case_id}.toml").is_file():
            _write_case_file(out_dir, name, case)


def _finish(out_dir: Path, name: str, store: Any, finished: Sequence[tuple[Case, Mapping[str, Any]]]) -> None:
    """Write the cases' TOML files, then their rows: the rows are the commit point."""
    for case, _ in finished:
        _write_case_file(out_dir, name, case)
    store.append_many([make_row(case, record) for case, record in finished])


def _outcome(future: Any) -> dict[str, Any] | None:
    """The record of a completed future; None if it was cancelled (the cluster went away).
    A result lost with its worker is recomputed, and ``result()`` waits for it."""
    if future.cancelled():
        return None
    try:
        return future.result()
    except Exception as exc:  # noqa: BLE001
        if future.status == "error":  # the task failed: after its retries, or KilledWorker
            return error_record(exc)
        if future.cancelled():
            return None
        raise  # the client's own trouble (e.g. the connection): no row, the case stays to do


def _outcomes(client: Any, futures: Sequence[Any]) -> list[dict[str, Any] | None]:
    """The records of a batch of completed futures, the finished ones in one gather."""
    ok = [f for f in futures if f.status == "finished"]
    try:
        gathered = dict(zip((f.key for f in ok), client.gather(ok))) if ok else {}
    except Exception:  # noqa: BLE001 -- e.g. a result lost with its worker: one by one
        gathered = {}
    return [gathered[f.key] if f.key in gathered else _outcome(f) for f in futures]


OnDone = Callable[[Sequence[tuple[Case, Mapping[str, Any]]]], None]


def _run_cases(client: Any, todo: Sequence[Case], options: SweepOptions, on_done: OnDone, case_fn: CaseFunction) -> None:
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]
    by_key: dict[str, Case] = {}
    queue = iter(todo)
    done = as_completed()

    def top_up(target: int) -> None:
        while len(by_key) < target:
            case = next(queue, None)
            if case is None:
                return
            key = f"wheelrail-case-{case.case_id}-{token}"
            by_key[key] = case
            done.add(client.submit(case_fn, dict(case.scenario), options.fmu_dir, key=key, retries=options.retries, pure=False))

    def in_flight_target() -> int:  # follows workers that join or leave the cluster
        return max(MIN_IN_FLIGHT, IN_FLIGHT_PER_THREAD * sum(client.nthreads().values()))

    target, checked = in_flight_target(), time.monotonic()
    top_up(target)
    lost = 0
    for batch in done.batches():  # all that completed meanwhile: one gather, one write
        finished = []
        for future, record in zip(batch, _outcomes(client, batch)):
            case = by_key.pop(future.key)
            if record is None:
                lost += 1
            else:
                finished.append((case, record))
            future.release()
        on_done(finished)
        if time.monotonic() - checked > CLUSTER_CHECK_S:
            target, checked = in_flight_target(), time.monotonic()
        top_up(target)
    if lost:
        raise RuntimeError(f"{lost} cases were cancelled by the cluster; rerun the same command to finish them")


def check_same_base(out_dir: Path, spec: SweepSpec) -> None:
    """Refuse to resume into a folder whose sweep fixed other settings: its rows would mix
    with the new ones under the same parameter values (extending the grid is fine)."""
    manifest = read_manifest(out_dir)
    old = (manifest or {}).get("base")
    if old is None or old == dict(spec.base):
        return
    changed = [k for k in dict.fromkeys([*old, *spec.base]) if old.get(k) != spec.base.get(k)]
    shown = ", ".join(f"{k}: {old.get(k)!r} -> {spec.base.get(k)!r}" for k in changed[:3])
    more = f" and {len(changed) - 3} more" if len(changed) > 3 else ""
    raise ValueError(f"{out_dir} holds a sweep with other fixed settings ({shown}{more}); use another --out")


def run_sweep(spec: SweepSpec, options: SweepOptions, case_fn: CaseFunction = run_case) -> SweepReport:
    """Run the sweep's unfinished cases and append their rows to ``options.out_dir``.

    ``case_fn(scenario_dict, fmu_dir) -> record`` runs one case on a worker; the default
    is :func:`run_case` (tests pass a wrapper, e.g. one that kills its worker once).
    """
    from tqdm import tqdm

    start = time.perf_counter()
    if options.backend:
        spec = spec.with_overrides(backend=options.backend)
    cases = expand(spec)
    out = Path(options.out_dir)
    lock = SweepLock(out)
    try:
        check_same_base(out, spec)
        info = {
            "name": spec.name, "mode": spec.mode, "param_keys": list(spec.param_keys), "cases": len(cases),
            "base": dict(spec.base),
        }
        store = open_store(out, options.fmt, param_columns(spec), info)
        (out / "cases").mkdir(exist_ok=True)
        remove_stale_temporaries(out / "cases")
        if options.retry_errors:
            finished = {cid for cid, status in store.statuses().items() if status != "error"}
        else:
            finished = store.done_ids()
        todo = [c for c in cases if c.case_id not in finished]
        _restore_case_files(out, spec.name, [c for c in cases if c.case_id in finished])
        counts = {"ok": 0, "warning": 0, "error": 0}
        log.info("%d cases, %d already done", len(cases), len(cases) - len(todo))
        if todo:
            if not options.scheduler:
                _prebuild_fmus(todo, options)
            with tqdm(
                total=len(cases), initial=len(cases) - len(todo), desc=spec.name, unit="case",
                file=sys.stderr, disable=not options.progress, dynamic_ncols=True,
            ) as bar:

                def on_done(finished: Sequence[tuple[Case, Mapping[str, Any]]]) -> None:
                    _finish(out, spec.name, store, finished)
                    for _, record in finished:
                        counts[record["status"] if record["status"] in counts else "error"] += 1
                    bar.update(len(finished))
                    if counts["error"]:
                        bar.set_postfix(errors=counts["error"], refresh=False)

                with _client(options, len(todo)) as client:
                    _run_cases(client, todo, options, on_done, case_fn)
    finally:
        lock.release()
    return SweepReport(
        spec.name, out / options.fmt.filename, len(cases), len(cases) - len(todo),
        counts["ok"], counts["warning"], counts["error"], time.perf_counter() - start,
    )

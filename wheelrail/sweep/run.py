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

import logging
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..atomic import atomic_write_bytes, remove_stale
from ..errors import ScenarioError
from ..model.choices import FIELD_CHOICES
from ..model.scenario import FIELD_TYPES
from .cases import METRIC_KEYS, Case, run_case
from .batch import plan_batches, run_batch_records
from .executor import (  # noqa: F401 -- local_cluster: the benchmarks start their own
    BatchFunction, CaseFunction, ClusterOptions, Interrupts, connect, local_cluster, run_batches, run_cases,
)
from .spec import Axis, SweepSpec, expand, load_sweep, parse_sweep, scenario_toml
from .store import (
    Column, StoreFormat, SweepLock, open_store, read_manifest, read_results,
)

__all__ = [
    "SweepOptions", "SweepReport", "run_sweep", "run_case", "load_sweep", "parse_sweep", "expand",
    "read_results", "StoreFormat", "METRIC_KEYS",
]

log = logging.getLogger(__name__)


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
    batch_size: int | None = None  # the batch backend: cases per batch (None: chosen from memory)
    device: str = "cpu"  # the batch backend: "cpu" (numpy) or "gpu" (CuPy)

    def __post_init__(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise ScenarioError(f"--workers must be >= 1, got {self.workers}")
        if self.workers is not None and self.scheduler:
            raise ScenarioError(
                "--workers sizes the local cluster; with --scheduler, start the workers with `dask worker`")
        if self.retries < 0:
            raise ScenarioError(f"--retries must be >= 0, got {self.retries}")
        if self.backend not in (None, "fmu", "direct", "batch"):
            raise ScenarioError(f'--backend must be "fmu", "direct" or "batch", got {self.backend!r}')
        if self.batch_size is not None and not (isinstance(self.batch_size, int) and self.batch_size >= 1):
            raise ScenarioError(f"--batch-size must be an integer >= 1, got {self.batch_size!r}")
        if self.device not in ("cpu", "gpu"):
            raise ScenarioError(f'--device must be "cpu" or "gpu", got {self.device!r}')
        if (self.batch_size is not None or self.device != "cpu") and self.backend != "batch":
            raise ScenarioError("--batch-size and --device apply to --backend batch")

    @property
    def cluster(self) -> ClusterOptions:
        return ClusterOptions(self.scheduler, self.workers, self.retries)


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

    @property
    def all_failed(self) -> bool:
        """Every case run this time failed (and at least one ran)."""
        return self.errors > 0 and self.ok == 0 and self.warnings == 0

    def line(self) -> str:
        ran = self.ok + self.warnings + self.errors
        return (
            f"sweep {self.name}: {self.total} cases, {self.skipped} already done, {ran} run "
            f"({self.ok} ok, {self.warnings} warning, {self.errors} error) in {self.wall_s:.1f} s -> {self.results}"
        )


def _axis_column(axis: Axis) -> Column:
    if axis.linked:
        return Column(axis.name, "string" if all(isinstance(x, str) for x in axis.labels) else "int")
    if axis.sample_range is not None:
        return Column(axis.name, "int" if axis.sample_range.integer else "float")
    kind = "str" if axis.name in FIELD_CHOICES else FIELD_TYPES.get(axis.name) or (  # or a start value:
        "float" if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in axis.values) else "json")
    return Column(axis.name, {"float": "float", "int": "int", "str": "string"}.get(kind, "json"))


def param_columns(spec: SweepSpec) -> tuple[Column, ...]:
    return tuple(_axis_column(a) for a in spec.axes)


def make_row(case: Case, record: Mapping[str, Any]) -> dict[str, Any]:
    return {"case_id": case.case_id, **dict(case.params), **record, "scenario": dict(case.scenario)}


def _prebuild_fmus(cases: Sequence[Case], options: SweepOptions) -> None:
    """Build (or find, and check) the Python FMUs of every distinct vehicle once, before local
    workers would race to build them; a case whose scenario is invalid is left to fail as
    a case.  A case that runs the standalone pair (``fmus``, "auto" resolved) builds its own."""
    from ..host.cache import ensure_fmus
    from ..host.fmu_kind import resolve_kind
    from ..model.build_record import BuildRecord
    from ..model.choices import FmuKind
    from ..io.scenario_files import from_dict

    seen: set[BuildRecord] = set()
    kinds: dict[tuple, FmuKind] = {}  # by (fmus, fmi), all resolve_kind reads of a scenario
    for case in cases:
        if case.scenario.get("backend") != "fmu":
            continue
        try:
            scenario = from_dict(case.scenario)
        except ScenarioError:
            continue
        key = (scenario.run.fmus, scenario.run.fmi)
        if key not in kinds:  # --fmu-dir's build record read once, not once per case
            kinds[key] = resolve_kind(scenario.run.fmus, scenario, options.fmu_dir)
        if kinds[key] is not FmuKind.PYTHON:
            continue
        record = BuildRecord.vehicle_of(scenario)
        if record not in seen:
            seen.add(record)
            log.info("FMUs for %s: %s", record.describe(), ensure_fmus(scenario, options.fmu_dir)[0].parent)


def _write_case_file(out_dir: Path, name: str, case: Case) -> None:
    header = (f"case {case.case_id} of sweep {name}", "reproduce: wheelrail run THIS_FILE")
    # no fsync: a case file a crash loses is written again on resume (_restore_case_files)
    atomic_write_bytes(out_dir / "cases" / f"{case.case_id}.toml", scenario_toml(case.scenario, header).encode(),
                       fsync=False)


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
    raise ScenarioError(f"{out_dir} holds a sweep with other fixed settings ({shown}{more}); use another --out")


def run_sweep(
    spec: SweepSpec, options: SweepOptions, case_fn: CaseFunction = run_case,
    batch_fn: BatchFunction = run_batch_records,
) -> SweepReport:
    """Run the sweep's unfinished cases and append their rows to ``options.out_dir``.

    ``case_fn(scenario_dict, fmu_dir) -> record`` runs one case on a worker; the default
    is :func:`run_case` (tests pass a wrapper, e.g. one that kills its worker once).  With
    ``backend = "batch"``, ``batch_fn(scenario_dicts, fmu_dir, device) -> records`` runs one
    batch of compatible cases instead (:func:`~.batch.run_batch_records`).  Ctrl-C or SIGTERM
    at any moment ends it with KeyboardInterrupt, the finished rows kept.
    """
    with Interrupts().installed() as interrupts:
        return _run_sweep(spec, options, (case_fn, batch_fn), interrupts)


def _check_device(options: SweepOptions) -> None:
    """A local cluster's GPU is this machine's: refuse --device gpu here when it cannot run."""
    if options.device != "cpu" and not options.scheduler:
        from ..cosim.batch.device import array_module

        array_module(options.device)


def _run_units(client: Any, todo: Sequence[Case], on_done: Any, fns: tuple, options: SweepOptions,
               interrupts: Interrupts) -> None:
    """The cases one task each, or (batch backend) in batches of compatible cases."""
    case_fn, batch_fn = fns
    if options.backend != "batch":
        run_cases(client, todo, on_done, case_fn, options.fmu_dir, options.retries, interrupts)
        return
    workers = max(1, sum(client.nthreads().values()))
    batches = plan_batches(todo, options.batch_size, workers)
    log.info("%d cases in %d batches", len(todo), len(batches))
    run_batches(client, batches, on_done, batch_fn, options.fmu_dir, options.device, options.retries, interrupts)


def _run_sweep(spec: SweepSpec, options: SweepOptions, fns: tuple, interrupts: Interrupts) -> SweepReport:
    from tqdm import tqdm

    start = time.perf_counter()
    if options.backend:
        spec = spec.with_overrides(backend=options.backend)
    _check_device(options)
    cases = expand(spec)
    out = Path(options.out_dir)
    created = not out.exists()
    if options.scheduler:  # reach the cluster before anything is written
        with connect(options.cluster, len(cases)):
            pass
    lock = SweepLock(out)
    counts = {"ok": 0, "warning": 0, "error": 0}
    written: list[bool] = []  # a row reached the store in this call
    try:
        check_same_base(out, spec)
        info = {
            "name": spec.name, "mode": spec.mode, "param_keys": list(spec.param_keys), "cases": len(cases),
            "base": dict(spec.base),
        }
        store = open_store(out, options.fmt, param_columns(spec), info)
        (out / "cases").mkdir(exist_ok=True)
        remove_stale(out / "cases", (".*.toml.*",))
        if options.retry_errors:
            finished = {cid for cid, status in store.statuses().items() if status != "error"}
        else:
            finished = store.done_ids()
        todo = [c for c in cases if c.case_id not in finished]
        _restore_case_files(out, spec.name, [c for c in cases if c.case_id in finished])
        log.info("%d cases, %d already done", len(cases), len(cases) - len(todo))
        if todo:
            if not options.scheduler:
                _prebuild_fmus(todo, options)
            with tqdm(
                total=len(cases), initial=len(cases) - len(todo), desc=spec.name, unit="case",
                file=sys.stderr, disable=not options.progress, dynamic_ncols=True,
            ) as bar:

                def on_done(finished: Sequence[tuple[Case, Mapping[str, Any]]]) -> None:
                    written.append(True)
                    _finish(out, spec.name, store, finished)
                    for _, record in finished:
                        counts[record["status"] if record["status"] in counts else "error"] += 1
                    bar.update(len(finished))
                    if counts["error"]:
                        bar.set_postfix(errors=counts["error"], refresh=False)

                with connect(options.cluster, len(todo)) as client:
                    _run_units(client, todo, on_done, fns, options, interrupts)
    except BaseException:
        lock.release()
        if created and not written:  # nothing of value (the store may exist, empty): no half-made folder
            shutil.rmtree(out, ignore_errors=True)
        raise
    lock.release()
    return SweepReport(
        spec.name, out / options.fmt.filename, len(cases), len(cases) - len(todo),
        counts["ok"], counts["warning"], counts["error"], time.perf_counter() - start,
    )

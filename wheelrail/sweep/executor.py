"""Where a study's cases run: a Dask distributed cluster, local or remote.

:func:`connect` gives a client: to an existing scheduler, or to a :func:`local_cluster` of
single-threaded worker processes.  :func:`run_cases` keeps a bounded number of cases in
flight, hands each batch of finished records to ``on_done`` as they complete (one gather
per batch) and tops the queue up as workers join or leave; :func:`run_batches` does the
same with one task per batch of cases (the batch backend).  Both the sweep and the report
run their cases through it.
"""
from __future__ import annotations

import contextlib
import logging
import time
import uuid
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Mapping, Sequence

from .cases import Case, error_record

log = logging.getLogger(__name__)

#: Tasks kept in flight per worker thread: enough to keep workers busy between
#: completions, few enough that Ctrl-C and a lost scheduler drop little queued work.
IN_FLIGHT_PER_THREAD = 4
MIN_IN_FLIGHT = 8  # before any worker has joined an external cluster
#: Batch tasks kept in flight per worker thread (a batch is many cases: one running, one queued).
BATCHES_PER_THREAD = 2
CLUSTER_CHECK_S = 5.0  # how often the in-flight target follows the cluster's size [s]
SCHEDULER_TIMEOUT_S = 30.0  # how long to wait for an external scheduler to answer [s]

CaseFunction = Callable[[Mapping[str, Any], "str | None"], dict]
BatchFunction = Callable[[list, "str | None", str], list]
OnDone = Callable[[Sequence[tuple[Case, Mapping[str, Any]]]], None]


@dataclass(frozen=True)
class ClusterOptions:
    """``scheduler``: the address of an existing cluster, or None for a local one of
    ``workers`` processes (default: one per core); ``retries``: extra attempts per case
    (Dask ``retries=`` and, locally, ``allowed-failures``)."""

    scheduler: str | None = None
    workers: int | None = None
    retries: int = 2


def quiet_dask(verbose: bool = False) -> None:
    """Dask logs its cluster's life at INFO; show it only when ``verbose``."""
    import distributed  # noqa: F401 -- sets up its loggers on import

    logging.getLogger("distributed").setLevel(logging.INFO if verbose else logging.WARNING)


class Interrupts:
    """Ctrl-C (SIGINT) and SIGTERM while a study runs: the first raises KeyboardInterrupt at
    once, and every one is remembered, so that an interrupt Dask's threads happen to swallow
    (one arriving while the cluster shuts down, say) still ends the study as interrupted
    (:meth:`check`)."""

    def __init__(self) -> None:
        self.received = False

    def _handler(self, signum, frame) -> None:  # noqa: ANN001
        first = not self.received
        self.received = True
        if first:
            raise KeyboardInterrupt

    def check(self) -> None:
        """Raise KeyboardInterrupt if an interrupt arrived."""
        if self.received:
            raise KeyboardInterrupt

    @contextlib.contextmanager
    def installed(self) -> Iterator["Interrupts"]:
        import signal
        import threading

        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        previous = {sig: signal.signal(sig, self._handler) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield self
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        self.check()


def _block_sigint() -> Any:
    """Block SIGINT in this thread; the previous mask (None where signals cannot be blocked).
    Threads and processes started meanwhile inherit the blocked mask: worker processes
    never see a Ctrl-C meant for the client (in a terminal it reaches the whole process
    group), and a Ctrl-C during the start stays pending instead of being lost."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        return None
    return signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})


def _restore_mask(previous: Any) -> None:
    import signal

    if previous is not None:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


@contextlib.contextmanager
def local_cluster(n_workers: int, retries: int = 2) -> Iterator[Any]:
    """A LocalCluster of single-threaded worker processes set up for studies.

    allowed-failures: deaths of a worker running a case before the case counts as failed;
    worker-saturation 1.0: a worker holds only the case it runs, so a case that kills its
    worker costs no other case one of its attempts; no profiler: its 10 ms stack sampling
    costs a case ~4 % (measured with bench/bench_sweep.py).  The workers start with SIGINT
    blocked (:func:`_block_sigint`); a Ctrl-C during the start is delivered once the
    cluster is up, inside ``with``, so the cluster is shut down."""
    import dask
    from distributed import LocalCluster

    config = {
        "distributed.scheduler.allowed-failures": retries,
        "distributed.scheduler.worker-saturation": 1.0,
        "distributed.worker.profile.enabled": False,
    }
    previous = _block_sigint()
    try:
        with dask.config.set(config):
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=":0")
    except BaseException:
        _restore_mask(previous)
        raise
    with cluster:
        _restore_mask(previous)  # a pending Ctrl-C is raised here
        yield cluster


def local_workers(options: ClusterOptions, n_cases: int) -> int:
    """Worker processes of a local cluster: ``workers`` or one per core, at most one per case."""
    from dask.system import CPU_COUNT

    return max(1, min(options.workers or CPU_COUNT, n_cases))


@contextlib.contextmanager
def connect(options: ClusterOptions, n_cases: int) -> Iterator[Any]:
    """A Dask client: to ``options.scheduler``, or to a local cluster sized for ``n_cases``."""
    from distributed import Client

    if options.scheduler:
        with Client(options.scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s") as client:
            log.info("connected to %s (%d threads)", options.scheduler, sum(client.nthreads().values()))
            yield client
        return
    n = local_workers(options, n_cases)
    with local_cluster(n, options.retries) as cluster, Client(cluster) as client:
        log.info("local cluster: %d worker processes, dashboard %s", n, client.dashboard_link)
        yield client


def _outcome(future: Any) -> Any:
    """The result of a completed future (a record, or a batch's list of records); None if it
    was cancelled (the cluster went away).  A result lost with its worker is recomputed, and
    ``result()`` waits for it.  A failed task is an error record."""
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


def _outcomes(client: Any, futures: Sequence[Any]) -> list[Any]:
    """The results of a batch of completed futures, the finished ones in one gather."""
    ok = [f for f in futures if f.status == "finished"]
    try:
        gathered = dict(zip((f.key for f in ok), client.gather(ok))) if ok else {}
    except Exception:  # noqa: BLE001 -- e.g. a result lost with its worker: one by one
        gathered = {}
    return [gathered[f.key] if f.key in gathered else _outcome(f) for f in futures]


def _records(unit: Sequence[Case], result: Any) -> list[dict[str, Any]]:
    """One record per case of a unit: a task's list of records, its one record, or (a task
    that failed) its error record for each."""
    if isinstance(result, list) and len(result) == len(unit):
        return result
    if len(unit) == 1:
        return [result]
    return [dict(result) for _ in unit]


Submit = Callable[[Sequence[Case], str], Any]


def _run_units(
    client: Any, units: Sequence[Sequence[Case]], kind: str, submit: Submit, on_done: OnDone,
    interrupts: Interrupts | None, per_thread: int, minimum: int,
) -> None:
    """Run each unit (one task: one case, or a batch of cases) with ``submit(unit, key)``,
    keeping ``per_thread`` tasks in flight per worker thread (at least ``minimum``); ``on_done`` gets the
    (case, record) pairs of every batch of completed tasks."""
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]
    by_key: dict[str, Sequence[Case]] = {}
    queue = iter(units)
    done = as_completed()

    def top_up(target: int) -> None:
        while len(by_key) < target:
            unit = next(queue, None)
            if unit is None:
                return
            key = f"wheelrail-{kind}-{unit[0].case_id}-{token}"
            by_key[key] = unit
            done.add(submit(unit, key))

    def in_flight_target() -> int:  # follows workers that join or leave the cluster
        return max(minimum, per_thread * sum(client.nthreads().values()))

    target, checked = in_flight_target(), time.monotonic()
    top_up(target)
    lost = 0
    for batch in done.batches():  # all that completed meanwhile: one gather, one write
        finished = []
        for future, result in zip(batch, _outcomes(client, batch)):
            unit = by_key.pop(future.key)
            if result is None:
                lost += len(unit)
            else:
                finished += list(zip(unit, _records(unit, result)))
            future.release()
        on_done(finished)
        if interrupts is not None:
            interrupts.check()
        if time.monotonic() - checked > CLUSTER_CHECK_S:
            target, checked = in_flight_target(), time.monotonic()
        top_up(target)
    if lost:
        raise RuntimeError(f"{lost} cases were cancelled by the cluster; rerun the same command to finish them")


def run_cases(
    client: Any, todo: Sequence[Case], on_done: OnDone, case_fn: CaseFunction,
    fmu_dir: str | None = None, retries: int = 2, interrupts: Interrupts | None = None,
) -> None:
    """Run ``todo`` with ``case_fn(scenario, fmu_dir)`` on the cluster, in this order;
    ``on_done(batch)`` receives each batch of (case, record) as it completes; after each
    batch an interrupt (``interrupts``) stops the loop.  Raises RuntimeError at the end if
    the cluster cancelled cases (they stay to do)."""

    def submit(unit: Sequence[Case], key: str) -> Any:
        return client.submit(case_fn, dict(unit[0].scenario), fmu_dir, key=key, retries=retries, pure=False)

    _run_units(client, [[c] for c in todo], "case", submit, on_done, interrupts, IN_FLIGHT_PER_THREAD, MIN_IN_FLIGHT)


def run_batches(
    client: Any, batches: Sequence[Sequence[Case]], on_done: OnDone, batch_fn: BatchFunction,
    fmu_dir: str | None = None, device: str = "cpu", retries: int = 2, interrupts: Interrupts | None = None,
) -> None:
    """:func:`run_cases` for the batch backend: each batch of cases is one task,
    ``batch_fn(scenarios, fmu_dir, device) -> records`` (one record per case, in order)."""

    def submit(unit: Sequence[Case], key: str) -> Any:
        return client.submit(batch_fn, [dict(c.scenario) for c in unit], fmu_dir, device, key=key,
                             retries=retries, pure=False)

    _run_units(client, batches, "batch", submit, on_done, interrupts, BATCHES_PER_THREAD, 2)

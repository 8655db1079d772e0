"""Where a study's cases run: a Dask distributed cluster, local or remote.

:func:`connect` gives a client: to an existing scheduler, or to a :func:`local_cluster` of
single-threaded worker processes.  :func:`run_cases` keeps a bounded number of cases in
flight, hands each batch of finished records to ``on_done`` as they complete (one gather
per batch) and tops the queue up as workers join or leave.  Both the sweep and the report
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
CLUSTER_CHECK_S = 5.0  # how often the in-flight target follows the cluster's size [s]

CaseFunction = Callable[[Mapping[str, Any], "str | None"], dict]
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
        with Client(options.scheduler, timeout="30s") as client:
            log.info("connected to %s (%d threads)", options.scheduler, sum(client.nthreads().values()))
            yield client
        return
    n = local_workers(options, n_cases)
    with local_cluster(n, options.retries) as cluster, Client(cluster) as client:
        log.info("local cluster: %d worker processes, dashboard %s", n, client.dashboard_link)
        yield client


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


def run_cases(
    client: Any, todo: Sequence[Case], on_done: OnDone, case_fn: CaseFunction,
    fmu_dir: str | None = None, retries: int = 2, interrupts: Interrupts | None = None,
) -> None:
    """Run ``todo`` with ``case_fn(scenario, fmu_dir)`` on the cluster, in this order;
    ``on_done(batch)`` receives each batch of (case, record) as it completes; after each
    batch an interrupt (``interrupts``) stops the loop.  Raises RuntimeError at the end if
    the cluster cancelled cases (they stay to do)."""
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
            done.add(client.submit(case_fn, dict(case.scenario), fmu_dir, key=key, retries=retries, pure=False))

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
        if interrupts is not None:
            interrupts.check()
        if time.monotonic() - checked > CLUSTER_CHECK_S:
            target, checked = in_flight_target(), time.monotonic()
        top_up(target)
    if lost:
        raise RuntimeError(f"{lost} cases were cancelled by the cluster; rerun the same command to finish them")

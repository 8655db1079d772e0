"""The batch backend in a sweep: compatible cases grouped into batches, one Dask task each.

:func:`plan_batches` groups the cases to do by :func:`wheelrail.model.batch.batch_key` (in
the sweep's order) and cuts each group into batches of ``batch_size`` (default:
:func:`wheelrail.model.batch.default_batch_size`); :func:`run_batch_records` runs one batch on
a worker and returns one record per case, as :func:`~wheelrail.sweep.cases.run_case` would
(status, error, the metrics of :data:`~wheelrail.sweep.cases.METRIC_KEYS`, P0, timings).  A
case's ``wall_s`` and ``case_s`` are its batch's times divided by the batch's size.
"""
from __future__ import annotations

import os
import socket
import time
from typing import Any, Mapping, Sequence

from .cases import METRIC_KEYS, Case, _now, error_record


def plan_batches(cases: Sequence[Case], batch_size: int | None = None, workers: int = 1) -> list[list[Case]]:
    """The cases in batches of compatible ones, at most ``batch_size`` each."""
    from ..model.batch import batch_key, default_batch_size

    groups: dict[tuple, list[Case]] = {}
    for case in cases:
        try:
            key = batch_key(case.scenario)
        except TypeError:  # an unhashable value in a bad case: it fails on its own
            key = ("case", case.case_id)
        groups.setdefault(key, []).append(case)
    out: list[list[Case]] = []
    for group in groups.values():
        m = group[0].scenario.get("m")
        size = batch_size or default_batch_size(len(group), workers, len(m) if isinstance(m, list) and m else 3)
        out += [group[i:i + size] for i in range(0, len(group), size)]
    return out


def run_batch_records(scenarios: Sequence[Mapping[str, Any]], fmu_dir: str | None = None, device: str = "cpu"
                      ) -> list[dict[str, Any]]:
    """Run one batch of scenario dicts; one record per scenario, in order.  A scenario that
    is invalid or fails is an "error" record; OSError and MemoryError propagate (the task is
    retried)."""
    from ..run.batch import run_batch
    from ..io.scenario_files import from_dict

    start = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    records: list[dict[str, Any] | None] = [None] * len(scenarios)
    valid, index = [], []
    for i, data in enumerate(scenarios):
        try:
            valid.append(from_dict(data))
            index.append(i)
        except (OSError, MemoryError):
            raise
        except Exception as exc:  # noqa: BLE001 -- a bad case is its own result
            records[i] = error_record(exc)
    outcomes = run_batch(valid, device=device) if valid else []
    share = (time.perf_counter() - start) / max(1, len(scenarios))
    for i, scenario, out in zip(index, valid, outcomes):
        if out.status == "error":
            records[i] = error_record(out.error) if out.error is not None else {
                "status": "error", "error": out.message, "finished_at": _now()}
        else:
            records[i] = {**{k: out.metrics[k] for k in METRIC_KEYS}, "P0": scenario.P0, "status": out.status,
                          "error": out.message}
    finished = _now()
    for r in records:
        r.update(case_s=share, worker=worker)
        r.setdefault("finished_at", finished)
    return records  # type: ignore[return-value]

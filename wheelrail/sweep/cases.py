"""One case of a study, run on a worker: what the sweep and the report both run.

A case is a scenario as plain data (:class:`Case`); :func:`run_case` runs it and returns
its *record*: status ("ok" | "warning" | "error"), error message, the metrics of
:data:`METRIC_KEYS`, the static load per wheel P0 as run, timings and, from
:func:`run_case_series`, the time series the report plots.  A failure of the case itself
is an "error" record (it never stops the study); OSError and MemoryError (the machine, not
the case) propagate so the executor retries the case elsewhere.
"""
from __future__ import annotations

import datetime as _dt
import os
import socket
import time
from dataclasses import dataclass
from typing import Any, Mapping

#: Summary numbers copied into each record (see store.METRIC_COLUMNS for units).
METRIC_KEYS = (
    "w0_bar_max", "P_max", "P_min", "contact_loss_s", "iterations_mean", "iterations_max",
    "steps", "flagged_steps", "wall_s",
)
#: Time series a series record carries (SI units; w0, P, z are n_contacts x n_points, w n_dofs x n_points).
SERIES_KEYS = ("t", "w0", "P", "z", "w")


@dataclass(frozen=True)
class Case:
    """One run: its id (unique in the study), its swept parameters (axis name -> value or
    label; empty for the report) and its scenario (plain data, Scenario.to_dict)."""

    case_id: str
    params: tuple[tuple[str, Any], ...]
    scenario: Mapping[str, Any]


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def error_record(exc: BaseException, case_s: float = float("nan")) -> dict[str, Any]:
    message = " ".join(f"{type(exc).__name__}: {exc}".split())
    return {"status": "error", "error": message, "case_s": case_s, "finished_at": _now()}


def _run(scenario: Mapping[str, Any], fmu_dir: str | None, series: bool) -> dict[str, Any]:
    from ..run import run_scenario
    from ..io.results import summary
    from ..io.scenario_files import from_dict

    start = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        scn = from_dict(scenario)
        run = run_scenario(scn, fmu_dir=fmu_dir)
        scn, result = run.scenario, run.result  # as run: a vehicle FMU's P0 fixed
        s = summary(scn, result)
    except (OSError, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 -- any failure of the case is a result
        return {**error_record(exc, time.perf_counter() - start), "worker": worker}
    record = {k: s[k] for k in METRIC_KEYS}
    record.update(
        P0=scn.P0, status=s["status"], error=s["message"], case_s=time.perf_counter() - start,
        worker=worker, finished_at=_now(),
    )
    if series:
        record.update(t=result.t, w0=result.w0, P=result.P, z=result.z, w=result.w)
    return record


def run_case(scenario: Mapping[str, Any], fmu_dir: str | None = None) -> dict[str, Any]:
    """Run one case; its record with the metrics (module docstring)."""
    return _run(scenario, fmu_dir, series=False)


def run_case_series(scenario: Mapping[str, Any], fmu_dir: str | None = None) -> dict[str, Any]:
    """Run one case; its record with the metrics and the time series :data:`SERIES_KEYS`."""
    return _run(scenario, fmu_dir, series=True)

"""A sweep's results row: its columns, how a value is stored in each, and the directory fsync
both stores (wheelrail.sweep.store) commit with."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence


@dataclass(frozen=True)
class Column:
    """A results column; ``kind`` is "float", "int", "string" or "json" (JSON text)."""

    name: str
    kind: str


#: Every row's columns after the case parameters.
METRIC_COLUMNS: tuple[Column, ...] = (
    Column("status", "string"),  # "ok" | "warning" (steps accepted unconverged) | "error"
    Column("error", "string"),  # the error (or warning) message, one line; "" when ok
    Column("P0", "float"),  # the static load per wheel as run [N]: what `wheelrail stats` divides by
    Column("w0_bar_max", "float"),  # max rail deflection / w_static (-)
    Column("P_max", "float"),  # [N]
    Column("P_min", "float"),  # [N]
    Column("contact_loss_s", "float"),  # total time without contact [s]
    Column("iterations_mean", "float"),  # coupling iterations per step
    Column("iterations_max", "int"),
    Column("steps", "int"),
    Column("flagged_steps", "int"),
    Column("wall_s", "float"),  # the simulation's wall time on the worker [s]
    Column("case_s", "float"),  # the whole case on the worker, set-up included [s]
    Column("worker", "string"),  # host:pid that ran it
    Column("finished_at", "string"),  # UTC, ISO 8601
)
SCENARIO_COLUMN = Column("scenario", "json")  # the full scenario dict: `wheelrail run` input


def columns_for(params: Sequence[Column]) -> tuple[Column, ...]:
    return (Column("case_id", "string"), *params, *METRIC_COLUMNS, SCENARIO_COLUMN)


def fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def one_line(text: str) -> str:
    return " ".join(text.split()) if ("\n" in text or "\r" in text) else text


def encode(value: Any, kind: str) -> Any:
    if value is None:
        return None
    if kind == "json":
        return value if isinstance(value, str) else json.dumps(value, separators=(",", ":"))
    if kind == "float":
        return float(value)
    if kind == "int":
        return int(value)
    return one_line(str(value))


def decode_json(value: Any) -> Any:
    return json.loads(value) if isinstance(value, str) and value else value

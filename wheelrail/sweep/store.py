"""The append-only results store of a sweep folder.

``DIR/sweep.json`` (the manifest) names the format and the columns; the rows live in

* **parquet** (default): ``DIR/results.parquet/``, a dataset folder holding one part file
  per batch of finished cases (:class:`ParquetStore`; small parts are merged, so a sweep of
  n cases leaves a few dozen files, not n), each written to a temporary dot-file and moved
  into place with ``os.replace``, so a part is either whole or absent;
* **csv**: ``DIR/results.csv``, one line per case appended with a single ``write`` and
  ``fsync``; the last column ``crc32`` (8 hex digits, of the line before it) lets a reader
  drop a torn line, and the next writer cuts such a tail off before it appends.

One process writes a folder at a time (an ``flock`` on ``DIR/.lock``); readers need no lock.
"""
from __future__ import annotations

import csv
import fcntl
import io
import json
import logging
import math
import os
import zlib
from enum import Enum
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..atomic import atomic_write_bytes
from ..errors import ScenarioError
from .columns import METRIC_COLUMNS, SCENARIO_COLUMN, Column, columns_for, decode_json, encode, fsync_dir
from .parquet_store import ParquetStore

__all__ = [  # the columns' home is .columns; the folder's API is here
    "METRIC_COLUMNS", "SCENARIO_COLUMN", "Column", "columns_for", "CsvStore", "ParquetStore", "StoreFormat",
    "SweepLock", "open_store", "read_manifest", "read_results",
]

log = logging.getLogger(__name__)

MANIFEST = "sweep.json"
#: 2: the rows carry P0.  A folder of version 1 is still read; resuming it is refused.
MANIFEST_VERSION = 2


class StoreFormat(Enum):
    PARQUET = "parquet"
    CSV = "csv"

    @property
    def filename(self) -> str:
        return f"results.{self.value}"


# -- CSV ---------------------------------------------------------------------------------
def _csv_field(value: Any) -> str:
    if value is None:
        return ""
    return repr(value) if isinstance(value, float) else str(value)


def _csv_value(text: str, kind: str) -> Any:
    if kind == "float":
        return float(text) if text else math.nan
    if kind == "int":
        return int(text) if text else None
    if kind == "json":
        return decode_json(text)
    return text


class CsvStore:
    """``results.csv``: append-only, one fsync'd write per row, a CRC per line."""

    def __init__(self, path: Path, columns: Sequence[Column]) -> None:
        self.path = path
        self.columns = tuple(columns)
        self.header = ",".join(c.name for c in self.columns) + ",crc32"

    def _lines(self) -> tuple[list[str], int]:
        """The complete, intact data lines and the count of dropped (torn/corrupt) ones."""
        if not self.path.is_file():
            return [], 0
        parts = self.path.read_bytes().split(b"\n")
        good, bad = [], 0
        for raw in parts[1:-1]:  # parts[0]: the header; parts[-1]: b"" or a torn tail
            body, _, crc = raw.decode("utf-8", "replace").rpartition(",")
            if crc == f"{zlib.crc32(body.encode()):08x}":
                good.append(body)
            else:
                bad += 1
        bad += bool(parts[-1])
        if bad:
            log.warning("%s: %d torn or corrupt line(s) ignored", self.path, bad)
        return good, bad

    def prepare(self) -> None:
        """Before appending (lock held): check the header, cut off a torn tail."""
        data = self.path.read_bytes() if self.path.is_file() else b""
        if data and b"\n" in data:
            found = data.split(b"\n", 1)[0].decode("utf-8", "replace")
            if found != self.header:
                raise ScenarioError(f"{self.path} has other columns ({found}); use another --out folder")
        cut = data.rfind(b"\n") + 1 if b"\n" in data else 0
        if cut < len(data):
            log.warning("%s: cutting off a torn last line (%d bytes)", self.path, len(data) - cut)
            os.truncate(self.path, cut)
        if cut == 0:
            self._write((self.header + "\n").encode())
            fsync_dir(self.path.parent)

    def _write(self, data: bytes) -> None:
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)

    def _line(self, row: Mapping[str, Any]) -> str:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="").writerow(
            _csv_field(encode(row.get(c.name), c.kind)) for c in self.columns
        )
        body = buf.getvalue()
        return f"{body},{zlib.crc32(body.encode()):08x}\n"

    def append_many(self, rows: Sequence[Mapping[str, Any]]) -> None:
        """Whole lines in one write and one fsync (a crash can cut only the last line)."""
        if rows:
            self._write("".join(self._line(r) for r in rows).encode())

    def append(self, row: Mapping[str, Any]) -> None:
        self.append_many([row])

    def rows(self) -> list[dict[str, Any]]:
        """One row per case; a later row of a case (``--retry-errors``) replaces the earlier."""
        out: dict[str, dict[str, Any]] = {}
        for fields in csv.reader(self._lines()[0]):
            row = {c.name: _csv_value(f, c.kind) for c, f in zip(self.columns, fields)}
            out[row["case_id"]] = row
        return list(out.values())

    def statuses(self) -> dict[str, str]:
        """case_id -> status of every case with a row (the last row of a case wins)."""
        at = [c.name for c in self.columns].index("status")
        return {fields[0]: fields[at] for fields in csv.reader(self._lines()[0])}

    def done_ids(self) -> set[str]:
        return {line.split(",", 1)[0] for line in self._lines()[0]}


# -- the folder --------------------------------------------------------------------------
def _store(out_dir: Path, fmt: StoreFormat, columns: Sequence[Column]) -> CsvStore | ParquetStore:
    cls = CsvStore if fmt is StoreFormat.CSV else ParquetStore
    return cls(out_dir / fmt.filename, columns)


def read_manifest(out_dir: Path) -> dict[str, Any] | None:
    path = out_dir / MANIFEST
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        raise ScenarioError(f"{path} is not valid JSON") from None


class SweepLock:
    """An exclusive ``flock`` on ``DIR/.lock``; released when the process ends, however."""

    def __init__(self, out_dir: Path) -> None:
        out_dir.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(out_dir / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self._fd)
            raise ScenarioError(f"{out_dir} is in use by another sweep; wait for it or use another --out") from None
        os.ftruncate(self._fd, 0)
        os.write(self._fd, f"{os.getpid()}\n".encode())

    def release(self) -> None:
        if self._fd >= 0:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = -1


def open_store(
    out_dir: Path, fmt: StoreFormat, params: Sequence[Column], info: Mapping[str, Any]
) -> CsvStore | ParquetStore:
    """The folder's store, ready to append to (call with the folder's lock held).  A folder
    written by a sweep with other columns, in the other format or by an earlier results version
    raises ScenarioError."""
    columns = columns_for(params)
    manifest = read_manifest(out_dir)
    if manifest is not None:
        version = manifest.get("manifest_version", 1)
        if version < MANIFEST_VERSION:
            raise ScenarioError(
                f"{out_dir} holds a sweep of an earlier wheelrail (results version {version}, now {MANIFEST_VERSION}: "
                "its rows have no P0); resume it with that version or use another --out")
        if manifest.get("format") != fmt.value:
            found = manifest.get("format")
            raise ScenarioError(f"{out_dir} holds {found} results; pass --format {found} or use another --out")
        if [tuple(c) for c in manifest.get("columns", [])] != [(c.name, c.kind) for c in columns]:
            raise ScenarioError(f"{out_dir} holds the results of a sweep over other keys; use another --out")
    other = out_dir / (StoreFormat.CSV if fmt is StoreFormat.PARQUET else StoreFormat.PARQUET).filename
    if other.exists():
        raise ScenarioError(f"{out_dir} already holds {other.name}; use another --out")
    new_manifest = {
        "manifest_version": MANIFEST_VERSION,
        "format": fmt.value,
        "results": fmt.filename,
        "columns": [[c.name, c.kind] for c in columns],
        **info,
    }
    atomic_write_bytes(out_dir / MANIFEST, (json.dumps(new_manifest, indent=2) + "\n").encode())
    store = _store(out_dir, fmt, columns)
    store.prepare()
    return store


def read_results(out_dir: str | Path) -> tuple[list[dict[str, Any]], tuple[str, ...]]:
    """The rows of a sweep folder (any state, even while it runs) and its parameter keys."""
    d = Path(out_dir)
    manifest = read_manifest(d)
    if manifest is None:
        raise ScenarioError(f"{d} is not a sweep folder (no {MANIFEST})")
    fmt = StoreFormat(manifest["format"])
    columns = [Column(n, k) for n, k in manifest["columns"]]
    return _store(d, fmt, columns).rows(), tuple(manifest.get("param_keys", ()))

"""The parquet results store of a sweep folder: ``DIR/results.parquet/``, a dataset folder of
part files, one per batch of finished cases, small ones merged (:class:`ParquetStore`)."""
from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..atomic import atomic_write_bytes
from .columns import Column, decode_json, encode, fsync_dir

def _arrow_schema(columns: Sequence[Column]):  # noqa: ANN202
    import pyarrow as pa

    types = {"float": pa.float64(), "int": pa.int64(), "string": pa.string(), "json": pa.string()}
    return pa.schema([(c.name, types[c.kind]) for c in columns])


#: Parts of a tier merged into one at a time, and the factor between the tiers of part sizes
#: (tier 0: 1-15 rows, 1: 16-255, 2: 256-1023, then FULL): n cases leave at most
#: 3 x (PART_FAN - 1) + n / MAX_PART_ROWS files (10,000 one-case batches: 10 files, not 10,000),
#: and a row is rewritten at most four times.
PART_FAN = 16
#: A part of at least this many rows is full: it is never merged with another full part.  A
#: merge of smaller ones holds them in memory (a row is ~1-2 kB with its scenario JSON: < 30 MB).
MAX_PART_ROWS = 1024
FULL = 3
#: ``part-<first>-<last>.parquet``: the rows of appends first..last (counted from 1).
_PART = re.compile(r"part-(\d+)-(\d+)\.parquet")
#: How often a reader lists the parts again when a merge removed one it was about to read.
_READ_ATTEMPTS = 5


@dataclass(frozen=True)
class _Part:
    first: int  # the append numbers it holds: first..last
    last: int
    rows: int

    @property
    def name(self) -> str:
        return f"part-{self.first:08d}-{self.last:08d}.parquet"

    @property
    def tier(self) -> int:
        """floor(log_PART_FAN(rows)), or FULL."""
        if self.rows >= MAX_PART_ROWS:
            return FULL
        tier, rows = 0, self.rows
        while rows >= PART_FAN:
            tier, rows = tier + 1, rows // PART_FAN
        return tier


def _list_parts(folder: Path) -> tuple[list[Path], list[tuple[int, int, Path]]]:
    """(legacy one-case parts ``part-<case_id>.parquet``, [(first, last, path)] in append order)
    without the parts a killed merge left behind (those inside another part's range)."""
    legacy, ranged = [], []
    for path in folder.glob("part-*.parquet"):
        m = _PART.fullmatch(path.name)
        if m:
            ranged.append((int(m[1]), int(m[2]), path))
        else:
            legacy.append(path)
    spans = [(a, b) for a, b, _ in ranged]
    live = [(a, b, p) for a, b, p in ranged if not any(x <= a and b <= y and (x, y) != (a, b) for x, y in spans)]
    return sorted(legacy), sorted(live, key=lambda part: part[1])


class ParquetStore:
    """``results.parquet/``: one part file per append (a batch of finished cases), each whole or
    absent, and small parts merged (:meth:`_mergeable`), so that the files stay few.

    A merge writes the merged part (fsync'd, then ``os.replace``) before it deletes the parts it
    holds: a kill in between leaves rows twice, and readers skip the parts another part's append
    range covers (:meth:`prepare` deletes them).  A later row of a case (``--retry-errors``)
    replaces the earlier, as in the CSV store; legacy one-case parts (``part-<case_id>.parquet``,
    of earlier versions) come before every newer part.
    """

    def __init__(self, path: Path, columns: Sequence[Column]) -> None:
        self.path = path
        self.columns = tuple(columns)
        self._parts: list[_Part] = []  # the writer's view, in append order (set by prepare)

    def prepare(self) -> None:
        """Before appending (lock held): clear a killed write's temporary and a killed merge's parts."""
        import pyarrow.parquet as pq

        self.path.mkdir(parents=True, exist_ok=True)
        for stale in self.path.glob(".part-*"):  # temporaries of writes that were killed
            stale.unlink(missing_ok=True)
        _, live = _list_parts(self.path)
        kept = {p for _, _, p in live}
        for path in self.path.glob("part-*.parquet"):
            if _PART.fullmatch(path.name) and path not in kept:
                path.unlink(missing_ok=True)  # already in the part a killed merge wrote
        self._parts = [_Part(a, b, pq.read_metadata(p).num_rows) for a, b, p in live]

    def _write(self, part: _Part, table: Any) -> None:
        import pyarrow.parquet as pq

        buf = io.BytesIO()
        pq.write_table(table, buf)
        atomic_write_bytes(self.path / part.name, buf.getvalue())

    def append_many(self, rows: Sequence[Mapping[str, Any]]) -> None:
        """The rows as one part (fsync'd, then os.replace, then the folder fsync'd): the commit point."""
        import pyarrow as pa

        if not rows:
            return
        n = self._parts[-1].last + 1 if self._parts else 1
        part = _Part(n, n, len(rows))
        records = [{c.name: encode(row.get(c.name), c.kind) for c in self.columns} for row in rows]
        self._write(part, pa.Table.from_pylist(records, schema=_arrow_schema(self.columns)))
        fsync_dir(self.path)
        self._parts.append(part)
        self._merge()

    def append(self, row: Mapping[str, Any]) -> None:
        self.append_many([row])

    def _mergeable(self) -> int:
        """How many of the last parts to merge into one (0: none).  The tiers stay non-increasing
        from the oldest part to the newest, with fewer than PART_FAN parts in each tier below
        FULL: a newest part of a higher tier than the one before it takes in the last parts of
        lower tiers, and PART_FAN parts of one tier below FULL become one."""
        tiers = [p.tier for p in self._parts]
        if len(tiers) >= 2 and tiers[-2] < tiers[-1]:
            run = 1
            while run < len(tiers) and tiers[-1 - run] < tiers[-1]:
                run += 1
            return run
        if len(tiers) >= PART_FAN and tiers[-1] < FULL and len(set(tiers[-PART_FAN:])) == 1:
            return PART_FAN
        return 0

    def _merge(self) -> None:
        """Merge the last parts (:meth:`_mergeable`) until no run is long enough."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        while n := self._mergeable():
            run = self._parts[-n:]
            schema = _arrow_schema(self.columns)
            table = pa.concat_tables([pq.read_table(self.path / p.name, schema=schema) for p in run])
            merged = _Part(run[0].first, run[-1].last, table.num_rows)
            self._write(merged, table)
            fsync_dir(self.path)  # the merged part is durable before its parts go
            for p in run:
                (self.path / p.name).unlink()
            fsync_dir(self.path)
            self._parts[-n:] = [merged]

    def _table(self, names: Sequence[str] | None = None) -> Any:
        """The rows of every part in append order (legacy parts first), or None without parts."""
        import pyarrow as pa
        import pyarrow.dataset as ds

        schema = _arrow_schema(self.columns)
        for attempt in range(_READ_ATTEMPTS):
            if not self.path.is_dir():
                return None
            legacy, live = _list_parts(self.path)
            groups = ([[str(p) for p in legacy]] if legacy else []) + [str(p) for _, _, p in live]
            try:
                tables = [ds.dataset(g, format="parquet", schema=schema).to_table(columns=names) for g in groups]
            except FileNotFoundError:  # a merge (the writer runs) removed a part: list again
                if attempt + 1 == _READ_ATTEMPTS:
                    raise
                continue
            return pa.concat_tables(tables) if tables else None
        return None

    def done_ids(self) -> set[str]:
        table = self._table(["case_id"])
        return set(table.column("case_id").to_pylist()) if table is not None else set()

    def statuses(self) -> dict[str, str]:
        """case_id -> status of every case with a row (the last row of a case wins)."""
        table = self._table(["case_id", "status"])
        if table is None:
            return {}
        return dict(zip(table.column("case_id").to_pylist(), table.column("status").to_pylist()))

    def rows(self) -> list[dict[str, Any]]:
        """One row per case; a later row of a case (``--retry-errors``) replaces the earlier."""
        table = self._table()
        if table is None:
            return []
        json_cols = [c.name for c in self.columns if c.kind == "json"]
        out: dict[str, dict[str, Any]] = {}
        for row in table.to_pylist():
            for name in json_cols:
                row[name] = decode_json(row[name])
            for c in self.columns:
                if c.kind == "float" and row[c.name] is None:
                    row[c.name] = math.nan
            out[row["case_id"]] = row
        return list(out.values())

"""Measured rail profiles: a CSV of (x [m], z [m]) rows, z positive down (scenario key
``profile_file``).  A non-numeric first line is a header; ``#`` starts a comment line; ``;``
may separate the columns.  The file is read by the I/O layer
(:func:`wheelrail.io.scenario_files.read_profile_csv`) or by Track.fmu at run time; this module
parses its text."""
from __future__ import annotations

from pathlib import Path

from track_model.irregularity import ProfileIrregularity

from ..errors import ScenarioError

KEY = "profile_file"
#: What messages call the file (:func:`wheelrail.files.read_text`'s ``what``).
WHAT = f"`{KEY}`"


def parse_profile_csv(text: str, path: str | Path) -> ProfileIrregularity:
    """The profile of CSV ``text`` read from ``path``; ScenarioError naming the file, the line and the key."""
    name = Path(path).name
    rows: list[tuple[float, float]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        cells = line.strip()
        if not cells or cells.startswith("#"):
            continue
        parts = [s.strip() for s in cells.replace(";", ",").split(",")]
        try:
            if len(parts) != 2:
                raise ValueError
            rows.append((float(parts[0]), float(parts[1])))
        except ValueError:
            if not rows and lineno == 1:
                continue  # header line
            raise ScenarioError(
                f"`{KEY}` {name} line {lineno}: expected two numbers 'x, z' in m, got {cells!r}", key=KEY
            ) from None
    try:
        return ProfileIrregularity(tuple(r[0] for r in rows), tuple(r[1] for r in rows))
    except ValueError as exc:
        raise ScenarioError(f"`{KEY}` {name}: {exc} (columns x, z)", key=KEY) from None

"""Where outputs go, checked before any work starts: a run must not fail after an hour
because its --out is a file or a read-only folder."""
from __future__ import annotations

import os
from pathlib import Path

from ..errors import ScenarioError


def _writable_parent(path: Path, option: str) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    existing = parent
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise ScenarioError(f"{option} {str(path)!r}: {str(existing)!r} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ScenarioError(f"{option} {str(path)!r}: the folder {str(existing)!r} is not writable")


def check_output_folder(path: str | Path, option: str = "--out") -> Path:
    """``path`` as a folder to write into (it may exist); ScenarioError naming ``option``
    if it is a file or cannot be created or written."""
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise ScenarioError(f"{option} {str(p)!r} is a file, not a folder")
        if not os.access(p, os.W_OK | os.X_OK):
            raise ScenarioError(f"{option} {str(p)!r} is not writable")
        return p
    _writable_parent(p, option)
    return p


def check_output_file(path: str | Path, option: str = "--out", suffix: str | None = None) -> Path:
    """``path`` as a file to (re)write; ScenarioError naming ``option`` if it is a folder,
    has not the ``suffix``, or its folder cannot be written."""
    p = Path(path)
    if suffix is not None and p.suffix != suffix:
        raise ScenarioError(f"{option} must name a {suffix} file, got {str(path)!r}")
    if p.is_dir():
        raise ScenarioError(f"{option} {str(p)!r} is a folder, not a file")
    if p.exists() and not os.access(p, os.W_OK):
        raise ScenarioError(f"{option} {str(p)!r} is not writable")
    _writable_parent(p, option)
    return p

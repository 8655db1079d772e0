"""Atomic file writes, in one place: write beside the target, then ``os.replace``.

A reader sees the old file or the complete new one, never a half-written file, and a
killed writer leaves at most a hidden temporary (``.NAME.*``) that :func:`remove_stale`
clears.  New files get the mode the process umask allows (like ``open``), not
``mkstemp``'s 0600.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterable, Iterator


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_path(path: str | Path, fsync: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path``.

    The caller writes the temporary (any way it likes, e.g. a zip library).  On an
    exception, or an interrupt, the temporary is removed and ``path`` is untouched.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, _umask_mode())
        if fsync:
            with open(tmp_path, "rb") as f:
                os.fsync(f.fileno())
        os.replace(tmp_path, target)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: str | Path, data: bytes, fsync: bool = True) -> None:
    """Write ``data`` to ``path`` atomically (see the module docstring)."""
    with atomic_path(path, fsync=fsync) as tmp:
        tmp.write_bytes(data)


def remove_stale(folder: str | Path, patterns: Iterable[str]) -> None:
    """Delete the temporaries a killed writer left in ``folder``: hidden files matching
    ``patterns`` (e.g. ``".*.toml.*"`` for the temporaries of ``*.toml`` files)."""
    folder = Path(folder)
    if not folder.is_dir():
        return
    for pattern in patterns:
        for stale in folder.glob(pattern):
            if stale.is_file():
                stale.unlink(missing_ok=True)

"""Files on disk, in one place: the cache root, atomic file writes and atomic folder publishes.

* :func:`cache_root` -- where every cache of wheelrail lives (FMUs, the dynamic track's fits).
* :func:`atomic_path` / :func:`atomic_write_bytes` -- write beside the target, fsync, then
  ``os.replace``: a reader sees the old file or the complete new one, never a half-written
  file, and a killed writer leaves the old file and at most a hidden temporary (``.NAME.*``)
  that :func:`remove_stale` clears.
* :func:`publish_folder` -- build a folder under a hidden name beside its place, then rename
  it into place; a complete folder is never replaced (the first publisher wins).

New files and folders get the mode the process umask allows, as ``open`` and ``mkdir`` give
them: they are created with 0o666 (0o777) and ``O_EXCL`` under a unique name, so the kernel
applies the umask.  The umask is never read or set: ``os.umask`` is process-wide, and
setting it races between the threads of a process (a Dask worker's).
"""
from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import time
from pathlib import Path
from typing import Callable, Iterable, Iterator

#: Environment variables of the cache root, in order of precedence (then ~/.cache).
CACHE_ENV, XDG_ENV = "WHEELRAIL_CACHE", "XDG_CACHE_HOME"
#: Tries at a fresh temporary name (16 random hex digits each: a clash is already unlikely).
_NAME_TRIES = 100
#: A hidden build folder older than this is a killed publisher's (a build takes seconds).
STALE_FOLDER_AGE = 3600.0  # [s]


def cache_root() -> Path:
    """$WHEELRAIL_CACHE, else $XDG_CACHE_HOME/wheelrail, else ~/.cache/wheelrail."""
    base = os.environ.get(CACHE_ENV) or os.path.join(
        os.environ.get(XDG_ENV) or os.path.expanduser("~/.cache"), "wheelrail")
    return Path(base)


def _fresh(target: Path, make: Callable[[Path], None]) -> Path:
    """A new hidden name ``.NAME.<random>`` beside ``target``, created by ``make`` (which
    must fail with FileExistsError if the name exists)."""
    for _ in range(_NAME_TRIES):
        candidate = target.with_name(f".{target.name}.{secrets.token_hex(8)}")
        try:
            make(candidate)
        except FileExistsError:
            continue
        return candidate
    raise FileExistsError(f"no free temporary name beside {target}")


def _create_file(path: Path, mode: int) -> None:
    os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY | getattr(os, "O_CLOEXEC", 0), mode))


def _fsync(path: Path, directory: bool = False) -> None:
    """fsync a file, or a folder (its entries); a folder that cannot be opened is skipped."""
    flags = os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        if not directory:
            raise
        return
    try:
        os.fsync(fd)
    except OSError:
        if not directory:  # some file systems refuse fsync on a folder: the data is synced already
            raise
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path, fsync: bool = True, mode: int = 0o666) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is fsynced and replaces ``path``.

    The caller writes the temporary (any way it likes, e.g. a zip library or a compiler).
    On an exception, or an interrupt, the temporary is removed and ``path`` is untouched.
    ``mode`` is masked by the umask (0o777 for an executable)."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = _fresh(target, lambda p: _create_file(p, mode))
    try:
        yield tmp
        if fsync:
            _fsync(tmp)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    if fsync:
        _fsync(target.parent, directory=True)


def atomic_write_bytes(path: str | Path, data: bytes, fsync: bool = True) -> None:
    """Write ``data`` to ``path`` atomically (see the module docstring)."""
    with atomic_path(path, fsync=fsync) as tmp:
        tmp.write_bytes(data)


def publish_folder(path: str | Path, build: Callable[[Path], object]) -> bool:
    """Make the folder ``path`` exist, complete: unless it exists, ``build(tmp)`` fills a new
    hidden folder beside it, which is fsynced and renamed to ``path``.  An existing ``path``
    is never replaced: if another process published it first, this build is discarded.
    True if this call published it.  A killed publisher leaves only its hidden folder,
    removed by a later publish of the same ``path`` after :data:`STALE_FOLDER_AGE`."""
    target = Path(path)
    if target.is_dir():
        return False
    target.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_folders(target)
    tmp = _fresh(target, lambda p: os.mkdir(p, 0o777))
    try:
        build(tmp)
        for f in sorted(tmp.rglob("*")):
            if f.is_file():
                _fsync(f)
        _fsync(tmp, directory=True)
        try:
            os.rename(tmp, target)  # fails on an existing, non-empty folder: never replaces one
        except OSError:
            if not target.is_dir():
                raise
            return False  # published by another process meanwhile: use that one
    finally:
        shutil.rmtree(tmp, ignore_errors=True)  # gone after a rename, a failed build's otherwise
    _fsync(target.parent, directory=True)
    return True


def _remove_stale_folders(target: Path) -> None:
    """Remove the hidden build folders of ``target`` older than :data:`STALE_FOLDER_AGE`."""
    now = time.time()
    for stale in target.parent.glob(f".{target.name}.*"):
        try:
            old = stale.is_dir() and now - stale.stat().st_mtime > STALE_FOLDER_AGE
        except OSError:
            continue
        if old:
            shutil.rmtree(stale, ignore_errors=True)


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

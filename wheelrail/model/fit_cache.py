"""The dynamic track's rational fits per contact offset, kept on disk between runs.

A car's far offsets (15-20 m) take 84-109 pole pairs each and 1-4 s of vector fitting
(:func:`track_model.multi_contact.fit_offset_receptance`); a process caches them in memory,
this module across processes: ``wheelrail run``, sweeps and every Track.fmu instantiation
(the FMU builds its track through :func:`wheelrail.model.assemble.track_setup`).

One ``.npz`` per fit in ``fits`` of the cache root (:func:`wheelrail.atomic.cache_root`:
``$WHEELRAIL_CACHE``, default ``~/.cache/wheelrail``, shared with the FMU cache), named by a
digest of everything the fit depends on: the track parameters, v, the offset, the tolerance
and the source of the fitting code, so a changed fit never comes from an old file.  Files
land atomically; one that cannot be read as a stable fit is refitted and replaced; a folder
that cannot be written only costs the refit.  ``WHEELRAIL_FIT_CACHE=off`` turns the disk
cache off.  The discrete track's ring modes (:func:`cached_ring_modes`) are kept the same way.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import io
import json
import os
import zipfile
from pathlib import Path
from typing import Any, Callable, TypeVar

import numpy as np
from threadpoolctl import threadpool_limits

import track_model
from track_model.discrete.cell import build_cell
from track_model.discrete.frequency import DEFAULT_N_BAYS, DEFAULT_N_EL
from track_model.discrete.modal import RingModes, ring_modes
from track_model.discrete.params import DiscreteTrackParams
from track_model.multi_contact import DEFAULT_COUPLING_TOL, OffsetFit, fit_offset_receptance
from track_model.params import TrackParams

from ..atomic import atomic_write_bytes, cache_root

T = TypeVar("T")

#: Environment variable: "off" disables the disk cache.
FIT_CACHE_ENV = "WHEELRAIL_FIT_CACHE"
#: The modules whose source a fit depends on.
_FIT_SOURCES = ("multi_contact.py", "pole_residue.py", "realisation.py", "offset_receptance.py", "receptance.py",
                "green.py", "params.py")


def fit_cache_dir() -> Path | None:
    """``fits`` in the cache root (:func:`wheelrail.atomic.cache_root`); None when
    $WHEELRAIL_FIT_CACHE is "off"."""
    if os.environ.get(FIT_CACHE_ENV, "").strip().lower() == "off":
        return None
    return cache_root() / "fits"


def _source_digest(folder: Path, names: tuple[str, ...]) -> str:
    """SHA-256 of the named source files of ``folder``, name and bytes, in order."""
    h = hashlib.sha256()
    for name in names:
        h.update(name.encode())
        h.update((folder / name).read_bytes())
    return h.hexdigest()


@functools.cache
def _code_digest() -> str:
    return _source_digest(Path(track_model.__file__).resolve().parent, _FIT_SOURCES)


def fit_key(params: TrackParams, v: float, xi: float, tol: float) -> str:
    """The digest naming the fit of (params, v, xi, tol) made by the current code."""
    data = {"params": dataclasses.asdict(params), "v": float(v), "xi": float(xi), "tol": float(tol),
            "code": _code_digest()}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:32]


def _read(path: Path | None, build: Callable[[Any], T]) -> T | None:
    """``build`` of the arrays in the .npz at ``path``; None when there is no path, or the file
    is absent, truncated, foreign or (``build`` raising ValueError) not a valid value."""
    if path is None:
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            return build(data)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None


def _load(path: Path) -> OffsetFit | None:
    return _read(path, OffsetFit.from_arrays)


def _computed_and_kept(path: Path | None, compute: Callable[[], T], arrays: Callable[[T], dict]) -> T:
    """``compute()`` under one BLAS thread, written to ``path`` as .npz (atomically) when there
    is one.  One thread: the fits' least-squares problems are thin (a few hundred unknowns) and
    the ring's eigenproblems small, and OpenBLAS's threads only wait on each other there: a fit
    2.5x slower on two idle cores, 10-20x when the other core is busy (a car's first run,
    bench/bench_command.py); the ring 3 s, not 70 s, on a busy machine."""
    with threadpool_limits(limits=1, user_api="blas"):
        value = compute()
    if path is not None:
        buf = io.BytesIO()
        np.savez(buf, **arrays(value))
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(path, buf.getvalue())
        except OSError:
            pass  # a read-only or full disk: the next run computes again
    return value


def cached_fit(params: TrackParams, v: float, xi: float, tol: float = DEFAULT_COUPLING_TOL) -> OffsetFit:
    """:func:`~track_model.multi_contact.fit_offset_receptance`, from the disk cache when it
    holds the fit (the arguments must be those of that function)."""
    folder = fit_cache_dir()
    path = None if folder is None else folder / f"offset-{fit_key(params, v, xi, tol)}.npz"
    fit = _read(path, OffsetFit.from_arrays)
    if fit is not None:
        return fit
    return _computed_and_kept(path, lambda: fit_offset_receptance(params, v, xi, tol), OffsetFit.to_arrays)


#: The modules whose source the discrete track's ring modes depend on (track_model/discrete).
_RING_SOURCES = ("params.py", "cell.py", "frequency.py", "modal.py")
_RING_ARRAYS = ("lam", "bloch", "weight", "out", "inp", "residual", "sleeper")


@functools.cache
def _ring_digest() -> str:
    return _source_digest(Path(track_model.__file__).resolve().parent / "discrete", _RING_SOURCES)


@functools.lru_cache(maxsize=4)
def cached_ring_modes(params: DiscreteTrackParams) -> RingModes:
    """:func:`track_model.discrete.modal.ring_modes` at its defaults, kept in memory and in
    ``fits`` of the cache root (the set-up takes seconds: 5 s for a Timoshenko UIC60 rail),
    named by a digest of the parameters and the source of track_model/discrete."""
    folder = fit_cache_dir()
    path = None
    if folder is not None:
        data = {"params": {k: str(v) if isinstance(v, str) else v for k, v in dataclasses.asdict(params).items()},
                "code": _ring_digest()}
        path = folder / f"ring-{hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:32]}.npz"
    modes = _read(path, lambda arrays: RingModes(build_cell(params, DEFAULT_N_EL), DEFAULT_N_BAYS,
                                                 **{name: arrays[name] for name in _RING_ARRAYS}))
    if modes is not None:
        return modes
    return _computed_and_kept(path, lambda: ring_modes(params),
                              lambda m: {name: getattr(m, name) for name in _RING_ARRAYS})

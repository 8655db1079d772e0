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


@functools.cache
def _code_digest() -> str:
    h = hashlib.sha256()
    folder = Path(track_model.__file__).resolve().parent
    for name in _FIT_SOURCES:
        h.update(name.encode())
        h.update((folder / name).read_bytes())
    return h.hexdigest()


def fit_key(params: TrackParams, v: float, xi: float, tol: float) -> str:
    """The digest naming the fit of (params, v, xi, tol) made by the current code."""
    data = {"params": dataclasses.asdict(params), "v": float(v), "xi": float(xi), "tol": float(tol),
            "code": _code_digest()}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:32]


def _load(path: Path) -> OffsetFit | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            return OffsetFit.from_arrays(data)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None  # absent, truncated or foreign: refit


def cached_fit(params: TrackParams, v: float, xi: float, tol: float = DEFAULT_COUPLING_TOL) -> OffsetFit:
    """:func:`~track_model.multi_contact.fit_offset_receptance`, from the disk cache when it
    holds the fit (the arguments must be those of that function)."""
    folder = fit_cache_dir()
    path = None if folder is None else folder / f"offset-{fit_key(params, v, xi, tol)}.npz"
    fit = None if path is None else _load(path)
    if fit is not None:
        return fit
    # one BLAS thread: the fit's least-squares problems are thin (a few hundred unknowns), and
    # OpenBLAS's threads only wait on each other there: 2.5x slower on two idle cores, 10-20x
    # when the other core is busy (a car's first run, bench/bench_command.py)
    with threadpool_limits(limits=1, user_api="blas"):
        fit = fit_offset_receptance(params, v, xi, tol)
    if path is None:
        return fit
    buf = io.BytesIO()
    np.savez(buf, **fit.to_arrays())
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(path, buf.getvalue())
    except OSError:
        pass  # a read-only or full disk: the next run fits again
    return fit


#: The modules whose source the discrete track's ring modes depend on (track_model/discrete).
_RING_SOURCES = ("params.py", "cell.py", "frequency.py", "modal.py")
_RING_ARRAYS = ("lam", "bloch", "weight", "out", "inp", "residual", "sleeper")


@functools.cache
def _ring_digest() -> str:
    h = hashlib.sha256()
    folder = Path(track_model.__file__).resolve().parent / "discrete"
    for name in _RING_SOURCES:
        h.update(name.encode())
        h.update((folder / name).read_bytes())
    return h.hexdigest()


@functools.lru_cache(maxsize=4)
def cached_ring_modes(params: DiscreteTrackParams) -> RingModes:
    """:func:`track_model.discrete.modal.ring_modes` at its defaults, kept in memory and in
    ``fits`` of the cache root (the set-up takes seconds: 5 s for a Timoshenko UIC60 rail),
    named by a digest of the parameters and the source of track_model/discrete."""
    folder = fit_cache_dir()
    if folder is None:
        with threadpool_limits(limits=1, user_api="blas"):
            return ring_modes(params)
    data = {"params": {k: str(v) if isinstance(v, str) else v for k, v in dataclasses.asdict(params).items()},
            "code": _ring_digest()}
    path = folder / f"ring-{hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:32]}.npz"
    try:
        with np.load(path, allow_pickle=False) as arrays:
            got = {name: arrays[name] for name in _RING_ARRAYS}
        return RingModes(build_cell(params, DEFAULT_N_EL), DEFAULT_N_BAYS, **got)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        pass  # absent, truncated or foreign: set up again
    with threadpool_limits(limits=1, user_api="blas"):  # many small eigenproblems: 3 s, not 70 s, on a busy machine
        modes = ring_modes(params)
    buf = io.BytesIO()
    np.savez(buf, **{name: getattr(modes, name) for name in _RING_ARRAYS})
    try:
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(path, buf.getvalue())
    except OSError:
        pass  # a read-only or full disk: the next run sets up again
    return modes

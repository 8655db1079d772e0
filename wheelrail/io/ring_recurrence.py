"""The rail gauges' mode recurrence, compiled: :func:`compiled_recurrence` for
:func:`track_model.observation.observe` (``recurrence=``).

:meth:`track_model.observation.ModalRing.outputs` defines the recurrence and steps it in numpy;
each of its steps is about ten passes over the ring's ~5000 modes, through memory.  Here the
ring's coefficients (the same arrays: ``ring.steps(h)``, ``ring.Ea``, ``ring.W``, ...) are laid
out once, and ``native/ring_recurrence.c`` makes one pass per step (about 3x faster on one
core; bench/bench_gauges.py).  The library is compiled on first use and kept in the cache
(:func:`fmu_src.standalone_compile.cached_library`).  Without a C compiler, or if the build
fails, :func:`compiled_recurrence` logs why once and returns None: the gauges then take numpy's
loop, with the same results to ~1e-14.
"""
from __future__ import annotations

import ctypes
import functools
import logging
from pathlib import Path
from typing import Callable

import numpy as np

from fmu_src.native.compile import NativeUnavailable
from fmu_src.standalone_compile import cached_library
from track_model.observation import PHASE_REFRESH, ModalRing, Recurrence

log = logging.getLogger(__name__)

SOURCE_DIR = Path(__file__).parent / "native"
#: -O3: the mode loops vectorise (the results do not depend on it: no reassociation, no FMA).
FLAGS = ("-O3",)
#: Samples per call into the library (and per progress report).
BLOCK = 2048

_DOUBLES = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
_INDICES = np.ctypeslib.ndpointer(dtype=np.int64, flags="C_CONTIGUOUS")
_LONG = ctypes.c_long


@functools.cache
def _library() -> ctypes.CDLL | None:
    try:
        lib = ctypes.CDLL(str(cached_library(SOURCE_DIR, "ring_recurrence", FLAGS)))
    except (NativeUnavailable, RuntimeError, OSError) as exc:
        log.warning("rail gauges: the compiled recurrence is unavailable (%s); stepping the modes in numpy", exc)
        return None
    lib.wr_ring_steps.restype = None
    lib.wr_ring_steps.argtypes = [_LONG, _LONG, _LONG, *[_DOUBLES] * 8, _DOUBLES, _LONG, _DOUBLES, _INDICES,
                                  _DOUBLES, _LONG, _LONG, _DOUBLES]
    return lib


def compiled_recurrence() -> Recurrence | None:
    """:func:`compiled_outputs`, or None (logged once) where the library cannot be built."""
    return compiled_outputs if _library() is not None else None


def _split(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.ascontiguousarray(z.real), np.ascontiguousarray(z.imag)


def _coefficients(ring: ModalRing, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(step sizes, 14, N) tables of (A, G0, G1) per sign and the phase rotation, re/im rows (the
    C file's row order), and each sample's table row (-1 for the first)."""
    sizes, step_of = np.unique(np.diff(t), return_inverse=True)
    table = np.empty((sizes.size, 14, ring.lam.size))
    for row, h in enumerate(sizes):
        A, G0, G1, rotate = ring.steps(float(h))
        table[row] = np.stack([part for z in (A[0], A[1], G0[0], G0[1], G1[0], G1[1], rotate)
                               for part in (z.real, z.imag)])
    return table, np.concatenate(([-1], step_of)).astype(np.int64)


def layout(ring: ModalRing, t: np.ndarray, P: np.ndarray, s0: np.ndarray) -> dict[str, np.ndarray]:
    """The arrays of ``wr_ring_steps``, by the C file's names and in its argument order (the
    coefficients, the initial state (8, N), then the history P, step_of, t)."""
    table, step_of = _coefficients(ring, t)
    (Ea_re, Ea_im), (W_re, W_im), (WK_re, WK_im) = _split(ring.Ea.T), _split(ring.W), _split(ring.W_kappa)
    state = np.zeros((8, ring.lam.size))
    state[0], state[1], state[2], state[3] = s0[0].real, s0[0].imag, s0[1].real, s0[1].imag
    return {"Ea_re": Ea_re, "Ea_im": Ea_im, "coef": table, "lam_im": np.ascontiguousarray(ring.lam.imag),
            "W_re": W_re, "W_im": W_im, "WK_re": WK_re, "WK_im": WK_im, "state": state,
            "P": np.ascontiguousarray(P, dtype=float), "step_of": step_of, "t": np.ascontiguousarray(t, dtype=float)}


def compiled_outputs(ring: ModalRing, t: np.ndarray, P: np.ndarray, s0: np.ndarray,
                     progress: Callable[[int], None] | None = None) -> np.ndarray:
    """What :meth:`ModalRing.outputs` returns, stepped by the compiled loop (module docstring)."""
    lib = _library()
    if lib is None:
        raise RuntimeError("the compiled ring recurrence is unavailable (see the log); use ModalRing.outputs")
    a = layout(ring, t, P, s0)
    P, t, step_of, state = a["P"], a["t"], a["step_of"], a["state"]
    coefficients = [a[name] for name in ("Ea_re", "Ea_im", "coef", "lam_im", "W_re", "W_im", "WK_re", "WK_im")]
    out = np.empty((t.size, ring.W.shape[0]))
    for b0 in range(0, t.size, BLOCK):
        b1 = min(b0 + BLOCK, t.size)
        lib.wr_ring_steps(ring.lam.size, P.shape[1], out.shape[1], *coefficients, state, b1 - b0, P[b0:b1],
                          step_of[b0:b1], t[b0:b1], b0, PHASE_REFRESH, out[b0:b1])
        if progress is not None:
            progress(b1 - b0 - (b0 == 0))
    return out

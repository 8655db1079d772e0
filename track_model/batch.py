"""The track of B cases at once: rail responses and irregularities as arrays over the case axis.

Every operation here is the single-case operation of :mod:`track_model.track`,
:mod:`track_model.realisation` and :mod:`track_model.irregularity` applied elementwise, in
the same order, so a case of a batch gets the same floating-point numbers as the case run
alone (the lockstep engine, :mod:`wheelrail.cosim.batch`, relies on it).

* :class:`BatchQuasiStatic` -- Eq. 5 per case: w0 = alpha(0; v) P.
* :class:`BatchDynamic` -- the moving Green's function per case, its pole sets padded with
  zeros to a common size, advanced with the exact first-order-hold update
  x(t+h) = E x + G0 P_start + G1 P_end.
* :class:`BatchIrregularity` -- z(v t) of every case at one instant.

Arrays come from ``xp`` (numpy by default; any numpy-compatible module, e.g. CuPy).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from .irregularity import Corrugation, NoIrregularity, ProfileIrregularity
from .realisation import DynamicResponse

#: 2 pi as Corrugation.__call__ computes it (2.0 * math.pi, folded once).
_TWO_PI = 2.0 * math.pi
#: Time points of the per-case irregularities computed at once (their z over the coming steps).
CHUNK = 512


def _dot_last(xp: Any, a: Any, b: Any) -> Any:
    """sum_j a[..., j] b[..., j]; numpy: one BLAS dot per case, as ``np.dot`` does alone."""
    if xp is np:
        return np.vecdot(a, b)
    return (a * b).sum(axis=-1)


@dataclass(frozen=True, eq=False)
class BatchQuasiStatic:
    """Eq. 5 for B cases: alpha0 [m/N] per case; no state."""

    alpha0: Any  # (B,)

    def deflection(self, P: Any, idx: Any) -> Any:
        return self.alpha0[idx] * P


class BatchDynamic:
    """:class:`~track_model.realisation.DynamicResponse` for B cases, one step size h.

    E, G0, G1   (B, n) complex step coefficients (zero beyond a case's own poles)
    residues    (B, n) complex, mult (B, n) float (zero-padded)
    poles       (B, n) complex (-1 in the padding: never divided by zero)
    valid       (B, n) bool, a case's own poles
    preload     (B,) bool: start from the steady state under the initial force

    States r are (B, n) complex modal states; padded entries stay exactly 0.  A step is
    :meth:`begin` (the part without the step-end force), :meth:`evaluate` for each guess of
    that force, :meth:`advance` with the accepted one.  The (B, n) intermediates live in
    buffers allocated once: a fresh array per operation would cost more than the arithmetic.
    """

    #: Below this fraction of the cases a guess is evaluated on gathered rows, above it on all.
    GATHER_BELOW = 1.0 / 3.0

    def __init__(self, E: Any, G0: Any, G1: Any, residues: Any, mult: Any, poles: Any, valid: Any,
                 preload: Any, hold_end: bool = False, xp: Any = np) -> None:
        self.E, self.G0, self.G1, self.residues, self.mult = E, G0, G1, residues, mult
        self.poles, self.valid, self.preload, self.hold_end, self.xp = poles, valid, preload, hold_end, xp
        B, n = E.shape
        self.B = B
        c = lambda: xp.zeros((B, n), complex)  # noqa: E731
        self._base, self._x, self._p = c(), c(), c()
        self._states = [c(), c()]
        self._rows = [c(), c(), c(), c(), xp.zeros((B, n))]  # gathered base, G0, G1, residues, mult
        self._P = xp.zeros(B)

    @classmethod
    def from_responses(cls, responses: Sequence[DynamicResponse], h: float, hold_end: bool = False,
                       xp: Any = np) -> "BatchDynamic":
        """Stack the per-case responses (each its own fit and pole count) for step h [s]."""
        B, n = len(responses), max(r.fit.poles.size for r in responses)
        E, G0, G1, res = (np.zeros((B, n), complex) for _ in range(4))
        mult, poles = np.zeros((B, n)), np.full((B, n), -1.0 + 0j)
        valid = np.zeros((B, n), bool)
        steps: dict[int, tuple] = {}  # per fit (cases at one speed share it): computed once
        for i, r in enumerate(responses):
            k = r.fit.poles.size
            if id(r.fit) not in steps:
                steps[id(r.fit)] = r.step_coefficients(h)
            E[i, :k], G0[i, :k], G1[i, :k] = steps[id(r.fit)]
            res[i, :k], mult[i, :k], poles[i, :k], valid[i, :k] = r.fit.residues, r.fit.mult, r.fit.poles, True
        preload = np.array([r.preload for r in responses], bool)
        a = xp.asarray
        return cls(a(E), a(G0), a(G1), a(res), a(mult), a(poles), a(valid), a(preload), hold_end, xp)

    @property
    def n(self) -> int:
        return self.E.shape[1]

    def initial(self, P: Any, idx: Any) -> Any:
        """Modal states at the start under forces P [N] of cases ``idx`` (DynamicResponse.initial)."""
        xp = self.xp
        pre = self.preload[idx]
        x = (-P)[:, None] / self.poles[idx]
        return xp.where(pre[:, None] & self.valid[idx], x, 0.0 + 0j)

    def deflection(self, x: Any, idx: Any) -> Any:
        """w0 [m] of modal states x of the cases ``idx``."""
        return _dot_last(self.xp, (self.residues[idx] * x).real, self.mult[idx])

    def begin(self, r: Any, P_start: Any) -> None:
        """Start a step from states r: E r (+ G0 P_start for the linear hold)."""
        xp = self.xp
        xp.multiply(self.E, r, out=self._base)
        if not self.hold_end:
            xp.multiply(self.G0, P_start[:, None], out=self._p)
            xp.add(self._base, self._p, out=self._base)

    def _step(self, base: Any, G0: Any, G1: Any, P: Any, out: Any, tmp: Any) -> Any:
        """The step-end states: base + G1 P, or (base + G0 P) + G1 P for the held force."""
        xp = self.xp
        Pc = P[:, None]
        if self.hold_end:
            xp.multiply(G0, Pc, out=tmp)
            xp.add(base, tmp, out=tmp)
            base = tmp
        xp.multiply(G1, Pc, out=out)
        return xp.add(base, out, out=out)

    def evaluate(self, P: Any, idx: Any) -> Any:
        """w0 [m] at the step end for the step-end forces P of the cases ``idx``."""
        xp = self.xp
        m = self.B if isinstance(idx, slice) else int(idx.size)
        if isinstance(idx, slice) or m >= self.GATHER_BELOW * self.B:
            if not isinstance(idx, slice):
                self._P[idx] = P
                P = self._P
            x = self._step(self._base, self.G0, self.G1, P, self._x, self._p)
            w = _dot_last(xp, xp.multiply(self.residues, x, out=self._p).real, self.mult)
            return w if isinstance(idx, slice) else w[idx]
        rows = [buf[:m] for buf in self._rows]
        for src, buf in zip((self._base, self.G0, self.G1, self.residues, self.mult), rows):
            xp.take(src, idx, axis=0, out=buf)
        base, G0, G1, res, mult = rows
        x = self._step(base, G0, G1, P, self._x[:m], self._p[:m])
        return _dot_last(xp, xp.multiply(res, x, out=self._p[:m]).real, mult)

    def advance(self, P: Any, r: Any) -> Any:
        """The states at the step end for the accepted forces P (a buffer other than ``r``)."""
        out = self._states[1] if r is self._states[0] else self._states[0]
        return self._step(self._base, self.G0, self.G1, P, out, self._p)


class BatchIrregularity:
    """z [m] of B cases at one instant (track.outputs): the rail's z(x) at x = v t, plus the
    wheel's own (a flat) where a case has one.

    Corrugations (and smooth rails) of cases without a wheel irregularity are evaluated
    together as arrays; every other case over chunks of coming time points (a measured
    profile by interpolation, anything else by calling it point by point).
    """

    def __init__(self, irregularities: Sequence[Callable[[float], float]], v: Sequence[float],
                 times: np.ndarray, xp: Any = np, wheel: Sequence[Callable[[float], float] | None] = ()) -> None:
        self.xp, self.times = xp, np.asarray(times, float)
        self.v = np.asarray(v, float)
        self._v = xp.asarray(self.v)
        self.B = B = len(irregularities)
        wheel = list(wheel) + [None] * (B - len(wheel))
        fast = [i for i, z in enumerate(irregularities)
                if isinstance(z, (Corrugation, NoIrregularity)) and wheel[i] is None]
        self._fast = xp.asarray(np.array(fast, dtype=np.intp))
        self._all_fast = len(fast) == B
        par = _corrugation_table([irregularities[i] for i in fast])
        self._e, self._x1, self._x2, self._lam = (xp.asarray(par[:, j]) for j in range(4))
        slow = sorted(set(range(B)) - set(fast))
        self._slow = [(i, irregularities[i], wheel[i]) for i in slow]
        self._slow_idx = xp.asarray(np.array(slow, dtype=np.intp))
        self._chunk_start, self._chunk = -1, np.empty((len(slow), 0))

    def at(self, k: int) -> Any:
        """z [m] of every case at time point k (time ``times[k]``)."""
        xp, t = self.xp, float(self.times[k])
        if self._all_fast:
            return self._corrugation(self._v * t)
        z = xp.zeros(self.B)
        if self._fast.size:
            z[self._fast] = self._corrugation(self._v[self._fast] * t)
        if not (0 <= k - self._chunk_start < self._chunk.shape[1]):
            self._chunk_start, self._chunk = k, self._slow_chunk(k)
        z[self._slow_idx] = xp.asarray(self._chunk[:, k - self._chunk_start])
        return z

    def _corrugation(self, x: Any) -> Any:
        """Corrugation.__call__ elementwise: 0 outside [x_z1, x_z2] or for e = 0 (the cosine
        only where it is needed: most of a run, most wheels are off their corrugation)."""
        xp, e = self.xp, self._e
        on = ~((x < self._x1) | (x > self._x2) | (e == 0.0))
        m = int(xp.count_nonzero(on))
        if m == 0:
            return xp.zeros(x.shape)
        if 2 * m > x.size:
            return xp.where(on, (-0.5 * e) * (1.0 - xp.cos(_TWO_PI * x / self._lam)), 0.0)
        z = xp.zeros(x.shape)
        z[on] = (-0.5 * e[on]) * (1.0 - xp.cos(_TWO_PI * x[on] / self._lam[on]))
        return z

    def _slow_chunk(self, k: int) -> np.ndarray:
        t = self.times[k:k + CHUNK]
        out = np.empty((len(self._slow), t.size))
        for j, (i, rail, wheel) in enumerate(self._slow):
            x = self.v[i] * t
            out[j] = _along(rail, x)
            if wheel is not None:
                out[j] += _along(wheel, x)
        return out


def _corrugation_table(irregularities: Sequence[Any]) -> np.ndarray:
    """(e, x_z1, x_z2, wavelength) per corrugation; e = 0 for a smooth rail."""
    rows = [(z.e, z.x_z1, z.x_z2, z.wavelength) if isinstance(z, Corrugation) else (0.0, 0.0, 0.0, 1.0)
            for z in irregularities]
    return np.array(rows, float).reshape(-1, 4)


def _along(z: Callable[[float], float], x: np.ndarray) -> np.ndarray:
    """z at the positions x [m], each value as z(x) gives it alone."""
    if isinstance(z, ProfileIrregularity):
        xs, zs = np.asarray(z.x), np.asarray(z.z)
        return np.where((x < xs[0]) | (x > xs[-1]), 0.0, np.interp(x, xs, zs))
    if isinstance(z, (Corrugation, NoIrregularity)):
        e, x1, x2, lam = _corrugation_table([z])[0]
        on = ~((x < x1) | (x > x2) | (e == 0.0))
        return np.where(on, (-0.5 * e) * (1.0 - np.cos(_TWO_PI * x / lam)), 0.0)
    return np.array([z(float(xi)) for xi in x], float)

"""Interface updates x_next = update(x, x_tilde) for the fixed point x = F(x).

x is the interface guess fed to the subsystems and x_tilde = F(x) what they return; the
residual is r = x_tilde - x.  All values are scaled by ``scale`` (typical magnitudes) so
that interface quantities of different units are comparable.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import deque
from dataclasses import dataclass

import numpy as np


class InterfaceUpdate(ABC):
    """One update rule; ``begin_step`` is called at the start of every coupling step."""

    def begin_step(self) -> None:
        """Start a new step (a new fixed-point problem close to the last one)."""

    def forget(self) -> None:
        """Drop what was learnt of the map (it belongs to another contact regime)."""
        self.begin_step()

    @abstractmethod
    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        """Next guess from the current guess and its image."""


class FixedPoint(InterfaceUpdate):
    """Plain fixed-point iteration x <- F(x) (diverges for loop gains above 1)."""

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        return x_tilde.copy()


class ConstantRelaxation(InterfaceUpdate):
    """x <- x + omega (F(x) - x)."""

    def __init__(self, omega: float) -> None:
        if not 0.0 < omega <= 1.0:
            raise ValueError(f"`omega` must be in (0, 1], got {omega!r}")
        self.omega = omega

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        return x + self.omega * (x_tilde - x)


class Aitken(InterfaceUpdate):
    """Aitken's dynamic relaxation (Irons & Tuck; Küttler & Wall 2008).

    omega_k = -omega_{k-1} r_{k-1}.(r_k - r_{k-1}) / |r_k - r_{k-1}|^2; each step starts
    from the last factor of the previous step (or ``omega0``), limited to ``omega_max``.
    """

    def __init__(self, omega0: float = 0.01, omega_max: float = 1.0) -> None:
        if not 0.0 < omega0 <= omega_max:
            raise ValueError(f"`omega0` must be in (0, omega_max], got {omega0!r}")
        self.omega0, self.omega_max = omega0, omega_max
        self._omega = omega0
        self._r_prev: np.ndarray | None = None

    def begin_step(self) -> None:
        self._r_prev = None

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        r = x_tilde - x
        if self._r_prev is not None:
            dr = r - self._r_prev
            denom = float(dr @ dr)
            if denom > 0.0:
                omega = -self._omega * float(self._r_prev @ dr) / denom
                self._omega = float(np.clip(omega, -self.omega_max, self.omega_max)) or self.omega0
        self._r_prev = r
        return x + self._omega * r


#: Interface values up to which IQN-ILS computes in plain floats (a few wheels).
SMALL = 6


class IQNILS(InterfaceUpdate):
    """Interface quasi-Newton with an inverse Jacobian from least squares (Degroote et al.
    2009), reusing the secant information of the last ``reuse`` steps.

    V holds differences of residuals, W differences of images x_tilde; the update is
    x_next = x_tilde + W a with a = argmin |V a + r|.  Columns are filtered newest first
    (QR filter): a column whose new direction is below ``filter_eps`` of its norm is
    dropped, so old, nearly collinear information never swamps new.  With no columns yet
    the update is a constant relaxation ``omega0``.
    """

    def __init__(self, reuse: int = 8, omega0: float = 0.01, filter_eps: float = 1e-6) -> None:
        if reuse < 0:
            raise ValueError(f"`reuse` must be >= 0 steps, got {reuse!r}")
        self.reuse, self.omega0, self.filter_eps = reuse, omega0, filter_eps
        self._old: deque[list[tuple[np.ndarray, np.ndarray]]] = deque(maxlen=max(reuse, 1))
        self._cols: list[tuple[np.ndarray, np.ndarray]] = []
        self._last: tuple[np.ndarray, np.ndarray] | None = None  # (r, x_tilde)

    def begin_step(self) -> None:
        if self._cols and self.reuse > 0:
            self._old.appendleft(self._cols)
        self._cols, self._last = [], None

    def forget(self) -> None:
        """Drop all secant information, this step's and the reused steps' (it belongs to
        another contact regime)."""
        self._old.clear()
        self._cols, self._last = [], None

    def _newest(self) -> tuple[np.ndarray, np.ndarray] | None:
        if self._cols:
            return self._cols[-1]
        for step_cols in self._old if self.reuse > 0 else ():
            if step_cols:
                return step_cols[-1]
        return None

    def _newest_first(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The secant columns, this step's and the reused steps', newest first."""
        cols = list(reversed(self._cols))
        if self.reuse > 0:
            for step_cols in self._old:
                cols.extend(reversed(step_cols))
        return cols

    def _columns(self) -> _FilteredQR | None:
        cols = self._newest_first()
        return _filtered_columns(cols, self.filter_eps) if cols else None

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        r = x_tilde - x
        if self._last is not None:
            r_old, xt_old = self._last
            dv = r - r_old
            if (dv[0] != 0.0) if dv.size == 1 else dv.any():
                self._cols.append((dv, x_tilde - xt_old))
        self._last = (r, x_tilde.copy())
        if r.size == 1:  # one interface value: the QR filter keeps only the newest column
            col = self._newest()
            if col is None:
                return x + self.omega0 * r
            v, w = col
            return x_tilde - w * (r / v)
        if r.size <= SMALL:
            return self._small_update(x, x_tilde, r)
        cols = self._columns()
        if cols is None:
            return x + self.omega0 * r
        out = x_tilde.copy()
        for a_j, w_j in zip(cols.least_squares(-r), cols.W):
            out += a_j * w_j
        return out

    def _small_update(self, x: np.ndarray, x_tilde: np.ndarray, r: np.ndarray) -> np.ndarray:
        """:meth:`update` for a few interface values (a few wheels) in plain floats: the same
        filtered least squares, without numpy's per-call cost on 2-vectors (and the same
        operations in the same order: the sums start from 0 as ``sum`` does)."""
        cols = self._newest_first()
        if not cols:
            return x + self.omega0 * r
        n, eps, sqrt = r.size, self.filter_eps, math.sqrt
        Q: list[list[float]] = []
        R: list[list[float]] = []
        W: list[np.ndarray] = []
        for v, w in cols:
            vl = v.tolist()
            q = vl
            coeffs = []
            for qi in Q:
                c = 0
                for a, b in zip(qi, q):
                    c += a * b
                q = [b - c * a for a, b in zip(qi, q)]
                coeffs.append(c)
            qq = vv = 0
            for b in q:
                qq += b * b
            for b in vl:
                vv += b * b
            nq = sqrt(qq)
            if nq > eps * sqrt(vv) and nq > 0.0:
                Q.append([b / nq for b in q])
                R.append([*coeffs, nq])
                W.append(w)
            if len(Q) == n:
                break
        if not Q:
            return x + self.omega0 * r
        minus_r = [-b for b in r.tolist()]
        m = len(Q)
        y = []
        for q in Q:
            c = 0
            for a, b in zip(q, minus_r):
                c += a * b
            y.append(c)
        coef = [0.0] * m
        for i in range(m - 1, -1, -1):
            c = 0
            for j in range(i + 1, m):
                c += R[j][i] * coef[j]
            coef[i] = (y[i] - c) / R[i][i]
        out = x_tilde.tolist()
        for a_j, w_j in zip(coef, W):
            out = [o + a_j * wv for o, wv in zip(out, w_j.tolist())]
        return np.array(out)


@dataclass
class _FilteredQR:
    """The kept secant columns as V = Q R (modified Gram-Schmidt, newest first) with their W."""

    Q: list[np.ndarray]
    R: list[list[float]]  # R[j]: column j of R, entries 0..j
    W: list[np.ndarray]

    def least_squares(self, b: np.ndarray) -> list[float]:
        """a = argmin |V a - b| = R^-1 Q^T b (back substitution)."""
        m = len(self.Q)
        y = [float(q @ b) for q in self.Q]
        a = [0.0] * m
        for i in range(m - 1, -1, -1):
            a[i] = (y[i] - sum(self.R[j][i] * a[j] for j in range(i + 1, m))) / self.R[i][i]
        return a


def _filtered_columns(cols: list[tuple[np.ndarray, np.ndarray]], eps: float) -> _FilteredQR | None:
    """The (v, w) column pairs given newest first, filtered: a column whose residual difference
    v adds a new direction below ``eps`` of its norm is dropped (QR filter), at most dim v."""
    Q: list[np.ndarray] = []
    R: list[list[float]] = []
    W: list[np.ndarray] = []
    for v, w in cols:
        q = v.copy()
        coeffs = []
        for qi in Q:
            c = float(qi @ q)
            q -= c * qi
            coeffs.append(c)
        nq = math.sqrt(float(q @ q))
        if nq > eps * math.sqrt(float(v @ v)) and nq > 0.0:
            Q.append(q / nq)
            R.append([*coeffs, nq])
            W.append(w)
        if len(Q) == v.size:
            break
    return _FilteredQR(Q, R, W) if Q else None

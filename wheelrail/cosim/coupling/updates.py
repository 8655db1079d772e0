"""Interface updates x_next = update(x, x_tilde) for the fixed point x = F(x).

x is the interface guess fed to the subsystems and x_tilde = F(x) what they return; the
residual is r = x_tilde - x.  All values are scaled by ``scale`` (typical magnitudes) so
that interface quantities of different units are comparable.

Each update's formulas are written once, as the functions at the top of this module.  They
are elementwise: every number in them is a float (one interface value of one run) or an
array over a case axis (one interface value of B runs, :mod:`wheelrail.cosim.batch.updates`
calls the same functions), so a batch case follows exactly the iterates it would follow alone.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from operator import neg, sub
from typing import Any

import numpy as np

#: IQN-ILS's QR filter: a secant column whose new direction is below this fraction of its
#: norm is dropped; small, so that only nearly collinear (old) information goes.
FILTER_EPS = 1e-6


# -- the formulas (a number: a float, or an array over the case axis) ----------------------
def relaxation(x: Any, r: Any, omega: Any) -> Any:
    """The relaxed step x + omega r (constant relaxation, Aitken, IQN-ILS without columns)."""
    return x + omega * r


def aitken_factor(xp: Any, omega: Any, r_dot_dr: Any, dr_dot_dr: Any, omega0: Any, omega_max: float) -> Any:
    """Aitken's next factor -omega r_{k-1}.(r_k - r_{k-1}) / |r_k - r_{k-1}|^2 (Küttler &
    Wall 2008) limited to +-omega_max; ``omega0`` where it comes out 0.  ``xp``: numpy, or
    the batch's array module."""
    omega = xp.clip(-omega * r_dot_dr / dr_dot_dr, -omega_max, omega_max)
    return xp.where(omega == 0.0, omega0, omega)


def _dot(a: Sequence[Any], b: Sequence[Any]) -> Any:
    """sum_i a_i b_i, from 0 in index order."""
    c = 0.0
    for p, q in zip(a, b):
        c += p * q
    return c


def secant_column(r: Sequence[Any], r_last: Sequence[Any], x_tilde: Sequence[Any], xt_last: Sequence[Any],
                  sqrt: Callable[[Any], Any]) -> tuple[list[Any], list[Any], Any, Any]:
    """IQN-ILS's secant column from two iterations: v = r - r_last, w = x_tilde - xt_last,
    |v|, and whether it is kept (|v| > 0: a zero difference carries no direction)."""
    v = list(map(sub, r, r_last))
    v_norm = sqrt(_dot(v, v))
    return v, list(map(sub, x_tilde, xt_last)), v_norm, v_norm > 0.0


def unit(q: Sequence[Any], norm: Any) -> list[Any]:
    """q / |q|."""
    return [b / norm for b in q]


#: A kept secant column (v, w, |v|, v / |v|).
Column = tuple[Sequence[Any], Sequence[Any], Any, Sequence[Any]]


def secant_proposal(x_tilde: Sequence[Any], minus_r: Sequence[Any], columns: Iterable[Column], eps: float,
                    sqrt: Callable[[float], float]) -> list[Any] | None:
    """IQN-ILS's x_tilde + W a with a = argmin |V a + r| (Degroote et al. 2009), None
    without columns.

    The columns, given newest first, are filtered as they are orthonormalised by modified
    Gram-Schmidt, V = Q R (the QR filter): a column whose new
    direction q is at most ``eps`` of |v| is dropped, and at most dim r are kept; then
    a = R^-1 Q^T (-r) by back substitution.  The newest column is kept as it is (q = v,
    |q| = |v| > eps |v| for eps < 1); for one interface value it is the only one, which
    is how a batch of one-value cases calls this, each number an array over the cases.
    Every sum starts from 0 and runs in index order."""
    it = iter(columns)
    newest = next(it, None)
    if newest is None:
        return None
    v, w, v_norm, v_unit = newest  # kept as it is: q = v, |q| = |v| > eps |v|
    Q: list[Sequence[Any]] = [v_unit]
    R: list[list[Any]] = [[v_norm]]  # R[j]: column j of R, entries 0..j
    W: list[Sequence[Any]] = [w]
    n = len(minus_r)
    for v, w, v_norm, _ in it if n > 1 else ():
        q, R_j = v, []
        for qi in Q:
            c = _dot(qi, q)
            q = [b - c * a for a, b in zip(qi, q)]
            R_j.append(c)
        nq = sqrt(_dot(q, q))
        if nq > eps * v_norm and nq > 0.0:
            Q.append(unit(q, nq))
            R.append([*R_j, nq])
            W.append(w)
            if len(Q) == n:  # V spans the space: older columns add nothing
                break
    m = len(Q)
    a: list[Any] = [0.0] * m
    for i in range(m - 1, -1, -1):
        c = 0.0
        for j in range(i + 1, m):
            c += R[j][i] * a[j]
        a[i] = (_dot(Q[i], minus_r) - c) / R[i][i]
    out = x_tilde
    for a_j, w_j in zip(a, W):
        out = [o + a_j * w for o, w in zip(out, w_j)]
    return out


# -- the updates of one run ----------------------------------------------------------------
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
        return relaxation(x, x_tilde - x, self.omega)


class Aitken(InterfaceUpdate):
    """Aitken's dynamic relaxation (Irons & Tuck; Küttler & Wall 2008): :func:`aitken_factor`;
    each step starts from the last factor of the previous step (or ``omega0``)."""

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
                self._omega = float(aitken_factor(np, self._omega, float(self._r_prev @ dr), denom,
                                                  self.omega0, self.omega_max))
        self._r_prev = r
        return relaxation(x, r, self._omega)


class IQNILS(InterfaceUpdate):
    """Interface quasi-Newton with an inverse Jacobian from least squares (Degroote et al.
    2009), reusing the secant information of the last ``reuse`` steps.

    V holds differences of residuals, W differences of images x_tilde; the update is
    x_next = x_tilde + W a with a = argmin |V a + r|.  Columns are filtered newest first
    (QR filter): a column whose new direction is below ``filter_eps`` of its norm is
    dropped, so old, nearly collinear information never swamps new.  With no columns yet
    the update is a constant relaxation ``omega0``.

    It computes in plain floats, whatever the number of interface values: they are a few
    (one or two per wheel), where numpy's cost per call exceeds the arithmetic.
    """

    def __init__(self, reuse: int = 8, omega0: float = 0.01, filter_eps: float = FILTER_EPS) -> None:
        if reuse < 0:
            raise ValueError(f"`reuse` must be >= 0 steps, got {reuse!r}")
        if not 0.0 <= filter_eps < 1.0:  # < 1: a lone column is never filtered out
            raise ValueError(f"`filter_eps` must be in [0, 1), got {filter_eps!r}")
        self.reuse, self.omega0, self.filter_eps = reuse, omega0, filter_eps
        self._cols: list[Column] = []  # this step's columns and the reused steps', newest first
        self._n_step = 0  # how many of them this step made
        self._n_old: deque[int] = deque(maxlen=max(reuse, 1))  # the reused steps' counts, newest first
        self._last: tuple[list[float], list[float]] | None = None  # (r, x_tilde)

    def begin_step(self) -> None:
        if self.reuse == 0:
            self._cols.clear()
        elif self._n_step:  # a step that made columns is reused; the oldest beyond `reuse` go
            self._n_old.appendleft(self._n_step)
            del self._cols[sum(self._n_old):]
        self._n_step, self._last = 0, None

    def forget(self) -> None:
        """Drop all secant information, this step's and the reused steps' (it belongs to
        another contact regime)."""
        self._cols.clear()
        self._n_old.clear()
        self._n_step, self._last = 0, None

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        xs, xt = x.tolist(), x_tilde.tolist()
        r = list(map(sub, xt, xs))
        if self._last is not None:
            v, w, v_norm, kept = secant_column(r, self._last[0], xt, self._last[1], math.sqrt)
            if kept:
                self._cols.insert(0, (v, w, v_norm, unit(v, v_norm)))
                self._n_step += 1
        self._last = (r, xt)
        out = secant_proposal(xt, list(map(neg, r)), self._cols, self.filter_eps, math.sqrt)
        if out is None:
            return np.array([relaxation(a, b, self.omega0) for a, b in zip(xs, r)])
        return np.array(out)

"""Interface updates x_next = update(x, x_tilde) for the fixed point x = F(x).

x is the interface guess fed to the subsystems and x_tilde = F(x) what they return; the
residual is r = x_tilde - x.  All values are scaled by ``scale`` (typical magnitudes) so
that interface quantities of different units are comparable.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque

import numpy as np


class InterfaceUpdate(ABC):
    """One update rule; ``begin_step`` is called at the start of every coupling step."""

    def begin_step(self) -> None:
        """Start a new step (a new fixed-point problem close to the last one)."""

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

    def _newest(self) -> tuple[np.ndarray, np.ndarray] | None:
        if self._cols:
            return self._cols[-1]
        for step_cols in self._old if self.reuse > 0 else ():
            if step_cols:
                return step_cols[-1]
        return None

    def _columns(self) -> tuple[np.ndarray, np.ndarray] | None:
        cols = list(reversed(self._cols))
        if self.reuse > 0:
            for step_cols in self._old:
                cols.extend(reversed(step_cols))
        if not cols:
            return None
        V_keep, W_keep, Q = [], [], []
        for v, w in cols:
            q = v.copy()
            for qi in Q:
                q -= (qi @ q) * qi
            nq = float(np.linalg.norm(q))
            if nq > self.filter_eps * float(np.linalg.norm(v)) and nq > 0.0:
                Q.append(q / nq)
                V_keep.append(v)
                W_keep.append(w)
            if len(Q) == v.size:
                break
        return np.column_stack(V_keep), np.column_stack(W_keep)

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        r = x_tilde - x
        if self._last is not None:
            r_old, xt_old = self._last
            dv = r - r_old
            if dv.any():
                self._cols.append((dv, x_tilde - xt_old))
        self._last = (r, x_tilde.copy())
        if r.size == 1:  # one interface value: the QR filter keeps only the newest column
            col = self._newest()
            if col is None:
                return x + self.omega0 * r
            v, w = col
            return x_tilde - w * (r / v)
        cols = self._columns()
        if cols is None:
            return x + self.omega0 * r
        V, W = cols
        a, *_ = np.linalg.lstsq(V, -r, rcond=None)
        return x_tilde + W @ a


class Bracketed(InterfaceUpdate):
    """Safeguard for a scalar loop x = F(x) with F non-increasing (a positive track
    compliance in series with a positive contact stiffness: P -> u_rail -> P).

    Then each evaluation brackets the root: r = F(x) - x > 0 means x < x* <= F(x), and
    r < 0 means F(x) <= x* < x.  The wrapped update proposes the next guess; a proposal
    outside the current bracket (a quasi-Newton step taken with a secant from another
    contact regime, e.g. at contact loss or regain) is replaced by a regula-falsi point
    between the evaluated guesses on either side (Illinois variant); with guesses on one
    side only, by the far bound (an image F(x)); else by the bracket's midpoint.  The
    bracket is reset every step.
    """

    def __init__(self, inner: InterfaceUpdate) -> None:
        self.inner = inner
        self.begin_step()

    def begin_step(self) -> None:
        self.inner.begin_step()
        self._lo, self._hi = -np.inf, np.inf  # the bracket
        self._below: list[float] | None = None  # [x, r] of the best guess with r > 0
        self._above: list[float] | None = None  # [x, r] of the best guess with r < 0
        self._side = 0  # side replaced last by a safeguard step (Illinois)

    def _record(self, xv: float, r: float) -> None:
        if r > 0:
            self._lo, self._hi = max(self._lo, xv), min(self._hi, xv + r)
            if self._below is None or xv >= self._below[0]:
                self._below = [xv, r]
        elif r < 0:
            self._lo, self._hi = max(self._lo, xv + r), min(self._hi, xv)
            if self._above is None or xv <= self._above[0]:
                self._above = [xv, r]

    def _safe_point(self) -> float:
        lo, hi, b, a = self._lo, self._hi, self._below, self._above
        if b is not None and a is not None and b[1] != a[1]:
            x = b[0] - b[1] * (a[0] - b[0]) / (a[1] - b[1])
            if lo < x < hi:
                return x
        # one side evaluated only: its image F(x) is the far bound; evaluate there (it is
        # the root itself when the loop saturates, e.g. P = 0 once the wheel lifts off)
        if a is None and b is not None:
            return hi
        if b is None and a is not None:
            return lo
        return 0.5 * (lo + hi)

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        xv = float(x[0])
        r = float(x_tilde[0]) - xv
        side = 1 if r > 0 else -1
        if self._side == side:  # Illinois: the same end retained twice, halve the other's weight
            other = self._above if side > 0 else self._below
            if other is not None:
                other[1] *= 0.5
        self._record(xv, r)
        proposal = self.inner.update(x, x_tilde)
        p = float(proposal[0])
        if self._lo < self._hi and not (self._lo < p < self._hi):
            self._side = side
            return np.array([self._safe_point()])
        self._side = 0
        return proposal

"""Interface updates x_next = update(x, x_tilde) for the fixed point x = F(x).

x is the interface guess fed to the subsystems and x_tilde = F(x) what they return; the
residual is r = x_tilde - x.  All values are scaled by ``scale`` (typical magnitudes) so
that interface quantities of different units are comparable.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
import math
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
            if (dv[0] != 0.0) if dv.size == 1 else dv.any():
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
    r < 0 means F(x) <= x* < x.  The wrapped update proposes the next guess; it is taken
    when it lies inside the bracket and the bracket keeps shrinking (at least halving
    over two updates).  Otherwise -- a quasi-Newton step taken with a secant from another
    contact regime, e.g. at contact loss or regain -- the next guess is the Illinois
    regula-falsi point between the evaluated guesses on either side, after trying each
    bound that is an image F(x) (the root itself when the loop saturates at P = 0);
    failing those, the midpoint.  The bracket is reset every step.
    """

    def __init__(self, inner: InterfaceUpdate) -> None:
        self.inner = inner
        self.begin_step()

    def begin_step(self) -> None:
        self.inner.begin_step()
        self._lo, self._hi = -np.inf, np.inf  # the bracket
        self._below: list[float] | None = None  # [x, r] of the best guess with r > 0
        self._above: list[float] | None = None  # [x, r] of the best guess with r < 0
        self._replaced = 0  # +1 / -1: which end the last evaluation replaced (Illinois)
        self._widths: list[float] = []
        self._image_lo = self._image_hi = False  # a bound is an image F(x), not yet evaluated

    def _record(self, xv: float, xt: float) -> None:
        r = xt - xv
        if r > 0:
            if xv >= self._lo:
                self._lo, self._image_lo = xv, False
            if xt < self._hi:
                self._hi, self._image_hi = xt, True
            if self._below is None or xv >= self._below[0]:
                if self._replaced == 1 and self._above is not None:
                    self._above[1] *= 0.5  # the same end twice in a row: Illinois
                self._below, self._replaced = [xv, r], 1
        elif r < 0:
            if xt > self._lo:
                self._lo, self._image_lo = xt, True
            if xv <= self._hi:
                self._hi, self._image_hi = xv, False
            if self._above is None or xv <= self._above[0]:
                if self._replaced == -1 and self._below is not None:
                    self._below[1] *= 0.5
                self._above, self._replaced = [xv, r], -1

    def _safe_point(self) -> float:
        lo, hi, b, a = self._lo, self._hi, self._below, self._above
        # an image bound not evaluated yet: where the loop saturates (P = 0 once the wheel
        # lifts off) it is the root itself, else it tightens the bracket from the far side
        if self._image_lo and math.isfinite(lo):
            return lo
        if self._image_hi and math.isfinite(hi):
            return hi
        if b is not None and a is not None and b[1] != a[1]:
            x = b[0] - b[1] * (a[0] - b[0]) / (a[1] - b[1])
            if lo < x < hi:
                return x
        return 0.5 * (lo + hi)

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        self._record(float(x[0]), float(x_tilde[0]))
        proposal = self.inner.update(x, x_tilde)
        lo, hi = self._lo, self._hi
        if not lo < hi:
            return proposal
        widths = self._widths
        widths.append(hi - lo)
        stalled = len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]
        p = float(proposal[0])
        if stalled or not (lo < p < hi):
            return np.array([self._safe_point()])
        return proposal

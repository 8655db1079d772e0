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

    def _columns(self) -> _FilteredQR | None:
        cols = list(reversed(self._cols))
        if self.reuse > 0:
            for step_cols in self._old:
                cols.extend(reversed(step_cols))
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
        cols = self._columns()
        if cols is None:
            return x + self.omega0 * r
        out = x_tilde.copy()
        for a_j, w_j in zip(cols.least_squares(-r), cols.W):
            out += a_j * w_j
        return out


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


class Bracket:
    """The bracket of the root of one interface value x = F(x), F non-increasing (a
    positive track compliance in series with a positive contact stiffness: P -> u_rail -> P).

    Each evaluation brackets the root: r = F(x) - x > 0 means x < x* <= F(x), and r < 0
    means F(x) <= x* < x.  :meth:`safe_point` is where to evaluate next when a proposal is
    not to be trusted: each bound that is an image F(x) first (the root itself when the loop
    saturates at P = 0), then the Illinois regula-falsi point between the evaluated guesses
    on either side, failing those the midpoint.
    """

    def __init__(self) -> None:
        self.lo, self.hi = -np.inf, np.inf
        self._below: list[float] | None = None  # [x, r] of the best guess with r > 0
        self._above: list[float] | None = None  # [x, r] of the best guess with r < 0
        self._replaced = 0  # +1 / -1: which end the last evaluation replaced (Illinois)
        self._widths: list[float] = []
        self._image_lo = self._image_hi = False  # a bound is an image F(x), not yet evaluated

    def record(self, xv: float, xt: float) -> None:
        r = xt - xv
        if r > 0:
            if xv >= self.lo:
                self.lo, self._image_lo = xv, False
            if xt < self.hi:
                self.hi, self._image_hi = xt, True
            if self._below is None or xv >= self._below[0]:
                if self._replaced == 1 and self._above is not None:
                    self._above[1] *= 0.5  # the same end twice in a row: Illinois
                self._below, self._replaced = [xv, r], 1
        elif r < 0:
            if xt > self.lo:
                self.lo, self._image_lo = xt, True
            if xv <= self.hi:
                self.hi, self._image_hi = xv, False
            if self._above is None or xv <= self._above[0]:
                if self._replaced == -1 and self._below is not None:
                    self._below[1] *= 0.5
                self._above, self._replaced = [xv, r], -1

    def safe_point(self) -> float:
        lo, hi, b, a = self.lo, self.hi, self._below, self._above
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

    def guard(self, p: float) -> float:
        """``p`` if it lies inside the bracket and the bracket keeps shrinking (at least
        halving over two updates), else :meth:`safe_point`; ``p`` while there is no bracket."""
        lo, hi = self.lo, self.hi
        if not lo < hi:
            return p
        widths = self._widths
        widths.append(hi - lo)
        stalled = len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]
        if stalled or not (lo < p < hi):
            return self.safe_point()
        return p


class Bracketed(InterfaceUpdate):
    """Safeguard for a scalar loop x = F(x) with F non-increasing (:class:`Bracket`).

    The wrapped update proposes the next guess; it is taken when it lies inside the bracket
    and the bracket keeps shrinking.  Otherwise -- a quasi-Newton step taken with a secant
    from another contact regime, e.g. at contact loss or regain -- the next guess is the
    bracket's safe point.  The bracket is reset every step.
    """

    def __init__(self, inner: InterfaceUpdate) -> None:
        self.inner = inner
        self.begin_step()

    def begin_step(self) -> None:
        self.inner.begin_step()
        self.bracket = Bracket()

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        self.bracket.record(float(x[0]), float(x_tilde[0]))
        proposal = self.inner.update(x, x_tilde)
        p = float(proposal[0])
        guarded = self.bracket.guard(p)
        return proposal if guarded == p else np.array([guarded])


#: Updates without halving the smallest residual after which the quasi-Newton model is abandoned
#: for this step (it belongs to another contact regime) in favour of :class:`_NewtonSearch`.
STALL_UPDATES = 4
#: Sufficient decrease of the residual norm a Newton step of length lambda must give (Armijo).
ARMIJO = 1e-4
#: Relative size of the finite-difference perturbations of the Jacobian.
FD_STEP = 1e-7


class _NewtonSearch:
    """Newton's method on G(x) = F(x) - x with a finite-difference Jacobian and Armijo
    backtracking on |G|, driven one evaluation at a time (each call gets F of the point the
    previous call returned).  Robust where the quasi-Newton model fails: the Jacobian is that
    of the current contact regime, and the line search keeps every accepted point better than
    the last.  Unilateral components (``lower``) stay >= 0."""

    def __init__(self, x: np.ndarray, x_tilde: np.ndarray, lower: np.ndarray) -> None:
        self.lower = lower
        self._base(x, x_tilde)

    def _base(self, x: np.ndarray, x_tilde: np.ndarray) -> None:
        self.x, self.r = x.copy(), x_tilde - x
        self.norm = float(np.linalg.norm(self.r))
        scale = max(float(np.abs(x).max()), float(np.abs(x_tilde).max()), 1e-300)
        self.h = FD_STEP * scale
        self.columns: list[np.ndarray] = []  # d r / d x_j, one per evaluation
        self.step: np.ndarray | None = None
        self.lam = 1.0

    def _probe(self, j: int) -> np.ndarray:
        e = self.x.copy()
        e[j] += self.h  # forward difference: also from P = 0 into contact
        return e

    def first(self) -> np.ndarray:
        return self._probe(0)

    def _clip(self, p: np.ndarray) -> np.ndarray:
        return np.where(self.lower, np.maximum(p, 0.0), p)

    def next(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        r = x_tilde - x
        if self.step is None:  # a Jacobian column
            self.columns.append((r - self.r) / self.h)
            if len(self.columns) < self.x.size:
                return self._probe(len(self.columns))
            J = np.column_stack(self.columns)
            try:
                self.step = -np.linalg.solve(J, self.r)
            except np.linalg.LinAlgError:
                self.step = np.linalg.lstsq(J, -self.r, rcond=None)[0]
            return self._clip(self.x + self.step)
        norm = float(np.linalg.norm(r))
        if not np.all(np.isfinite(r)) or norm > (1.0 - ARMIJO * self.lam) * self.norm:
            if self.lam > 1e-6:
                self.lam *= 0.5
                return self._clip(self.x + self.lam * self.step)
        self._base(x, x_tilde)  # accepted (or the search is exhausted): a new base point
        return self._probe(0)


class Safeguarded(InterfaceUpdate):
    """Safeguard for the vector loop x = F(x) of several contacts (x: one contact force per
    wheel), the n-dimensional counterpart of :class:`Bracketed`.

    The wheels interact through the rail and the vehicle, so there is no bracket of the
    vector; what breaks a quasi-Newton iteration here is a change of contact regime: a wheel
    whose image is exactly 0 (it left the rail for that guess; its contact saturates at
    P = 0) gives secant information of another, flat, map.  So:

    * the wrapped update (IQN-ILS, with the cross-coupling) proposes the next guess; its secant
      information is dropped whenever the regime (the set of wheels whose images are 0)
      changes, so it learns only from evaluations of one regime;
    * every wheel that has been seen off the rail this step (its image 0, never negative:
      a unilateral contact) keeps a scalar :class:`Bracket` of its own force, recorded at every
      evaluation as if the other wheels stood still, and the proposal for it is guarded by that
      bracket exactly as one wheel's is: inside the bracket and shrinking, or the bracket's
      safe point (the image bound, Illinois regula falsi, bisection).  The wheels couple through
      the rail by a fraction of the self compliance (alpha(0; v, 2.5 m) ~ 0.3 alpha(0)), so the
      other wheels' changes move a bracket far less than it shrinks; a bracket made empty by them
      stops guarding;
    * unilateral wheels are never given negative guesses;
    * when the residual has not halved for :data:`STALL_UPDATES` updates, the last resort is
      Newton's method with a finite-difference Jacobian and a line search
      (:class:`_NewtonSearch`) from the best point.
    """

    def __init__(self, inner: InterfaceUpdate) -> None:
        self.inner = inner
        self.begin_step()

    def begin_step(self) -> None:
        self.inner.begin_step()
        self._best: tuple[float, np.ndarray, np.ndarray] | None = None  # (merit, x, x_tilde)
        self._since_best = 0
        self._zero_seen: np.ndarray | None = None
        self._negative_seen: np.ndarray | None = None
        self._regime: np.ndarray | None = None  # the wheels off the rail at the last evaluation
        self._brackets: list[Bracket] = []
        self._newton: _NewtonSearch | None = None

    def _track(self, x: np.ndarray, x_tilde: np.ndarray) -> None:
        merit = float(np.max(np.abs(x_tilde - x)))
        if self._best is None or merit < self._best[0]:
            halved = self._best is None or merit < 0.5 * self._best[0]
            self._best = (merit, x.copy(), x_tilde.copy())
            self._since_best = 0 if halved else self._since_best + 1
        else:
            self._since_best += 1

    def _fresh_model(self) -> None:
        self.inner.forget()

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        if not self._brackets:
            self._brackets = [Bracket() for _ in range(x.size)]
        for bracket, xv, xt in zip(self._brackets, x.tolist(), x_tilde.tolist()):
            bracket.record(xv, xt)
        zero, negative = x_tilde == 0.0, x_tilde < 0.0
        self._zero_seen = zero if self._zero_seen is None else self._zero_seen | zero
        self._negative_seen = negative if self._negative_seen is None else self._negative_seen | negative
        unilateral = self._zero_seen & ~self._negative_seen
        if self._newton is not None:
            self._newton.lower = unilateral
            return self._newton.next(x, x_tilde)
        off = zero & unilateral
        if self._regime is not None and not np.array_equal(off, self._regime):
            self._fresh_model()  # the secants so far belong to another regime
        self._regime = off
        self._track(x, x_tilde)
        if self._since_best >= STALL_UPDATES:
            _, xb, xtb = self._best
            self._newton = _NewtonSearch(xb, xtb, unilateral)
            return self._newton.first()
        proposal = self.inner.update(x, x_tilde)
        if not math.isfinite(float(proposal.sum())):  # a NaN or inf anywhere reaches the sum
            self._fresh_model()
            proposal = x_tilde.copy()
        if unilateral.any():
            proposal = proposal.copy()
            for i in np.flatnonzero(unilateral):
                proposal[i] = max(self._brackets[i].guard(float(proposal[i])), 0.0)
        return proposal

"""Interface updates of the scalar loop x = F(x), one per case, for B cases at once.

Each class is its single-case counterpart in :mod:`wheelrail.cosim.coupling.updates`
(:class:`~wheelrail.cosim.coupling.updates.IQNILS` with one interface value, Aitken,
constant relaxation, the plain fixed point and the :class:`~wheelrail.cosim.coupling.safeguards.Bracket`
safeguard) with its state held as arrays over the case axis.  ``idx`` selects the cases a
call is about (an index array, or ``slice(None)`` for all).  The updates call the formula
functions of :mod:`wheelrail.cosim.coupling.updates` with arrays over the cases where the
single case has floats, so each case follows exactly the iterates it would follow alone.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from ..coupling.updates import FILTER_EPS, aitken_factor, relaxation, secant_column, secant_proposal, unit


class BatchUpdate:
    """One update rule for B cases; ``begin_step(idx)`` starts a step for those cases."""

    def __init__(self, B: int, xp: Any = np) -> None:
        self.B, self.xp = B, xp

    def begin_step(self, idx: Any) -> None:
        """Cases ``idx`` start a new coupling step."""

    def update(self, idx: Any, x: Any, x_tilde: Any) -> Any:
        raise NotImplementedError


class BatchFixedPoint(BatchUpdate):
    """x <- F(x)."""

    def update(self, idx: Any, x: Any, x_tilde: Any) -> Any:
        return x_tilde.copy()


class BatchRelaxation(BatchUpdate):
    """x <- x + omega (F(x) - x), omega (B,) per case."""

    def __init__(self, B: int, omega: Any, xp: Any = np) -> None:
        super().__init__(B, xp)
        self.omega = xp.asarray(omega, dtype=float)

    def update(self, idx: Any, x: Any, x_tilde: Any) -> Any:
        return relaxation(x, x_tilde - x, self.omega[idx])


class BatchAitken(BatchUpdate):
    """Aitken's dynamic relaxation; each case keeps its factor from step to step."""

    def __init__(self, B: int, omega0: Any, omega_max: float = 1.0, xp: Any = np) -> None:
        super().__init__(B, xp)
        self.omega0 = xp.asarray(omega0, dtype=float)
        self.omega_max = omega_max
        self.omega = self.omega0.copy()
        self.r_prev = xp.zeros(B)
        self.has_prev = xp.zeros(B, dtype=bool)

    def begin_step(self, idx: Any) -> None:
        self.has_prev[idx] = False

    def update(self, idx: Any, x: Any, x_tilde: Any) -> Any:
        xp = self.xp
        r = x_tilde - x
        r_prev, omega = self.r_prev[idx], self.omega[idx]
        dr = r - r_prev
        denom = dr * dr
        new = aitken_factor(xp, omega, r_prev * dr, denom, self.omega0[idx], self.omega_max)
        omega = xp.where(self.has_prev[idx] & (denom > 0.0), new, omega)
        self.omega[idx], self.r_prev[idx], self.has_prev[idx] = omega, r, True
        return relaxation(x, r, omega)


class BatchIQNILS(BatchUpdate):
    """IQN-ILS with one interface value per case.  Its QR filter keeps only the newest
    secant column (v, w), from this step or, with ``reuse`` > 0, the last step that made
    one, so each case holds that column alone."""

    def __init__(self, B: int, omega0: Any, reuse: Any, xp: Any = np) -> None:
        super().__init__(B, xp)
        self.omega0 = xp.asarray(omega0, dtype=float)
        self.no_reuse = xp.asarray(np.asarray(reuse) == 0)
        self.r_last, self.xt_last = xp.zeros(B), xp.zeros(B)
        self.has_last = xp.zeros(B, dtype=bool)
        self.v, self.w, self.v_norm = xp.zeros(B), xp.zeros(B), xp.zeros(B)
        self.has_col = xp.zeros(B, dtype=bool)

    def begin_step(self, idx: Any) -> None:
        self.has_last[idx] = False
        self.has_col[idx] &= ~self.no_reuse[idx]

    def update(self, idx: Any, x: Any, x_tilde: Any) -> Any:
        xp, where = self.xp, self.xp.where
        r = x_tilde - x
        (dv,), (dw,), dv_norm, kept = secant_column([r], [self.r_last[idx]], [x_tilde], [self.xt_last[idx]], xp.sqrt)
        add = self.has_last[idx] & kept
        v, w = where(add, dv, self.v[idx]), where(add, dw, self.w[idx])
        v_norm = where(add, dv_norm, self.v_norm[idx])
        has = self.has_col[idx] | add
        self.v[idx], self.w[idx], self.v_norm[idx], self.has_col[idx] = v, w, v_norm, has
        self.r_last[idx], self.xt_last[idx], self.has_last[idx] = r, x_tilde, True
        (proposal,) = secant_proposal([x_tilde], [-r], [([v], [w], v_norm, unit([v], v_norm))], FILTER_EPS, xp.sqrt)
        return where(has, proposal, relaxation(x, r, self.omega0[idx]))


class BatchBracket:
    """:class:`~wheelrail.cosim.coupling.safeguards.Bracket` for B cases: the bracket of each
    case's root (F non-increasing), reset every step, and its Illinois safe point."""

    def __init__(self, B: int, xp: Any = np) -> None:
        self.xp = xp
        self.lo, self.hi = xp.full(B, -np.inf), xp.full(B, np.inf)
        self.bx, self.br, self.ax, self.ar = (xp.zeros(B) for _ in range(4))  # below / above: [x, r]
        self.has_b, self.has_a = xp.zeros(B, dtype=bool), xp.zeros(B, dtype=bool)
        self.replaced = xp.zeros(B, dtype=np.int8)
        self.img_lo, self.img_hi = xp.zeros(B, dtype=bool), xp.zeros(B, dtype=bool)
        self.widths = xp.zeros(B, dtype=np.int64)  # how many widths were recorded
        self.w1, self.w2 = xp.zeros(B), xp.zeros(B)  # the last and the one before

    def reset(self, idx: Any) -> None:
        self.lo[idx], self.hi[idx] = -np.inf, np.inf
        self.has_b[idx] = self.has_a[idx] = False
        self.replaced[idx], self.widths[idx] = 0, 0
        self.img_lo[idx] = self.img_hi[idx] = False

    def record(self, idx: Any, xv: Any, xt: Any) -> None:
        xp, where = self.xp, self.xp.where
        r = xt - xv
        pos, neg = r > 0, r < 0
        lo, hi, rep = self.lo[idx], self.hi[idx], self.replaced[idx]
        bx, br, ax, ar = self.bx[idx], self.br[idx], self.ax[idx], self.ar[idx]
        has_b, has_a = self.has_b[idx], self.has_a[idx]
        c_lo = (pos & (xv >= lo)) | (neg & (xt > lo))
        c_hi = (pos & (xt < hi)) | (neg & (xv <= hi))
        self.img_lo[idx] = where(c_lo, neg, self.img_lo[idx])
        self.img_hi[idx] = where(c_hi, pos, self.img_hi[idx])
        self.lo[idx] = where(c_lo, where(pos, xv, xt), lo)
        self.hi[idx] = where(c_hi, where(pos, xt, xv), hi)
        new_b = pos & (~has_b | (xv >= bx))
        new_a = neg & (~has_a | (xv <= ax))
        ar = where(new_b & (rep == 1) & has_a, ar * 0.5, ar)  # the same end twice: Illinois
        br = where(new_a & (rep == -1) & has_b, br * 0.5, br)
        self.bx[idx], self.br[idx] = where(new_b, xv, bx), where(new_b, r, br)
        self.ax[idx], self.ar[idx] = where(new_a, xv, ax), where(new_a, r, ar)
        self.has_b[idx], self.has_a[idx] = has_b | new_b, has_a | new_a
        self.replaced[idx] = where(new_b, xp.int8(1), where(new_a, xp.int8(-1), rep))

    def safe_point(self, idx: Any) -> Any:
        xp, where = self.xp, self.xp.where
        lo, hi = self.lo[idx], self.hi[idx]
        bx, br, ax, ar = self.bx[idx], self.br[idx], self.ax[idx], self.ar[idx]
        rf = bx - br * (ax - bx) / (ar - br)  # regula falsi between the two ends
        use_rf = self.has_b[idx] & self.has_a[idx] & (br != ar) & (lo < rf) & (rf < hi)
        out = where(use_rf, rf, 0.5 * (lo + hi))
        out = where(self.img_hi[idx] & xp.isfinite(hi), hi, out)
        return where(self.img_lo[idx] & xp.isfinite(lo), lo, out)

    def guard(self, idx: Any, p: Any) -> Any:
        """``p`` where it lies inside the bracket and the bracket keeps shrinking (at least
        halving over two updates), else the safe point; ``p`` where there is no bracket."""
        where = self.xp.where
        lo, hi = self.lo[idx], self.hi[idx]
        has = lo < hi
        width = hi - lo
        count = self.widths[idx] + has
        stalled = has & (count >= 3) & (width > 0.5 * self.w2[idx])
        w1 = self.w1[idx]
        self.w2[idx] = where(has, w1, self.w2[idx])
        self.w1[idx] = where(has, width, w1)
        self.widths[idx] = count
        bad = has & (stalled | ~((lo < p) & (p < hi)))
        if not bool(bad.any()):
            return p
        return where(bad, self.safe_point(idx), p)


class BatchBracketed(BatchUpdate):
    """The wrapped update's proposal, guarded per case by :class:`BatchBracket` where that
    case's configuration asks for the bracket (``use`` (B,) bool)."""

    def __init__(self, inner: BatchUpdate, use: Any) -> None:
        super().__init__(inner.B, inner.xp)
        self.inner = inner
        self.use = inner.xp.asarray(use, dtype=bool)
        self.bracket = BatchBracket(inner.B, inner.xp)

    def begin_step(self, idx: Any) -> None:
        self.inner.begin_step(idx)
        self.bracket.reset(idx)

    def update(self, idx: Any, x: Any, x_tilde: Any) -> Any:
        self.bracket.record(idx, x, x_tilde)
        proposal = self.inner.update(idx, x, x_tilde)
        return self.xp.where(self.use[idx], self.bracket.guard(idx, proposal), proposal)

"""Safeguards of the interface update where a contact can leave the rail (Eq. 16's
unilateral Hertz law): :class:`Bracket` and :class:`Bracketed` for one contact force,
:class:`Safeguarded` for the vector of several contacts.

They wrap an :class:`~wheelrail.cosim.coupling.updates.InterfaceUpdate` (its proposal is
kept when it is safe) and share its ``update(x, x_tilde)`` protocol.
"""
from __future__ import annotations

import bisect
import math

import numpy as np

from .updates import InterfaceUpdate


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
        rejected = not np.all(np.isfinite(r)) or norm > (1.0 - ARMIJO * self.lam) * self.norm
        if rejected and self.lam > 1e-6:  # Armijo backtracking
            self.lam *= 0.5
            return self._clip(self.x + self.lam * self.step)
        self._base(x, x_tilde)  # accepted (or the search is exhausted): a new base point
        return self._probe(0)


class _WheelModel:
    """One wheel's response P = phi(u) [N] to its rail displacement [m] (non-increasing: more
    rail deflection, less compression), known by this step's samples.  Interpolated linearly
    in q = P^(2/3), which is linear in u for a Hertz wheel (P = C_H xi^1.5, xi = d - u - s P,
    up to the small s P), so the model is nearly exact where a regula falsi in P would stall
    on the convex law; flat at 0 beyond a sample with P = 0; extrapolated with the steepest
    secant of q seen (or the one carried from an earlier step)."""

    def __init__(self, slope: float) -> None:
        self.u: list[float] = []
        self.q: list[float] = []
        self.default = slope  # dq/du < 0 while this step has no secant (carried across steps)
        self.seen: float | None = None
        self._last_off = False  # the last sample off the rail (for the Illinois halving)

    @property
    def slope(self) -> float:
        return self.default if self.seen is None else self.seen

    def add(self, u: float, P: float) -> None:
        off = P <= 0.0
        if off and self._last_off and self.q:  # off twice in a row: Illinois, halve the retained
            inside = [k for k, (uk, qk) in enumerate(zip(self.u, self.q)) if qk > 0 and uk < u]  # end
            if inside:
                k = max(inside, key=self.u.__getitem__)
                self.q[k] *= 0.5
        self._last_off = off
        self.u.append(u)
        self.q.append(max(P, 0.0) ** (2.0 / 3.0))
        order = sorted(range(len(self.u)), key=self.u.__getitem__)
        self.u, self.q = [self.u[k] for k in order], [self.q[k] for k in order]
        for k in range(len(self.u) - 1):
            du = self.u[k + 1] - self.u[k]
            if du > 0 and self.q[k + 1] > 0 and self.q[k + 1] < self.q[k]:
                secant = (self.q[k + 1] - self.q[k]) / du
                self.seen = secant if self.seen is None else min(self.seen, secant)

    def __call__(self, u: float) -> float:
        us, qs = self.u, self.q
        if u <= us[0]:
            q = qs[0] + self.slope * (u - us[0])
        elif u >= us[-1]:
            q = 0.0 if qs[-1] <= 0.0 else qs[-1] + self.slope * (u - us[-1])
        else:
            k = bisect.bisect_right(us, u) - 1
            w = (u - us[k]) / (us[k + 1] - us[k])
            q = qs[k] + w * (qs[k + 1] - qs[k])
        return max(q, 0.0) ** 1.5


class _StructuredSearch:
    """The last resort for several unilateral contacts, in place of :class:`_NewtonSearch`
    when the track's response is known: the track is affine in the forces within a step
    (u = A P + c, both track models), and each wheel's response to its rail displacement is
    monotone and one-dimensional (the vehicle couples the wheels only through its step
    compliance, ~1e-10 of the wheels' own).  Each evaluation adds a sample of every wheel's
    response (:class:`_WheelModel`); the next guess is the root of the model system
    P = phi(A P + c), found without evaluations by nonlinear Gauss-Seidel over the wheels with
    an exact scalar solve each.  The wheels' models sharpen where the root is, like a scalar
    regula falsi per wheel, with the coupling through the rail exact."""

    def __init__(self, A: np.ndarray, slopes: list[float]) -> None:
        self.A = A
        self.models = [_WheelModel(s) for s in slopes]

    def next(self, x: np.ndarray, u: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        for model, ui, Pi in zip(self.models, u.tolist(), x_tilde.tolist()):
            model.add(ui, Pi)
        A = self.A
        c = u - A @ x
        P = x_tilde.astype(float).copy()  # start from the images
        n = P.size
        for _ in range(200):
            change = 0.0
            for i in range(n):
                rest = float(A[i] @ P - A[i, i] * P[i] + c[i])
                new = self._scalar_root(self.models[i], float(A[i, i]), rest, P[i])
                change = max(change, abs(new - P[i]))
                P[i] = new
            if change <= 1e-13 * max(1.0, float(np.abs(P).max())):
                break
        for i, model in enumerate(self.models):  # seen only off the rail: where it lands is
            if max(model.q) <= 0.0:  # unknown, so its image, 0, as one wheel's bracket does
                P[i] = 0.0
        return P

    @staticmethod
    def _scalar_root(model: _WheelModel, a: float, rest: float, start: float) -> float:
        """p >= 0 with p = phi(a p + rest): g(p) = p - phi(a p + rest) increases in p (a > 0)."""
        from scipy.optimize import brentq  # deferred: only this fallback needs it

        def g(p: float) -> float:
            return p - model(a * p + rest)

        if g(0.0) >= 0.0:
            return 0.0
        hi = max(start, 1.0)
        while g(hi) < 0.0:
            hi *= 2.0
        return float(brentq(g, 0.0, hi, xtol=1e-12, rtol=4 * np.finfo(float).eps, maxiter=200))


class _TrackModel:
    """The track's response to the forces as seen by the master, u = A P + c: A from pairs of
    evaluations within a step (c cancels), kept across steps (the same step size, the same A).

    :meth:`observe` only records the differences (every evaluation calls it); :attr:`A` is
    fitted when asked for (only once a wheel is off the rail), from the last 4 n differences,
    and the last fit of full rank is kept."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.dX: list[np.ndarray] = []
        self.dU: list[np.ndarray] = []
        self._A: np.ndarray | None = None
        self._fresh = False  # differences recorded since the last fit
        self._last: tuple[np.ndarray, np.ndarray, list[float]] | None = None  # x, u, x as floats

    def begin_step(self) -> None:
        self._last = None

    def observe(self, x: np.ndarray, u: np.ndarray) -> None:
        xl = x.tolist()
        last = self._last
        if last is not None:  # plain floats for the test: the same comparison, exactly
            if max(abs(a - b) for a, b in zip(xl, last[2])) > 1e-9 * max(1.0, max(map(abs, xl))):
                self.dX.append(x - last[0])
                self.dU.append(u - last[1])
                del self.dX[:-4 * self.n], self.dU[:-4 * self.n]
                self._fresh = True
        self._last = (x.copy(), u.copy(), xl)

    @property
    def A(self) -> np.ndarray | None:
        if self._fresh and len(self.dX) >= self.n:
            self._fresh = False
            X = np.array(self.dX)
            if np.linalg.matrix_rank(X, tol=1e-8 * np.abs(X).max()) == self.n:
                self._A = np.linalg.lstsq(X, np.array(self.dU), rcond=None)[0].T
        return self._A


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
    * as soon as a wheel is off the rail and the track's response is known (the scheme reports
      the rail displacements of every evaluation, :meth:`observe`; the track is affine in the
      forces within a step, u = A P + c, and A is learnt from pairs of evaluations), the
      iteration switches to :class:`_StructuredSearch`: a model of each wheel's monotone
      response to its rail displacement, sharpened by every evaluation, coupled through the
      exact A; what a scalar bracket does for one wheel, with the cross-coupling right;
    * when the residual has not halved for :data:`STALL_UPDATES` updates (twice that in the
      structured search), the last resort is Newton's method with a finite-difference Jacobian
      and a line search (:class:`_NewtonSearch`) from the best point.

    Measured (tests/test_vector_safeguard.py, wheels at the edge of contact, predictor 10 % of
    the static load off): mean 9 iterations for 2-4 wheels against 13 for one wheel's bracket.
    """

    def __init__(self, inner: InterfaceUpdate) -> None:
        self.inner = inner
        self._track_model: _TrackModel | None = None  # the track's u = A P + c, learnt (observe)
        self._slopes: list[float] | None = None  # each wheel's steepest dP/du seen [N/m]
        self.begin_step()

    def observe(self, x: np.ndarray, u: np.ndarray) -> None:
        """The rail displacements u [m] the track gave for the forces x [N] (Gauss-Seidel: the
        scheme calls this before the vehicle's evaluation, :meth:`update` after it)."""
        if self._track_model is None:
            self._track_model = _TrackModel(x.size)
        self._track_model.observe(x, u)
        self._u = u.copy()

    def begin_step(self) -> None:
        self.inner.begin_step()
        if self._track_model is not None:
            self._track_model.begin_step()
        if getattr(self, "_structured", None) is not None:
            self._slopes = [m.slope for m in self._structured.models]
        self._structured: _StructuredSearch | None = None
        self._u: np.ndarray | None = None
        self._samples: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (x, u, x_tilde) this step
        self._best: tuple[float, np.ndarray, np.ndarray] | None = None  # (merit, x, x_tilde)
        self._since_best = 0
        self._zero_seen: np.ndarray | None = None
        self._negative_seen: np.ndarray | None = None
        self._regime: np.ndarray | None = None  # the wheels off the rail at the last evaluation
        self._brackets: list[Bracket] = []  # made when first needed (_made_brackets) from ...
        self._records: list[tuple[list[float], list[float]]] = []  # ... the (x, x_tilde) recorded so far
        self._newton: _NewtonSearch | None = None

    def _track(self, x: np.ndarray, x_tilde: np.ndarray, merit: float | None = None) -> None:
        if merit is None:
            merit = float(np.max(np.abs(x_tilde - x)))
        if self._best is None or merit < self._best[0]:
            halved = self._best is None or merit < 0.5 * self._best[0]
            self._best = (merit, x.copy(), x_tilde.copy())
            self._since_best = 0 if halved else self._since_best + 1
        else:
            self._since_best += 1

    def _in_contact(self, x: np.ndarray, x_tilde: np.ndarray, xl: list[float], xtl: list[float]) -> np.ndarray:
        """The rest of :meth:`update` while every wheel has kept contact this step (no image 0
        or negative so far): no wheel is unilateral yet and the regime is 'all on the rail', so
        it is the wrapped update's proposal, tracked for stalls; plain floats, the same result."""
        n = len(xl)
        if self._zero_seen is None:
            self._zero_seen, self._negative_seen = np.zeros(n, bool), np.zeros(n, bool)
        if self._regime is not None and self._regime.any():
            self._fresh_model()  # the secants so far belong to another regime
        self._regime = self._zero_seen  # all False: no wheel off the rail
        self._track(x, x_tilde, max(abs(a - b) for a, b in zip(xtl, xl)))  # max |x_tilde - x| in floats
        return self._propose(x, x_tilde, None)

    def _propose(self, x: np.ndarray, x_tilde: np.ndarray, unilateral: np.ndarray | None) -> np.ndarray:
        """After the regime bookkeeping: Newton's method once the residual stalls, else the
        wrapped update's proposal (x_tilde if it is not finite), each ``unilateral`` wheel's
        guarded by its bracket (None: no wheel is)."""
        if self._since_best >= STALL_UPDATES:
            _, xb, xtb = self._best
            lower = np.zeros(x.size, bool) if unilateral is None else unilateral
            self._newton = _NewtonSearch(xb, xtb, lower)
            return self._newton.first()
        proposal = self.inner.update(x, x_tilde)
        if not math.isfinite(float(proposal.sum())):  # a NaN or inf anywhere reaches the sum
            self._fresh_model()
            proposal = x_tilde.copy()
        if unilateral is not None and unilateral.any():
            proposal = proposal.copy()
            brackets = self._made_brackets()
            for i in np.flatnonzero(unilateral):
                proposal[i] = max(brackets[i].guard(float(proposal[i])), 0.0)
        return proposal

    def _made_brackets(self) -> list[Bracket]:
        """Each wheel's :class:`Bracket` of this step, made on first use from every (x,
        x_tilde) recorded so far, in order: the same brackets as if recorded as they came."""
        if not self._brackets:
            self._brackets = [Bracket() for _ in range(len(self._records[0][0]))]
            for xl, xtl in self._records:
                for bracket, xv, xt in zip(self._brackets, xl, xtl):
                    bracket.record(xv, xt)
            self._records = []
        return self._brackets

    def _fresh_model(self) -> None:
        self.inner.forget()

    def _start_structured(self) -> _StructuredSearch | None:
        A = None if self._track_model is None else self._track_model.A
        if A is None or not self._samples or not np.all(np.diag(A) > 0):
            return None
        # dq/du of a Hertz wheel: C_H^(2/3) = 2.1e7 N^(2/3)/m for Table 1's; steeper is the safe side
        slopes = self._slopes or [-1e8] * A.shape[0]
        search = _StructuredSearch(A, slopes)
        for xs, us, xts in self._samples[:-1]:
            for model, ui, Pi in zip(search.models, us.tolist(), xts.tolist()):
                model.add(ui, Pi)
        return search

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        if self._u is not None:
            self._samples.append((x.copy(), self._u, x_tilde.copy()))
        if self._structured is not None:
            self._track(x, x_tilde)
            if self._since_best < 2 * STALL_UPDATES:
                return self._structured.next(x, self._u, x_tilde)
            self._structured = None  # no progress: Newton's method from the best point
            _, xb, xtb = self._best
            self._newton = _NewtonSearch(xb, xtb, (self._zero_seen & ~self._negative_seen))
            return self._newton.first()
        xl, xtl = x.tolist(), x_tilde.tolist()
        if self._brackets:
            for bracket, xv, xt in zip(self._brackets, xl, xtl):
                bracket.record(xv, xt)
        else:  # most steps never need them: keep what they would have recorded
            self._records.append((xl, xtl))
        if self._newton is None and min(xtl) > 0.0 and (self._zero_seen is None or not self._zero_seen.any()):
            return self._in_contact(x, x_tilde, xl, xtl)
        zero, negative = x_tilde == 0.0, x_tilde < 0.0
        self._zero_seen = zero if self._zero_seen is None else self._zero_seen | zero
        self._negative_seen = negative if self._negative_seen is None else self._negative_seen | negative
        unilateral = self._zero_seen & ~self._negative_seen
        if self._newton is not None:
            self._newton.lower = unilateral
            return self._newton.next(x, x_tilde)
        off = zero & unilateral
        if off.any() and self._u is not None:  # a wheel off the rail: the structured search, if it can
            self._structured = self._start_structured()
            if self._structured is not None:
                return self._structured.next(x, self._u, x_tilde)
        if self._regime is not None and not np.array_equal(off, self._regime):
            self._fresh_model()  # the secants so far belong to another regime
        self._regime = off
        self._track(x, x_tilde)
        return self._propose(x, x_tilde, unilateral)

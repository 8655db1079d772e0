"""Safeguards of the interface update where a contact can leave the rail (Eq. 16's
unilateral Hertz law): :class:`Bracket` and :class:`Bracketed` for one contact force,
:class:`Safeguarded` for the vector of several contacts.

They wrap an :class:`~wheelrail.cosim.coupling.updates.InterfaceUpdate` (its proposal is
kept when it is safe) and share its ``update(x, x_tilde)`` protocol.
"""
from __future__ import annotations

import math

import numpy as np

from .updates import InterfaceUpdate
from .vector_searches import (
    _HERTZ,
    STALL_UPDATES,
    STRUCTURED_STALL_UPDATES,
    _NewtonSearch,
    _StructuredSearch,
    _TrackModel,
)

#: A bracket that has not shrunk to this fraction of its width two updates ago has stalled (the
#: proposals land on one side): its safe point replaces the proposal.  Halving is what bisection
#: guarantees, so a working secant beats it.
BRACKET_SHRINK = 0.5
#: An update counts as progress for the stall counts (:data:`STALL_UPDATES`) when it brings the
#: best max |x_tilde - x| of the step below this fraction of the previous best: halving.
PROGRESS = 0.5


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
        stalled = len(widths) >= 3 and widths[-1] > BRACKET_SHRINK * widths[-3]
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
    * when the residual has not halved for :data:`STALL_UPDATES` updates
      (:data:`STRUCTURED_STALL_UPDATES` in the structured search), the last resort is Newton's
      method with a finite-difference Jacobian and a line search (:class:`_NewtonSearch`) from
      the best point.

    Each of these is a mode, a small strategy object behind :class:`_Mode` (:class:`_Proposals`,
    :class:`_Structured`, :class:`_Newton`), over what the step has seen (:class:`_StepLog`).

    Measured (tests/test_vector_safeguard.py, wheels at the edge of contact, predictor 10 % of
    the static load off): mean 9 iterations for 2-4 wheels against 13 for one wheel's bracket.
    """

    def __init__(self, inner: InterfaceUpdate) -> None:
        self.inner = inner
        self._track_model: _TrackModel | None = None  # the track's u = A P + c, learnt (observe)
        self._slopes: list[float] | None = None  # each wheel's steepest dq/du seen, carried across steps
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
        mode = getattr(self, "mode", None)
        if isinstance(mode, _Structured):  # the wheels' slopes are a good start for the next step
            self._slopes = [m.slope for m in mode.search.models]
        self._u: np.ndarray | None = None
        self.log = _StepLog()
        self.mode: _Mode = _Proposals(self)

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        if self._u is not None:
            self.log.samples.append((x.copy(), self._u, x_tilde.copy()))
        return self.mode.update(x, x_tilde)

    def start_newton(self, lower: np.ndarray) -> np.ndarray:
        """Switch to :class:`_Newton` from the best point of the step: its first guess."""
        _, xb, xtb = self.log.best
        mode = _Newton(self, _NewtonSearch(xb, xtb, lower))
        self.mode = mode
        return mode.search.first()

    def start_structured(self) -> _StructuredSearch | None:
        """The structured search of this step's samples, if the track's A is known (else None)."""
        A = None if self._track_model is None else self._track_model.A
        if A is None or not self.log.samples or not np.all(np.diag(A) > 0):
            return None
        search = _StructuredSearch(A, self._slopes or [_HERTZ.Q_SLOPE_BOUND] * A.shape[0])
        for xs, us, xts in self.log.samples[:-1]:
            for model, ui, Pi in zip(search.models, us.tolist(), xts.tolist()):
                model.add(ui, Pi)
        return search


class _StepLog:
    """What :class:`Safeguarded` has seen in one step: the samples, the best point, the wheels
    seen off the rail (images 0) or in tension (negative images), the regime of the last
    evaluation and each wheel's :class:`Bracket`."""

    def __init__(self) -> None:
        self.samples: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (x, u, x_tilde)
        self.best: tuple[float, np.ndarray, np.ndarray] | None = None  # (merit, x, x_tilde)
        self.since_best = 0  # updates since the merit last halved
        self.zero_seen: np.ndarray | None = None
        self.negative_seen: np.ndarray | None = None
        self.regime: np.ndarray | None = None  # the wheels off the rail at the last evaluation
        self._brackets: list[Bracket] = []  # made when first needed (brackets) from ...
        self._records: list[tuple[list[float], list[float]]] = []  # ... the (x, x_tilde) recorded so far

    def track(self, x: np.ndarray, x_tilde: np.ndarray, merit: float | None = None) -> None:
        """Keep the best point by max |x_tilde - x| and count the updates without halving it."""
        if merit is None:
            merit = float(np.max(np.abs(x_tilde - x)))
        if self.best is None or merit < self.best[0]:
            halved = self.best is None or merit < PROGRESS * self.best[0]
            self.best = (merit, x.copy(), x_tilde.copy())
            self.since_best = 0 if halved else self.since_best + 1
        else:
            self.since_best += 1

    def record(self, xl: list[float], xtl: list[float]) -> None:
        """Every wheel's bracket records the evaluation (most steps never need them: then only
        what they would have recorded is kept)."""
        if self._brackets:
            for bracket, xv, xt in zip(self._brackets, xl, xtl):
                bracket.record(xv, xt)
        else:
            self._records.append((xl, xtl))

    def brackets(self) -> list[Bracket]:
        """Each wheel's :class:`Bracket` of this step, made on first use from every (x,
        x_tilde) recorded so far, in order: the same brackets as if recorded as they came."""
        if not self._brackets:
            self._brackets = [Bracket() for _ in range(len(self._records[0][0]))]
            for xl, xtl in self._records:
                for bracket, xv, xt in zip(self._brackets, xl, xtl):
                    bracket.record(xv, xt)
            self._records = []
        return self._brackets

    def see(self, x_tilde: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Note the images 0 and < 0: (the unilateral wheels so far, the wheels at 0 now)."""
        zero, negative = x_tilde == 0.0, x_tilde < 0.0
        self.zero_seen = zero if self.zero_seen is None else self.zero_seen | zero
        self.negative_seen = negative if self.negative_seen is None else self.negative_seen | negative
        return self.zero_seen & ~self.negative_seen, zero

    @property
    def unilateral(self) -> np.ndarray:
        """The wheels seen at 0 and never below: unilateral contacts."""
        return self.zero_seen & ~self.negative_seen


class _Mode:
    """How :class:`Safeguarded` picks the next guess in the current state of the step."""

    def __init__(self, guard: Safeguarded) -> None:
        self.guard = guard

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class _Proposals(_Mode):
    """The wrapped update's proposals (the mode every step starts in): its secants dropped when
    the regime changes, each unilateral wheel's proposal guarded by its bracket; on to
    :class:`_Structured` once a wheel is off the rail and the track is known, or to
    :class:`_Newton` when the residual stalls."""

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        guard, log = self.guard, self.guard.log
        xl, xtl = x.tolist(), x_tilde.tolist()
        log.record(xl, xtl)
        if min(xtl) > 0.0 and (log.zero_seen is None or not log.zero_seen.any()):
            return self._in_contact(x, x_tilde, xl, xtl)
        unilateral, zero = log.see(x_tilde)
        off = zero & unilateral
        if off.any() and guard._u is not None:  # a wheel off the rail: the structured search, if it can
            search = guard.start_structured()
            if search is not None:
                guard.mode = _Structured(guard, search)
                return search.next(x, guard._u, x_tilde)
        if log.regime is not None and not np.array_equal(off, log.regime):
            guard.inner.forget()  # the secants so far belong to another regime
        log.regime = off
        log.track(x, x_tilde)
        return self._propose(x, x_tilde, unilateral)

    def _in_contact(self, x: np.ndarray, x_tilde: np.ndarray, xl: list[float], xtl: list[float]) -> np.ndarray:
        """The rest of :meth:`update` while every wheel has kept contact this step (no image 0
        or negative so far): no wheel is unilateral yet and the regime is 'all on the rail', so
        it is the wrapped update's proposal, tracked for stalls; plain floats, the same result."""
        log, n = self.guard.log, len(xl)
        if log.zero_seen is None:
            log.zero_seen, log.negative_seen = np.zeros(n, bool), np.zeros(n, bool)
        if log.regime is not None and log.regime.any():
            self.guard.inner.forget()  # the secants so far belong to another regime
        log.regime = log.zero_seen  # all False: no wheel off the rail
        log.track(x, x_tilde, max(abs(a - b) for a, b in zip(xtl, xl)))  # max |x_tilde - x| in floats
        return self._propose(x, x_tilde, None)

    def _propose(self, x: np.ndarray, x_tilde: np.ndarray, unilateral: np.ndarray | None) -> np.ndarray:
        """Newton's method once the residual stalls, else the wrapped update's proposal
        (x_tilde if it is not finite), each ``unilateral`` wheel's guarded by its bracket
        (None: no wheel is)."""
        guard = self.guard
        if guard.log.since_best >= STALL_UPDATES:
            return guard.start_newton(np.zeros(x.size, bool) if unilateral is None else unilateral)
        proposal = guard.inner.update(x, x_tilde)
        if not math.isfinite(float(proposal.sum())):  # a NaN or inf anywhere reaches the sum
            guard.inner.forget()
            proposal = x_tilde.copy()
        if unilateral is not None and unilateral.any():
            proposal = proposal.copy()
            brackets = guard.log.brackets()
            for i in np.flatnonzero(unilateral):
                proposal[i] = max(brackets[i].guard(float(proposal[i])), 0.0)
        return proposal


class _Structured(_Mode):
    """:class:`_StructuredSearch` until the residual stalls for :data:`STRUCTURED_STALL_UPDATES`
    updates, then :class:`_Newton` from the best point."""

    def __init__(self, guard: Safeguarded, search: _StructuredSearch) -> None:
        super().__init__(guard)
        self.search = search

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        guard = self.guard
        guard.log.track(x, x_tilde)
        if guard.log.since_best < STRUCTURED_STALL_UPDATES:
            return self.search.next(x, guard._u, x_tilde)
        return guard.start_newton(guard.log.unilateral)  # no progress: Newton's method from the best point


class _Newton(_Mode):
    """:class:`_NewtonSearch` for the rest of the step, its unilateral wheels kept up to date."""

    def __init__(self, guard: Safeguarded, search: _NewtonSearch) -> None:
        super().__init__(guard)
        self.search = search

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        log = self.guard.log
        log.record(x.tolist(), x_tilde.tolist())
        self.search.lower, _ = log.see(x_tilde)
        return self.search.next(x, x_tilde)

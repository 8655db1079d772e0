"""The searches of the vector safeguard (:class:`~wheelrail.cosim.coupling.safeguards.Safeguarded`)
for several unilateral contacts, and the models they learn within a step: Newton's method with a
finite-difference Jacobian (:class:`_NewtonSearch`), the structured search over each wheel's
response (:class:`_WheelModel`, :class:`_StructuredSearch`) and the track's affine response
(:class:`_TrackModel`).
"""
from __future__ import annotations

import bisect

import numpy as np

from vehicle_model.contact_laws import LAWS, ContactLaw

#: The law the safeguard models each wheel by: it does not know the vehicle's (a foreign vehicle
#: FMU's is unknown), and where a wheel leaves the rail the contact is unilateral, like Hertz's.
_HERTZ = LAWS[ContactLaw.HERTZ]

#: Updates without halving the smallest residual after which the quasi-Newton model is abandoned
#: for this step (it belongs to another contact regime) in favour of :class:`_NewtonSearch`.
STALL_UPDATES = 4
#: The same for the structured search: twice as long, since each of its guesses sharpens every
#: wheel's model of its response, so it keeps gaining where a quasi-Newton secant would not.
STRUCTURED_STALL_UPDATES = 2 * STALL_UPDATES
#: Sufficient decrease of the residual norm a Newton step of length lambda must give (Armijo).
ARMIJO = 1e-4
#: Relative size of the finite-difference perturbations of the Jacobian.
FD_STEP = 1e-7
#: Smallest fraction of the Newton step the Armijo backtracking tries before it gives up and
#: takes a new base point (twenty halvings: the step is then round-off of the base point).
MIN_STEP = 1e-6
#: Nonlinear Gauss-Seidel sweeps over the wheels of the structured search's model system, and the
#: largest change of a force [N] relative to max(1 N, |P|) that ends them: the model is exact
#: arithmetic, so it converges to round-off; the sweeps bound a pathological model.
SWEEPS = 200
SWEEP_RTOL = 1e-13
#: Two evaluations are distinct pairs for the track model when their forces differ by more than
#: this relative to max(1 N, |x|): closer pairs only give round-off as differences.
DISTINCT_RTOL = 1e-9
#: Differences kept per wheel for the fit of the track's A (a few more than the n unknowns per
#: row, so that the last fit of full rank is recent).
HISTORY = 4
#: Relative singular-value threshold of the difference matrix's rank: below it a direction of
#: the forces was not explored, and A is not fitted.
RANK_RTOL = 1e-8
#: The scalar root of one wheel in the model system: to 1e-12 N absolute (with 4 eps relative, far
#: below any force that matters), in at most this many Brent iterations.
ROOT_XTOL = 1e-12
ROOT_MAXITER = 200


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
        if rejected and self.lam > MIN_STEP:  # Armijo backtracking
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
    secant of q seen (or the one carried from an earlier step).  q(P) and its inverse are the
    Hertz law's (:meth:`~vehicle_model.contact_laws.Hertz.linearise`)."""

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
        self.q.append(_HERTZ.linearise(max(P, 0.0)))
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
        return _HERTZ.delinearise(max(q, 0.0))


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
        for _ in range(SWEEPS):
            change = 0.0
            for i in range(n):
                rest = float(A[i] @ P - A[i, i] * P[i] + c[i])
                new = self._scalar_root(self.models[i], float(A[i, i]), rest, P[i])
                change = max(change, abs(new - P[i]))
                P[i] = new
            if change <= SWEEP_RTOL * max(1.0, float(np.abs(P).max())):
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
        return float(brentq(g, 0.0, hi, xtol=ROOT_XTOL, rtol=4 * np.finfo(float).eps, maxiter=ROOT_MAXITER))


class _TrackModel:
    """The track's response to the forces as seen by the master, u = A P + c: A from pairs of
    evaluations within a step (c cancels), kept across steps (the same step size, the same A).

    :meth:`observe` only records the differences (every evaluation calls it); :attr:`A` is
    fitted when asked for (only once a wheel is off the rail), from the last :data:`HISTORY` n differences,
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
            if max(abs(a - b) for a, b in zip(xl, last[2])) > DISTINCT_RTOL * max(1.0, max(map(abs, xl))):
                self.dX.append(x - last[0])
                self.dU.append(u - last[1])
                del self.dX[:-HISTORY * self.n], self.dU[:-HISTORY * self.n]
                self._fresh = True
        self._last = (x.copy(), u.copy(), xl)

    @property
    def A(self) -> np.ndarray | None:
        if self._fresh and len(self.dX) >= self.n:
            self._fresh = False
            X = np.array(self.dX)
            if np.linalg.matrix_rank(X, tol=RANK_RTOL * np.abs(X).max()) == self.n:
                self._A = np.linalg.lstsq(X, np.array(self.dU), rcond=None)[0].T
        return self._A

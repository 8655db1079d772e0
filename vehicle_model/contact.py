"""Wheel–rail contact laws (paper Eqs. 7, 16–17) and their implicit solve inside a step.

xi = w_wheel - u_rail is the contact compression [m] (Eq. 17 with u_rail = w0 + z),
positive in compression; P [N] is positive in compression.
"""
from __future__ import annotations

import math

from .params import ContactLaw, ContactParams

#: Newton iterations on the Hertz cubic; monotone convergence needs far fewer.
_MAX_NEWTON = 60


def contact_force(contact: ContactParams, xi: float) -> float:
    """P(xi) [N]: Hertz (Eq. 16, zero in tension) or a bilateral linear spring k_c xi."""
    if contact.law is ContactLaw.HERTZ:
        return contact.C_H * xi * math.sqrt(xi) if xi > 0.0 else 0.0
    if contact.law is ContactLaw.LINEAR:
        return contact.k_c * xi
    raise ValueError("permanent contact has no force law: P is the constraint reaction")


def static_compression(contact: ContactParams, P: float) -> float:
    """Compression xi [m] carrying a static force P >= 0 [N]; 0 for permanent contact."""
    if contact.law is ContactLaw.HERTZ:
        return (P / contact.C_H) ** (2.0 / 3.0)
    if contact.law is ContactLaw.LINEAR:
        return P / contact.k_c
    return 0.0


def solve_implicit_contact(contact: ContactParams, d: float, s: float) -> float:
    """Contact force P at the end of an implicit step.

    The step gives the wheel displacement as w = w_pred - s*P (s > 0 the wheel's
    compliance of the step); with d = w_pred - u_rail the compression is xi = d - s*P.
    Solves P = law(d - s*P):
      permanent: xi = 0, P = d/s (tension allowed);
      linear:    P = k_c d/(1 + k_c s) (a bilateral spring: tension allowed);
      Hertz:     with y = sqrt(xi): a y^3 + y^2 - d = 0, a = s C_H, a unique root in
                 (0, sqrt(d)); Newton from an upper bound converges monotonically
                 because the cubic is increasing and convex for y > 0.
    """
    law = contact.law
    if law is ContactLaw.PERMANENT:
        return d / s
    if law is ContactLaw.LINEAR:
        return contact.k_c * d / (1.0 + contact.k_c * s)
    if d <= 0.0:
        return 0.0
    a = s * contact.C_H
    y = min(math.sqrt(d), (d / a) ** (1.0 / 3.0))
    for _ in range(_MAX_NEWTON):
        f = (a * y + 1.0) * y * y - d
        step = f / (y * (3.0 * a * y + 2.0))
        y_new = y - step
        if y_new >= y or step <= 1e-16 * y:
            break
        y = y_new
    return contact.C_H * y * y * y


#: Newton iterations on the n-wheel contact system; a handful suffice (the step's wheel
#: compliance matrix is nearly diagonal: the wheel masses dominate it).
_MAX_NEWTON_N = 50


def _solve_small(J: list[list[float]], R: list[float]) -> list[float]:
    """x with J x = R by Gaussian elimination with partial pivoting (n <= ~6, plain floats:
    faster than a LAPACK call at this size).  J is regular (see the caller)."""
    n = len(R)
    A = [row[:] + [R[i]] for i, row in enumerate(J)]
    for k in range(n):
        p = max(range(k, n), key=lambda i: abs(A[i][k]))
        A[k], A[p] = A[p], A[k]
        pivot = A[k][k]
        for i in range(k + 1, n):
            f = A[i][k] / pivot
            if f != 0.0:
                Ai, Ak = A[i], A[k]
                for j in range(k, n + 1):
                    Ai[j] -= f * Ak[j]
    x = [0.0] * n
    for k in range(n - 1, -1, -1):
        Ak = A[k]
        x[k] = (Ak[n] - sum(Ak[j] * x[j] for j in range(k + 1, n))) / Ak[k]
    return x


class ImplicitContacts:
    """The n-wheel implicit contact solve of one step size: P = solve(d) (see
    :func:`solve_implicit_contacts`), with the step's compliance S prepared once."""

    def __init__(self, contacts: tuple[ContactParams, ...], S: "np.ndarray") -> None:
        import numpy as np

        self.contacts, self.S = tuple(contacts), np.asarray(S, dtype=float)
        self.n = len(self.contacts)
        self.laws = [c.law for c in self.contacts]
        self._S = self.S.tolist()
        self._diag = [self._S[i][i] for i in range(self.n)]
        self._hertz = [law is ContactLaw.HERTZ for law in self.laws]
        self._kind = ("permanent" if all(law is ContactLaw.PERMANENT for law in self.laws) else
                      "linear" if all(law is ContactLaw.LINEAR for law in self.laws) else "mixed")
        if self._kind == "linear":
            k = np.array([c.k_c for c in self.contacts])
            self._lin = (np.eye(self.n) + k[:, None] * self.S, k)

    def _residual(self, dl: list[float], P: list[float], jacobian: bool = True
                  ) -> tuple[list[float], list[list[float]] | None]:
        """R [N] and (if ``jacobian``) dR/dP of every wheel's law: P - law(xi) (a Hertz wheel
        off the rail: P), the permanent constraint xi = 0 divided by the wheel's compliance
        s_ii so that every row compares alike."""
        n, Sl = self.n, self._S
        R = [0.0] * n
        J: list[list[float]] | None = [] if jacobian else None
        for i in range(n):
            row, c, law = Sl[i], self.contacts[i], self.laws[i]
            acc = 0  # sum(row[j] * P[j]) as a loop: the same additions, from 0
            for s, p in zip(row, P):
                acc += s * p
            xi = dl[i] - acc
            if law is ContactLaw.PERMANENT:
                R[i], d_p, d_xi = xi / row[i], 0.0, 1.0 / row[i]
            elif law is ContactLaw.LINEAR:
                R[i], d_p, d_xi = P[i] - c.k_c * xi, 1.0, -c.k_c
            elif xi > 0.0:
                root = math.sqrt(xi)
                R[i], d_p, d_xi = P[i] - c.C_H * xi * root, 1.0, -1.5 * c.C_H * root
            else:
                R[i], d_p, d_xi = P[i], 1.0, 0.0
            if J is not None:
                Ji = [-d_xi * s for s in row]
                Ji[i] += d_p
                J.append(Ji)
        return R, J

    def __call__(self, d: "np.ndarray") -> "np.ndarray":
        import numpy as np

        if self._kind == "permanent":
            return np.linalg.solve(self.S, d)
        if self._kind == "linear":
            A, k = self._lin
            return np.linalg.solve(A, k * d)
        return np.array(self.solve([float(x) for x in d]))

    def solve(self, dl: list[float]) -> list[float]:
        """:meth:`__call__` on plain floats: the forces [N] for the gaps ``dl`` [m] (one per
        wheel), the same operations."""
        if self._kind != "mixed":
            import numpy as np

            return self(np.array(dl)).tolist()
        n, hertz, diag = self.n, self._hertz, self._diag
        P = [solve_implicit_contact(c, x, s) for c, x, s in zip(self.contacts, dl, diag)]
        scale = max(abs(x / s) for x, s in zip(dl, diag))  # the force that would close the largest gap [N]
        if max(map(abs, self._residual(dl, P, jacobian=False)[0])) <= 1e-14 * max(scale, max(map(abs, P)), 1e-300):
            return P  # the uncoupled forces already solve it (the usual case: S nearly diagonal)
        R, J = self._residual(dl, P)
        for _ in range(_MAX_NEWTON_N):
            norm = max(abs(r) for r in R)
            if norm <= 1e-14 * max(scale, max(abs(p) for p in P), 1e-300):
                break
            step = _solve_small(J, R)
            lam = 1.0
            while True:
                trial = [P[i] - lam * step[i] for i in range(n)]
                trial = [max(x, 0.0) if hertz[i] else x for i, x in enumerate(trial)]  # a Hertz force is never < 0
                R_trial, J_trial = self._residual(dl, trial)
                if max(abs(r) for r in R_trial) < norm or lam < 1e-6:
                    break
                lam *= 0.5
            if trial == P:
                break
            P, R, J = trial, R_trial, J_trial
        return P


def solve_implicit_contacts(contacts: tuple[ContactParams, ...], d: "np.ndarray", S: "np.ndarray") -> "np.ndarray":
    """Contact forces P [N] of n wheels at the end of an implicit step.

    The step gives the wheel displacements as w = w_pred - S P (S the n x n compliance of
    the step between the wheels, symmetric positive definite); with d = w_pred - u_rail the
    compressions are xi = d - S P, and wheel i's law holds: P_i = law_i(xi_i) (permanent:
    xi_i = 0).  Newton's method on R(P) = 0, from the wheels' uncoupled solutions (exact
    when S is diagonal), with a backtracking line search on |R|; the Jacobian stays
    regular (S is positive definite, every law non-decreasing).  Hertz wheels that lift
    off get P_i = 0 exactly.  Plain floats: n is a handful of wheels, and this runs for
    every evaluation of every step (:class:`ImplicitContacts` prepares S once per step size).
    """
    return ImplicitContacts(contacts, S)(d)

"""Wheel–rail contact (paper Eqs. 7, 16–17): the force of a contact and the implicit solve
inside a step, of one wheel and of n wheels, for every law of :data:`~vehicle_model.contact_laws.LAWS`.

xi = w_wheel - u_rail is the contact compression [m] (Eq. 17 with u_rail = w0 + z),
positive in compression; P [N] is positive in compression.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from .contact_laws import LAWS
from .dense_solve import solve_small
from .params import ContactParams

if TYPE_CHECKING:
    import numpy as np


def contact_force(contact: ContactParams, xi: float) -> float:
    """P(xi) [N] of the contact's law (a unilateral law: 0 off the rail, xi <= 0); permanent
    contact has none (ValueError)."""
    law = LAWS[contact.law]
    if law.unilateral and not xi > 0.0:
        return 0.0
    return law.force(contact, xi)


def static_compression(contact: ContactParams, P: float) -> float:
    """Compression xi [m] carrying a static force P >= 0 [N]; 0 for permanent contact."""
    return LAWS[contact.law].compression(contact, P)


def solve_implicit_contact(contact: ContactParams, d: float, s: float) -> float:
    """Contact force P at the end of an implicit step.

    The step gives the wheel displacement as w = w_pred - s*P (s > 0 the wheel's
    compliance of the step); with d = w_pred - u_rail the compression is xi = d - s*P.
    Solves P = law(d - s*P) (:meth:`~vehicle_model.contact_laws.LawDefinition.implicit`):
      permanent: xi = 0, P = d/s (tension allowed);
      linear:    P = k_c d/(1 + k_c s) (a bilateral spring: tension allowed);
      Hertz:     0 for d <= 0, else Newton on the cubic in y = sqrt(xi).
    """
    law = LAWS[contact.law]
    if law.unilateral and d <= 0.0:
        return 0.0
    return law.implicit(contact, d, s)


#: Newton iterations on the n-wheel contact system; a handful suffice (the step's wheel
#: compliance matrix is nearly diagonal: the wheel masses dominate it).
_MAX_NEWTON_N = 50


class ImplicitContacts:
    """The n-wheel implicit contact solve of one step size: P = solve(d) (see
    :func:`solve_implicit_contacts`), with the step's compliance S prepared once."""

    def __init__(self, contacts: tuple[ContactParams, ...], S: "np.ndarray") -> None:
        import numpy as np

        self.contacts, self.S = tuple(contacts), np.asarray(S, dtype=float)
        self.n = len(self.contacts)
        self.laws = [c.law for c in self.contacts]
        self._defs = [LAWS[law] for law in self.laws]
        self._S = self.S.tolist()
        self._diag = [self._S[i][i] for i in range(self.n)]
        self._unilateral = [law.unilateral for law in self._defs]
        rows = [law.affine(c) for law, c in zip(self._defs, self.contacts)]
        self._linear = None  # every law affine, m_i P_i = k_i xi_i: (diag(m) + k S) P = k d
        if all(row is not None for row in rows):
            m, k = np.array(rows).T
            A = np.diag(m) + k[:, None] * self.S
            # each row scaled by a power of two (exact) to a largest entry in [0.5, 1): a permanent
            # wheel's row (m/N) next to a linear wheel's (1 + k S) would let LAPACK's partial
            # pivoting choose a tiny coupling entry as pivot and lose digits
            r = np.ldexp(1.0, -np.frexp(np.abs(A).max(axis=1))[1])
            self._linear = (r[:, None] * A, r * k)

    def _residual(self, dl: list[float], P: list[float], jacobian: bool = True
                  ) -> tuple[list[float], list[list[float]] | None]:
        """R [N] and (if ``jacobian``) dR/dP of every wheel's row
        (:meth:`~vehicle_model.contact_laws.LawDefinition.residual`)."""
        n, Sl, defs, contacts = self.n, self._S, self._defs, self.contacts
        R = [0.0] * n
        J: list[list[float]] | None = [] if jacobian else None
        for i in range(n):
            row = Sl[i]
            acc = 0  # sum(row[j] * P[j]) as a loop: the same additions, from 0
            for s, p in zip(row, P):
                acc += s * p
            R[i], d_p, d_xi = defs[i].residual(contacts[i], P[i], dl[i] - acc, row[i])
            if J is not None:
                Ji = [-d_xi * s for s in row]
                Ji[i] += d_p
                J.append(Ji)
        return R, J

    def __call__(self, d: "np.ndarray") -> "np.ndarray":
        import numpy as np

        if self._linear is not None:
            A, k = self._linear
            return np.linalg.solve(A, k * d)
        return np.array(self.solve([float(x) for x in d]))

    def solve(self, dl: list[float]) -> list[float]:
        """:meth:`__call__` on plain floats: the forces [N] for the gaps ``dl`` [m] (one per
        wheel), the same operations."""
        if self._linear is not None:
            import numpy as np

            return self(np.array(dl)).tolist()
        n, unilateral, diag = self.n, self._unilateral, self._diag
        P = [solve_implicit_contact(c, x, s) for c, x, s in zip(self.contacts, dl, diag)]
        scale = max(abs(x / s) for x, s in zip(dl, diag))  # the force that would close the largest gap [N]
        if max(map(abs, self._residual(dl, P, jacobian=False)[0])) <= 1e-14 * max(scale, max(map(abs, P)), 1e-300):
            return P  # the uncoupled forces already solve it (the usual case: S nearly diagonal)
        R, J = self._residual(dl, P)
        for _ in range(_MAX_NEWTON_N):
            norm = max(abs(r) for r in R)
            if norm <= 1e-14 * max(scale, max(abs(p) for p in P), 1e-300):
                break
            step = solve_small(J, R)
            lam = 1.0
            while True:
                trial = [P[i] - lam * step[i] for i in range(n)]
                trial = [max(x, 0.0) if unilateral[i] else x for i, x in enumerate(trial)]  # never < 0 off the rail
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
    regular (S is positive definite, every law non-decreasing).  Unilateral (Hertz) wheels
    that lift off get P_i = 0 exactly; when every law is affine it is one linear solve.
    Plain floats: n is a handful of wheels, and this runs for every evaluation of every step
    (:class:`ImplicitContacts` prepares S once per step size).
    """
    return ImplicitContacts(contacts, S)(d)

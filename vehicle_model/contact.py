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


def _law_residual(law: ContactLaw, contact: ContactParams, P: float, xi: float, s: float) -> tuple[float, float, float]:
    """(R, dR/dP_i, dR/dxi) of wheel i's contact equation R = 0, R in N (the permanent
    constraint xi = 0 divided by the wheel's compliance s, so every row compares alike)."""
    if law is ContactLaw.PERMANENT:
        return xi / s, 0.0, 1.0 / s
    if law is ContactLaw.LINEAR:
        return P - contact.k_c * xi, 1.0, -contact.k_c
    if xi > 0.0:
        root = math.sqrt(xi)
        return P - contact.C_H * xi * root, 1.0, -1.5 * contact.C_H * root
    return P, 1.0, 0.0


def solve_implicit_contacts(contacts: tuple[ContactParams, ...], d: "np.ndarray", S: "np.ndarray") -> "np.ndarray":
    """Contact forces P [N] of n wheels at the end of an implicit step.

    The step gives the wheel displacements as w = w_pred - S P (S the n x n compliance of
    the step between the wheels, symmetric positive definite); with d = w_pred - u_rail the
    compressions are xi = d - S P, and wheel i's law holds: P_i = law_i(xi_i) (permanent:
    xi_i = 0).  Newton's method on R(P) = 0, from the wheels' uncoupled solutions (exact
    when S is diagonal), with a backtracking line search on |R|; the Jacobian stays
    regular (S is positive definite, every law non-decreasing).  Hertz wheels that lift
    off get P_i = 0 exactly.
    """
    import numpy as np

    n = len(contacts)
    laws = [c.law for c in contacts]
    if all(law is ContactLaw.PERMANENT for law in laws):
        return np.linalg.solve(S, d)
    if all(law is ContactLaw.LINEAR for law in laws):
        k = np.array([c.k_c for c in contacts])
        return np.linalg.solve(np.eye(n) + k[:, None] * S, k * d)
    P = np.array([solve_implicit_contact(c, float(d[i]), float(S[i, i])) for i, c in enumerate(contacts)])

    def residual(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xi = d - S @ P
        R, J = np.empty(n), np.empty((n, n))
        for i, c in enumerate(contacts):
            r, dP, dxi = _law_residual(laws[i], c, float(P[i]), float(xi[i]), float(S[i, i]))
            R[i] = r
            J[i] = -dxi * S[i]
            J[i, i] += dP
        return R, J

    R, J = residual(P)
    scale = float(np.abs(d / np.diag(S)).max())  # the force that would close the largest gap [N]
    for _ in range(_MAX_NEWTON_N):
        norm = np.abs(R).max()
        if norm <= 1e-14 * max(scale, np.abs(P).max(), 1e-300):
            break
        step = np.linalg.solve(J, R)
        lam = 1.0
        while True:
            trial = P - lam * step
            if any(laws[i] is ContactLaw.HERTZ for i in range(n)):
                hertz = np.array([law is ContactLaw.HERTZ for law in laws])
                trial = np.where(hertz, np.maximum(trial, 0.0), trial)  # a Hertz force is never < 0
            R_trial, J_trial = residual(trial)
            if np.abs(R_trial).max() < norm or lam < 1e-6:
                break
            lam *= 0.5
        if np.array_equal(trial, P):
            break
        P, R, J = trial, R_trial, J_trial
    return P

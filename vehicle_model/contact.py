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

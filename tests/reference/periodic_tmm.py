"""Independent reference: the transfer-matrix method for an infinite beam on periodic point supports.

Written for checking track_model.discrete (issue 22) and sharing no code with it: no finite
elements, no Bloch sum.  The beam between supports is solved exactly, frequency by frequency,
as the first-order system of the state y = (w, theta, M, Q) (Timoshenko; Euler–Bernoulli when
the shear flexibility and the rotary inertia are zero), with complex moduli E(1 + i w beta):

    w' = theta + Q/(kappa G A),  theta' = M/(EI),  M' = -Q - w^2 rho I theta,  Q' = -w^2 rho A w.

A point force F (positive along w) makes Q jump by -F; a support of dynamic stiffness Z makes Q
jump by +Z w.  The period matrix from the load point at s round one bay (field to the next
support, the support, field back to s) has eigenvalues mu, 1/mu: the two with |mu| < 1 span
the waves that decay to the right of the load, the other two those that decay to the left
(Mead 1970).  The jump conditions at the load then give the point receptance.  Statics is the
same at omega = 0.  The pinned–pinned frequency is the first root of a single span with
w = M = 0 at both ends.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq


@dataclass(frozen=True)
class PeriodicBeam:
    """d [m]; EI [N m^2]; shear_flex 1/(kappa G A) [1/N] (0: Euler–Bernoulli); rhoA [kg/m];
    rhoI [kg m] (0: no rotary inertia); beta [s] Kelvin–Voigt on both moduli; support(omega):
    the support's dynamic stiffness [N/m]."""

    d: float
    EI: float
    shear_flex: float
    rhoA: float
    rhoI: float
    beta: float
    support: Callable[[float], complex]


def _field(beam: PeriodicBeam, omega: np.ndarray, length: float) -> np.ndarray:
    """exp(A length) per omega (len(omega), 4, 4): the state at x + length from the state at x,
    beam without supports."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    damp = 1.0 + 1j * omega * beam.beta
    A = np.zeros((omega.size, 4, 4), dtype=complex)
    A[:, 0, 1] = 1.0
    A[:, 0, 3] = beam.shear_flex / damp
    A[:, 1, 2] = 1.0 / (beam.EI * damp)
    A[:, 2, 3] = -1.0
    A[:, 2, 1] = -omega**2 * beam.rhoI
    A[:, 3, 0] = -omega**2 * beam.rhoA
    return expm(A * length)


def _period(beam: PeriodicBeam, omega, s: float) -> np.ndarray:  # noqa: ANN001
    """Per omega the state at s + d from the state at s, s in [0, d): field, support at d, field."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    point = np.tile(np.eye(4, dtype=complex), (omega.size, 1, 1))
    point[:, 3, 0] = [beam.support(w) for w in omega]
    return _field(beam, omega, s) @ point @ _field(beam, omega, beam.d - s)


def point_receptance(beam: PeriodicBeam, omega, s: float) -> np.ndarray:  # noqa: ANN001
    """w(s)/F per omega [rad/s] for a force F e^{i omega t} at s [m] past a support (0 <= s < d)."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    mu, V = np.linalg.eig(_period(beam, omega, s))
    order = np.argsort(np.abs(mu), axis=1)
    V = np.take_along_axis(V, order[:, None, :], axis=2)
    right, left = V[:, :, :2], V[:, :, 2:]  # decaying to the right, to the left
    jump = np.zeros((omega.size, 4, 1), dtype=complex)
    jump[:, 3, 0] = -1.0  # y(s+) - y(s-) for F = 1
    coef = np.linalg.solve(np.concatenate([right, -left], axis=2), jump)
    return (right @ coef[:, :2])[:, 0, 0]


def pinned_pinned(beam: PeriodicBeam, f_lo: float, f_hi: float) -> float:
    """The first frequency [Hz] in (f_lo, f_hi) with a mode of one span with w = M = 0 at both
    ends (undamped), by a sign change of det of F(d)[(w, M), (theta, Q)]."""
    undamped = PeriodicBeam(beam.d, beam.EI, beam.shear_flex, beam.rhoA, beam.rhoI, 0.0, beam.support)

    def det(f: float) -> float:
        F = _field(undamped, 2.0 * math.pi * f, beam.d)[0].real
        return float(np.linalg.det(F[np.ix_([0, 2], [1, 3])]))

    return brentq(det, f_lo, f_hi, xtol=1e-10, rtol=1e-14)


def transfer_receptance(beam: PeriodicBeam, omega: float, s: float, dx: float) -> complex:
    """w(s + dx)/F, dx >= 0 [m], for a force F at s [m] past a support (0 <= s < d)."""
    return complex(transfer_state(beam, omega, s, dx)[0])


def transfer_state(beam: PeriodicBeam, omega: float, s: float, dx: float) -> np.ndarray:
    """The state (w, theta, M, Q) at s + dx, dx >= 0 [m], per unit force at s [m] past a support
    (0 <= s < d): the state just right of the load carried forward through the bays and their
    supports (a support at s + dx itself is not yet crossed)."""
    mu, V = np.linalg.eig(_period(beam, omega, s)[0])
    order = np.argsort(np.abs(mu))
    right, left = V[:, order[:2]], V[:, order[2:]]
    jump = np.array([0.0, 0.0, 0.0, -1.0], dtype=complex)
    y = right @ np.linalg.solve(np.hstack([right, -left]), jump)[:2]
    point = np.eye(4, dtype=complex)
    point[3, 0] = beam.support(omega)
    x, end = s, s + dx
    while True:
        support = (math.floor(x / beam.d) + 1) * beam.d  # the next support ahead of x
        if support >= end:
            return _field(beam, omega, end - x)[0] @ y
        y = point @ (_field(beam, omega, support - x)[0] @ y)
        x = support

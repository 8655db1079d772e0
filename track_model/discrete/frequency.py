"""The periodic track's statics, the ring's Bloch sampling, and the pinned–pinned frequency.

The ring of N bays (:mod:`.cell`) is Bloch-sampled at q_j = 2 pi j/(N d); its flexibility
between two DOFs of a bay is (1/N) sum_j t_a F_j[a, b] conj(t_b), F_j = K_j^-1 -- the
trapezoidal rule of the exact Bloch integral over q (Mead 1996), exponentially convergent in N
while the waves decay.  Under a point load at s the element's clamped–clamped compliance is
added, which makes k^-1(s) exact.  The receptance alpha(f; s) is in :mod:`.modal`.
"""
from __future__ import annotations

import math

import numpy as np

from .cell import Cell, bloch_matrices, bloch_wavenumbers, build_cell, clamped_compliance
from .cell import shape_functions
from .params import DiscreteTrackParams

DEFAULT_N_BAYS = 200  # 120 m at d = 0.6 m: 5e-5 from 240 m near pinned-pinned (tests/test_discrete_convergence.py)
DEFAULT_N_EL = 48  # 1.25 cm elements; pinned-pinned 0.007 % high (the elements converge as h^2)


def pinned_pinned_frequency(p: DiscreteTrackParams) -> float:
    """The pinned–pinned frequency [Hz]: the wave of length 2d with nodes at every support.

    Timoshenko: the lower root in omega^2 of EI k^4 - rho A w^2 - (rho I + EI rho/(kappa G)) k^2 w^2
    + rho^2 I/(kappa G) w^4 = 0, k = pi/d (rotary inertia and shear; e.g. Heckl 2002);
    Euler–Bernoulli: f = k^2 sqrt(EI/(rho A))/(2 pi).
    """
    k = math.pi / p.d
    if not p.timoshenko:
        return k * k * math.sqrt(p.EI / p.rhoA) / (2.0 * math.pi)
    kG = p.kappa * p.G
    a = p.rho**2 * p.I / kG
    b = p.rhoA + (p.rho * p.I + p.EI * p.rho / kG) * k * k
    c = p.EI * k**4
    w2 = 2.0 * c / (b + math.sqrt(b * b - 4.0 * a * c))  # the lower root, without cancellation
    return math.sqrt(w2) / (2.0 * math.pi)


def locate(cell: Cell, s) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    """For positions s [m] past a sleeper (any real s; the bay is periodic): the element index
    and the local coordinate in it [m]."""
    s = np.mod(np.atleast_1d(np.asarray(s, dtype=float)), cell.params.d)
    e = np.minimum((s / cell.h).astype(int), cell.n_el - 1)
    return e, s - e * cell.h


def half_ring(p: DiscreteTrackParams, n_bays: int) -> tuple[np.ndarray, np.ndarray]:
    """The Bloch wavenumbers q_j, j = 0..N/2, and their weights in the ring's sum: the terms of
    q and -q are equal (D_{-q} = D_q^T, c_{-q} = conj(c_q)), so each inner j counts twice."""
    q = bloch_wavenumbers(p, n_bays)
    n_bays = q.size
    q = q[: n_bays // 2 + 1]
    weights = np.full(q.size, 2.0)
    weights[0] = 1.0
    if n_bays % 2 == 0:
        weights[-1] = 1.0
    return q, weights


def static_compliance(p: DiscreteTrackParams, s, n_bays: int = DEFAULT_N_BAYS,  # noqa: ANN001
                      n_el: int = DEFAULT_N_EL) -> np.ndarray:
    """k^-1(s) [m/N]: the rail's static deflection under a unit point load at s [m] past a
    sleeper (each support the pad in series with the ballast), exact for the beam theory."""
    cell = build_cell(p, n_el)
    e, xi = locate(cell, s)
    N = shape_functions(p, cell.h, xi)
    S = flexibility_blocks(cell, n_bays)
    return np.einsum("sa,sab,sb->s", N, S[e], N) + clamped_compliance(p, cell.h, xi)


def flexibility_blocks(cell: Cell, n_bays: int) -> np.ndarray:
    """Per element e the 4x4 real block of the ring's static nodal flexibility on the element's
    DOFs (n_el, 4, 4) [m/N]: k^-1(s) = N(s)^T S_e N(s) + the clamped compliance."""
    q, weights = half_ring(cell.params, n_bays)
    K, _, _ = bloch_matrices(cell, q)
    F = np.linalg.inv(K)
    dofs, wrapped = cell.element_dofs()
    phase = np.exp(1j * q * cell.params.d)
    t = np.where(wrapped[None], phase[:, None, None], 1.0)  # (nq, n_el, 4)
    Fe = F[:, dofs[:, :, None], dofs[:, None, :]]  # (nq, n_el, 4, 4)
    S = np.einsum("j,jea,jeab,jeb->eab", weights, t, Fe, np.conj(t)) / n_bays
    return S.real



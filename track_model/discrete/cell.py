"""One bay of the periodic track as finite elements, and its Bloch-reduced matrices.

The rail over one bay [0, d) is cut into ``n_el`` equal interdependent-interpolation Timoshenko
elements (cubic w, quadratic rotation theta tied by the static shear; Reddy 1997): their shape
functions solve the unloaded static beam exactly, so static nodal values are exact and a point
load inside an element is exact once the element's clamped–clamped compliance is added
(:func:`clamped_compliance`).  With no shear flexibility they are Euler–Bernoulli Hermite cubics.
The support (pad, half-sleeper, ballast) sits at x = 0.  A Bloch wave e^{i q x} (Mead 1970)
ties the node at x = d to the node at 0, so each q gives matrices of size 2 n_el + 1
(w, theta at the nodes 0..n_el-1, then the sleeper's displacement).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import DiscreteTrackParams

# Gauss–Legendre points: w is cubic, so rho*A*w^2 is of degree 6 and 4 points integrate it exactly
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(4)


def _coefficients(p: DiscreteTrackParams, h: float) -> np.ndarray:
    """4x4 matrix from nodal (w0, theta0, wh, thetah) to the cubic's coefficients a0..a3 of w;
    theta = a1 + 6 g a3 + 2 a2 x + 3 a3 x^2 with g = EI/(kappa G A) (zero for EB), from
    the static Timoshenko equations EI theta'' + kappa G A (w' - theta) = 0, (w' - theta)' = 0."""
    g = p.EI * p.shear_flexibility
    H = np.array([[1.0, 0.0, 0.0, 0.0],
                  [0.0, 1.0, 0.0, 6.0 * g],
                  [1.0, h, h * h, h**3],
                  [0.0, 1.0, 2.0 * h, 3.0 * h * h + 6.0 * g]])
    return np.linalg.inv(H)


def shape_functions(p: DiscreteTrackParams, h: float, x) -> np.ndarray:  # noqa: ANN001
    """The rail deflection's shape functions N_a(x), a = w0, theta0, wh, thetah, at local
    positions x in [0, h] [m]; shape (len(x), 4)."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    powers = np.stack([np.ones_like(x), x, x * x, x**3], axis=-1)
    return powers @ _coefficients(p, h)


def element_matrices(p: DiscreteTrackParams, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and consistent mass (4x4) of one rail element of length h [m]: energy
    EI theta'^2 + kappa G A (w' - theta)^2, kinetic rho A w'^2 + rho I theta'^2 (rotary inertia)."""
    Hinv = _coefficients(p, h)
    x = 0.5 * h * (_GAUSS_X + 1.0)
    wq = 0.5 * h * _GAUSS_W
    one, zero = np.ones_like(x), np.zeros_like(x)
    g = p.EI * p.shear_flexibility
    w = np.stack([one, x, x * x, x**3], axis=-1) @ Hinv
    theta = np.stack([zero, one, 2.0 * x, 3.0 * x * x + 6.0 * g], axis=-1) @ Hinv
    curvature = np.stack([zero, zero, 2.0 * one, 6.0 * x], axis=-1) @ Hinv
    a3 = Hinv[3]  # shear strain w' - theta = -6 g a3, constant over the element
    K = p.EI * np.einsum("q,qa,qb->ab", wq, curvature, curvature)
    K += 36.0 * p.EI * g * h * np.outer(a3, a3)  # kappa G A (6 g a3)^2 h, written without 1/(kappa G A)
    M = p.rhoA * np.einsum("q,qa,qb->ab", wq, w, w) + p.rotary_inertia * np.einsum("q,qa,qb->ab", wq, theta, theta)
    return K, M


@dataclass(frozen=True, eq=False)
class Cell:
    """The bay's matrices before the Bloch condition: rail nodes 0..n_el (2 DOFs each), then the
    sleeper.  K_rail is the rail's stiffness (damped by beta_r K_rail), K, C, M the whole bay's."""

    params: DiscreteTrackParams
    n_el: int
    K: np.ndarray
    C: np.ndarray
    M: np.ndarray

    @property
    def h(self) -> float:
        return self.params.d / self.n_el

    @property
    def n_dof(self) -> int:
        """Size of the Bloch-reduced problem: 2 n_el rail DOFs and the sleeper."""
        return 2 * self.n_el + 1

    def element_dofs(self) -> tuple[np.ndarray, np.ndarray]:
        """Per element (n_el, 4): the reduced DOF of each local DOF, and whether it is the node at
        x = d (which carries the Bloch phase e^{i q d})."""
        e = np.arange(self.n_el)[:, None]
        full = 2 * e + np.arange(4)[None, :]
        wrapped = full >= 2 * self.n_el
        return np.where(wrapped, full - 2 * self.n_el, full), wrapped


def build_cell(p: DiscreteTrackParams, n_el: int) -> Cell:
    """Assemble the bay: n_el rail elements, the pad between rail node 0 and the sleeper, the
    ballast under the sleeper."""
    if int(n_el) != n_el or n_el < 1:
        raise ValueError(f"`n_el` must be an integer >= 1 (elements per bay), got {n_el!r}")
    n_el = int(n_el)
    Ke, Me = element_matrices(p, p.d / n_el)
    n_full = 2 * (n_el + 1) + 1
    K, M = np.zeros((n_full, n_full)), np.zeros((n_full, n_full))
    for e in range(n_el):
        sl = slice(2 * e, 2 * e + 4)
        K[sl, sl] += Ke
        M[sl, sl] += Me
    C = p.beta_r * K
    s = n_full - 1  # the sleeper
    pad = np.array([[1.0, -1.0], [-1.0, 1.0]])
    idx = np.ix_([0, s], [0, s])
    K[idx] += p.k_p * pad
    C[idx] += p.c_p * pad
    K[s, s] += p.k_b
    C[s, s] += p.c_b
    M[s, s] += p.m_s
    return Cell(p, n_el, K, C, M)


def bloch_wavenumbers(p: DiscreteTrackParams, n_bays: int) -> np.ndarray:
    """q_j = 2 pi j/(N d), j = 0..N-1 [rad/m]: the waves that fit a ring of N bays."""
    if int(n_bays) != n_bays or n_bays < 1:
        raise ValueError(f"`n_bays` must be an integer >= 1 (bays in the ring), got {n_bays!r}")
    n_bays = int(n_bays)
    return 2.0 * np.pi * np.arange(n_bays) / (n_bays * p.d)


def bloch_transform(cell: Cell, q) -> np.ndarray:  # noqa: ANN001
    """T_q (len(q), n_full, n_dof): full bay DOFs from the reduced ones, u(d) = e^{i q d} u(0)."""
    q = np.atleast_1d(np.asarray(q, dtype=float))
    n, ne = cell.n_dof, cell.n_el
    T = np.zeros((q.size, n + 2, n), dtype=complex)
    rows = np.r_[0:2 * ne, 2 * ne + 2]
    T[:, rows, np.arange(n)] = 1.0
    phase = np.exp(1j * q * cell.params.d)
    T[:, 2 * ne, 0] = phase
    T[:, 2 * ne + 1, 1] = phase
    return T


def bloch_matrices(cell: Cell, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # noqa: ANN001
    """Hermitian K_q, C_q, M_q = T_q^H (K, C, M) T_q, each (len(q), n_dof, n_dof)."""
    T = bloch_transform(cell, q)
    Th = np.conj(np.swapaxes(T, 1, 2))
    return tuple(Th @ X @ T for X in (cell.K, cell.C, cell.M))  # type: ignore[return-value]


def clamped_compliance(p: DiscreteTrackParams, h: float, x) -> np.ndarray:  # noqa: ANN001
    """Static self-compliance [m/N] at x in [0, h] of one element clamped at both ends: what the
    nodal solution misses under a point load inside the element (it is zero at the nodes).
    Two exact elements of lengths x and h - x meet at the load; their free node's 2x2 stiffness
    (Przemieniecki's closed form) is inverted."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    g = p.EI * p.shear_flexibility
    return np.array([_clamped(p.EI, g, h, float(a)) for a in x.ravel()]).reshape(x.shape)


def _clamped(EI: float, g: float, h: float, a: float) -> float:
    """:func:`clamped_compliance` at one point (scalar arithmetic: it runs every time step)."""
    b = h - a
    if not (1e-9 * h < a < (1.0 - 1e-9) * h):  # at a node it is 0 (and 1/a^3 overflows)
        return 0.0
    phi_a, phi_b = 12.0 * g / (a * a), 12.0 * g / (b * b)
    ka, kb = EI / ((1.0 + phi_a) * a**3), EI / ((1.0 + phi_b) * b**3)
    d00 = 12.0 * (ka + kb)
    d01 = 6.0 * (kb * b - ka * a)
    d11 = ka * (4.0 + phi_a) * a * a + kb * (4.0 + phi_b) * b * b
    return d11 / (d00 * d11 - d01 * d01)

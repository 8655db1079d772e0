"""The ring of N bays in complex modal coordinates, with the residual flexibility of the modes left out.

Per Bloch wavenumber q_j (j = 0..N/2; the modes of -q are the conjugates of those of q) the
bay's Hermitian M_j, C_j, K_j (:mod:`.cell`) have undamped modes; on those up to f_cut the
damped first-order system is diagonalised by its right and left eigenvectors (the damping is
not proportional: Kelvin–Voigt rail, pad and ballast dampers).  A mode k has eigenvalue
lambda_k and, for a point load at x = m d + s, the input in_k(s) conj(p) and the output
out_k(s) p with the Bloch phase p = exp(i q_j m d); both are d-periodic in s, given per
element by 4 coefficients on the element's shape functions:

    y_k' = lambda_k y_k + conj(p) in_k(s) P,   w(x) = (1/N) sum_k weight_k Re(p out_k(s) y_k).

The static part of the undamped modes above f_cut is kept as the residual
flexibility R(s) = k^-1(s) - (retained modes' static part), per element a 4x4 quadratic form in
the shape functions plus the element's clamped–clamped compliance (exact statically).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import eig, eigh

from .cell import Cell, bloch_matrices, build_cell, clamped_compliance, shape_functions
from .frequency import DEFAULT_N_BAYS, DEFAULT_N_EL, flexibility_blocks, half_ring, locate
from .params import DiscreteTrackParams

# Hz: undamped modes kept up to here, the rest quasi-static; 1.4e-5 from all modes in
# alpha(f; s) to 3 kHz (tests/test_discrete_convergence.py)
DEFAULT_F_CUT = 60e3


@dataclass(frozen=True, eq=False)
class RingModes:
    """The retained modes of a ring of n_bays bays: lam (K,) [1/s], bloch (K,) index j of q_j,
    weight (K,) 1 or 2 (q and -q), out/inp (n_el, 4, K) per element the output and input
    coefficients on the shape functions (out: the mode's element DOFs w, theta at both nodes),
    residual (n_el, 4, 4) [m/N], sleeper (K,)."""

    cell: Cell
    n_bays: int
    lam: np.ndarray
    bloch: np.ndarray
    weight: np.ndarray
    out: np.ndarray
    inp: np.ndarray
    residual: np.ndarray
    sleeper: np.ndarray  # (K,) the sleeper's displacement in each mode (its bay's phase 1)

    @property
    def params(self) -> DiscreteTrackParams:
        return self.cell.params

    def shapes(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # noqa: ANN001
        """out_k(s), in_k(s) (len(s), K) and the residual flexibility R(s) (len(s),) [m/N]."""
        e, xi = locate(self.cell, s)
        N = shape_functions(self.params, self.cell.h, xi)
        out = np.einsum("sa,sak->sk", N, self.out[e])
        inp = np.einsum("sa,sak->sk", N, self.inp[e])
        R = np.einsum("sa,sab,sb->s", N, self.residual[e], N) + clamped_compliance(self.params, self.cell.h, xi)
        return out, inp, R

    def receptance(self, f, s) -> np.ndarray:  # noqa: ANN001
        """alpha(f; s) [m/N] (len(f), len(s)) of the retained modes plus the residual flexibility."""
        out, inp, R = self.shapes(s)
        iw = 2j * math.pi * np.atleast_1d(np.asarray(f, dtype=float))
        g = self.weight / (iw[:, None] - self.lam[None, :])  # (nf, K)
        return g @ (out * inp).T / self.n_bays + R[None, :]


def _bloch_modes(Kq, Cq, Mq, f_cut: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # noqa: ANN001
    """Eigenvalues, displacement rows X (n, 2m) and input rows G (2m, n) of one Bloch block.

    The undamped modes Phi (K Phi = M Phi Omega^2, Phi^H M Phi = I) up to 2 pi f_cut span the
    basis; in it the damped first-order system z' = [[0, I], [-Omega^2, -Phi^H C Phi]] z +
    [0; Phi^H f] is diagonalised by its right and left eigenvectors (W^H V = I)."""
    w2_max = (2.0 * math.pi * f_cut) ** 2 if math.isfinite(f_cut) else None
    if w2_max is None:
        w2, Phi = eigh(Kq, Mq)
    else:
        w2, Phi = eigh(Kq, Mq, subset_by_value=(-np.inf, w2_max))
    m = w2.size
    S = np.zeros((2 * m, 2 * m), dtype=complex)
    S[:m, m:] = np.eye(m)
    S[m:, :m] = -np.diag(w2)
    S[m:, m:] = -(np.conj(Phi).T @ Cq @ Phi)
    lam, W, V = eig(S, left=True, right=True)
    scale = np.einsum("ik,ik->k", np.conj(W), V)  # w_k^H v_k (W^H V is diagonal)
    G = (np.conj(W).T / scale[:, None])[:, m:] @ np.conj(Phi).T
    return lam, Phi @ V[:m], G


def ring_modes(p: DiscreteTrackParams, n_bays: int = DEFAULT_N_BAYS, n_el: int = DEFAULT_N_EL,
               f_cut: float = DEFAULT_F_CUT) -> RingModes:
    """The ring's modes on the undamped modes up to f_cut [Hz] (all of them: f_cut = inf), and
    the residual flexibility of the rest."""
    if not (f_cut > 0.0):
        raise ValueError(f"`f_cut` must be > 0 Hz (the highest mode kept), got {f_cut!r}")
    cell = build_cell(p, n_el)
    q, wts = half_ring(p, n_bays)
    K, C, M = bloch_matrices(cell, q)
    dofs, wrapped = cell.element_dofs()
    lams, blochs, weights, outs, inps, sleepers = [], [], [], [], [], []
    for j in range(q.size):
        lam, X, G = _bloch_modes(K[j], C[j], M[j], f_cut)
        t = np.where(wrapped, np.exp(1j * q[j] * p.d), 1.0)  # (n_el, 4)
        outs.append(t[:, :, None] * X[dofs])
        inps.append(np.conj(t)[:, :, None] * G.T[dofs])
        lams.append(lam)
        sleepers.append(X[-1])
        blochs.append(np.full(lam.size, j))
        weights.append(np.full(lam.size, wts[j]))
    lam, weight = np.concatenate(lams), np.concatenate(weights)
    out, inp = np.concatenate(outs, axis=2), np.concatenate(inps, axis=2)
    kept = np.einsum("k,eak,ebk->eab", weight / -lam, out, inp).real / n_bays
    residual = flexibility_blocks(cell, n_bays) - kept
    return RingModes(cell, int(n_bays), lam, np.concatenate(blochs), weight, out, inp, residual,
                     np.concatenate(sleepers))


def receptance(p: DiscreteTrackParams, f, s, n_bays: int = DEFAULT_N_BAYS,  # noqa: ANN001
               n_el: int = DEFAULT_N_EL, f_cut: float = DEFAULT_F_CUT) -> np.ndarray:
    """Stationary point receptance alpha(f; s) [m/N], complex, (len(f), len(s)), of the ring of
    n_bays bays (the infinite track as n_bays grows) for frequencies f [Hz] and load positions
    s [m] past a sleeper; force F e^{i omega t}, response alpha F e^{i omega t}.  The modes up
    to f_cut [Hz] and the residual flexibility (f_cut = inf: all, exact for the elements)."""
    return ring_modes(p, n_bays, n_el, f_cut).receptance(f, s)

"""A general linear vehicle  M x'' + C x' + K x = G - e_w P  with one wheel DOF in contact.

x are absolute displacements [m], positive downward; G are the static loads [N] (positive
downward); P is the contact force [N], positive in compression, acting upward on the wheel
degree of freedom ``wheel``.  The paper's chain (Eqs. 8–10) is one instance.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import ChainParams, Gravity


def _matrix(name: str, a: object, n: int | None, unit: str) -> np.ndarray:
    arr = np.array(a, dtype=float)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or (n is not None and arr.shape[0] != n):
        want = f"{n}x{n}" if n else "square"
        raise ValueError(f"`{name}` must be a {want} matrix in {unit}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` must hold finite values in {unit}")
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=0.0):
        raise ValueError(f"`{name}` must be symmetric ({unit})")
    return arr


@dataclass(frozen=True, eq=False)
class LinearVehicle:
    """Mass, damping and stiffness matrices, static loads and the wheel index.

    M  mass matrix [kg], symmetric positive definite
    C  damping matrix [N.s/m], symmetric positive semi-definite
    K  stiffness matrix [N/m], symmetric positive semi-definite
    G  static loads [N], positive downward
    wheel  index of the wheel degree of freedom (0-based)
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    G: np.ndarray
    wheel: int = 0

    def __post_init__(self) -> None:
        M = _matrix("M", self.M, None, "kg")
        n = M.shape[0]
        C = _matrix("C", self.C, n, "N.s/m")
        K = _matrix("K", self.K, n, "N/m")
        if np.any(np.linalg.eigvalsh(M) <= 0):
            raise ValueError("`M` must be positive definite (all masses > 0 kg)")
        for name, A, unit in (("C", C, "N.s/m"), ("K", K, "N/m")):
            lam = np.linalg.eigvalsh(A)
            if lam.min() < -1e-10 * max(1.0, abs(lam).max()):
                raise ValueError(f"`{name}` must be positive semi-definite ({unit})")
        G = np.array(self.G, dtype=float).reshape(-1)
        if G.shape != (n,) or not np.all(np.isfinite(G)):
            raise ValueError(f"`G` must hold {n} finite static loads in N, got {self.G!r}")
        if not (isinstance(self.wheel, (int, np.integer)) and 0 <= int(self.wheel) < n):
            raise ValueError(f"`wheel` must be an index in 0..{n - 1}, got {self.wheel!r}")
        for name, val in (("M", M), ("C", C), ("K", K), ("G", G)):
            val.setflags(write=False)
            object.__setattr__(self, name, val)
        object.__setattr__(self, "wheel", int(self.wheel))

    @property
    def n(self) -> int:
        """Number of degrees of freedom."""
        return self.M.shape[0]

    @property
    def e_w(self) -> np.ndarray:
        """Unit vector of the wheel DOF."""
        e = np.zeros(self.n)
        e[self.wheel] = 1.0
        return e

    @property
    def total_load(self) -> float:
        """Sum of the static loads [N]."""
        return float(self.G.sum())


def chain_vehicle(params: ChainParams) -> LinearVehicle:
    """Matrices of the chain oscillator of Fig. 2 (Eqs. 8–10), wheel = mass 1 (index 0)."""
    n = params.N
    M = np.diag(params.m)
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for i in range(n - 1):
        for A, val in ((K, params.k[i]), (C, params.c[i])):
            A[i, i] += val
            A[i + 1, i + 1] += val
            A[i, i + 1] -= val
            A[i + 1, i] -= val
    if params.gravity is Gravity.WHEEL:
        G = np.zeros(n)
        G[0] = params.P0
    else:
        G = np.array(params.m) * params.g
    return LinearVehicle(M=M, C=C, K=K, G=G, wheel=0)


def gravity_loads(M: np.ndarray, g: float, gravity: Gravity, wheel: int) -> np.ndarray:
    """Static loads G [N] of a general vehicle under gravity g [m/s^2].

    EACH: every degree of freedom carries its own weight, G = g M 1 (the load of a rigid
    translation; m_i g for a lumped mass matrix).  WHEEL: the paper's Eq. 8 convention,
    the total weight g 1^T M 1 at the wheel and the other degrees of freedom weightless.
    All degrees of freedom must be vertical translations for either to be meaningful.
    """
    M = np.asarray(M, dtype=float)
    weights = M @ np.ones(M.shape[0]) * g
    if gravity is Gravity.EACH:
        return weights
    G = np.zeros(M.shape[0])
    G[wheel] = float(weights.sum())
    return G

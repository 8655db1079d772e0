"""A general linear vehicle  M x'' + C x' + K x = G - E P  with its wheels in contact.

x are absolute displacements [m], positive downward; G are the static loads [N] (positive
downward); P_i is the contact force [N] of wheel i, positive in compression, acting upward
on the wheel degree of freedom ``wheels[i]``; E = [e_w1 .. e_wn] selects the wheel DOFs.
The paper's chain (Eqs. 8–10) is the one-wheel instance.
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
    wheel  index of the wheel degree of freedom (0-based): the only one, or the first
    wheels  indices of every wheel DOF in contact, in contact order (default: (wheel,))
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    G: np.ndarray
    wheel: int = 0
    wheels: tuple[int, ...] = ()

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
        wheels = tuple(self.wheels) or (self.wheel,)
        for w in wheels:
            if isinstance(w, bool) or not (isinstance(w, (int, np.integer)) and 0 <= int(w) < n):
                if not self.wheels:
                    raise ValueError(f"`wheel` must be an index in 0..{n - 1}, got {w!r}")
                raise ValueError(f"`wheels` must hold DOF indices in 0..{n - 1}, got {w!r}")
        if len(set(int(w) for w in wheels)) != len(wheels):
            raise ValueError(f"`wheels` must be distinct DOFs, got {list(wheels)}")
        for name, val in (("M", M), ("C", C), ("K", K), ("G", G)):
            val.setflags(write=False)
            object.__setattr__(self, name, val)
        object.__setattr__(self, "wheels", tuple(int(w) for w in wheels))
        object.__setattr__(self, "wheel", int(wheels[0]))

    @property
    def n(self) -> int:
        """Number of degrees of freedom."""
        return self.M.shape[0]

    @property
    def n_contacts(self) -> int:
        """Number of wheels in contact."""
        return len(self.wheels)

    @property
    def e_w(self) -> np.ndarray:
        """Unit vector of the (first) wheel DOF."""
        e = np.zeros(self.n)
        e[self.wheel] = 1.0
        return e

    @property
    def E(self) -> np.ndarray:
        """n x n_contacts: column i selects wheel i's DOF."""
        E = np.zeros((self.n, self.n_contacts))
        E[list(self.wheels), range(self.n_contacts)] = 1.0
        return E

    def with_loads(self, G: np.ndarray) -> "LinearVehicle":
        """The same vehicle under other static loads G [N]."""
        return LinearVehicle(self.M, self.C, self.K, G, self.wheel, self.wheels)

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


def wheel_reactions(K: np.ndarray, loads: np.ndarray, wheels: tuple[int, ...]) -> np.ndarray:
    """Static contact forces [N] on fixed wheels under ``loads`` [N]: the solution of
    [K E; E^T 0] [x; P] = [loads; 0].  ValueError if the vehicle has no static equilibrium
    with its wheels held (a DOF without a spring path to a wheel)."""
    K = np.asarray(K, dtype=float)
    n, m = K.shape[0], len(wheels)
    A = np.zeros((n + m, n + m))
    A[:n, :n] = K
    for i, w in enumerate(wheels):
        A[w, n + i] = A[n + i, w] = 1.0
    try:
        sol = np.linalg.solve(A, np.concatenate([loads, np.zeros(m)]))
    except np.linalg.LinAlgError:
        raise ValueError("vehicle has no static equilibrium on its wheels: `K` with the wheels fixed "
                         "is singular") from None
    return sol[n:]


def gravity_loads(
    M: np.ndarray, g: float, gravity: Gravity, wheel: int, K: np.ndarray | None = None,
    wheels: tuple[int, ...] = (), rotations: tuple[int, ...] = (),
) -> np.ndarray:
    """Static loads G [N] of a general vehicle under gravity g [m/s^2].

    EACH: every degree of freedom carries its own weight, G = g M t with t the rigid
    vertical translation (1 for a vertical displacement, 0 for the DOFs in ``rotations``,
    e.g. a frame's pitch): m_i g for a lumped mass matrix.  WHEEL: the paper's Eq. 8 convention,
    the weight at the wheels and the other degrees of freedom weightless: the total weight
    g 1^T M 1 at the one wheel, or, with several wheels, at each wheel the static reaction
    it carries under EACH (:func:`wheel_reactions`, which needs ``K``): 98.1 kN at each
    wheelset of the paper's bogie, each chain's weight at its wheel for independent chains.
    Every other DOF must be a vertical translation for either to be meaningful.
    """
    M = np.asarray(M, dtype=float)
    t = np.ones(M.shape[0])
    t[list(rotations)] = 0.0
    weights = M @ t * g
    if gravity is Gravity.EACH:
        return weights
    wheels = tuple(wheels) or (wheel,)
    G = np.zeros(M.shape[0])
    if len(wheels) == 1:
        G[wheels[0]] = float(weights.sum())
        return G
    if K is None:
        raise ValueError("the WHEEL gravity convention with several wheels needs `K` (the static reactions)")
    G[list(wheels)] = wheel_reactions(K, weights, wheels)
    return G

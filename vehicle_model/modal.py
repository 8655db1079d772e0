"""Classical modal analysis of the sprung part (paper Eqs. 11–15).

The sprung part is every degree of freedom but the wheel, with the wheel held fixed
(Eq. 9).  Its classical modes diagonalise m and k; they diagonalise c only when the
damping is classical (Caughey & O'Kelly: c m^-1 k symmetric).  The paper's c1, c2 are
not, so the time response is integrated from the coupled equations instead
(:mod:`vehicle_model.newmark`); these data are for inspection.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from .linear import LinearVehicle

#: Relative size of the off-diagonal part of Phi^T c Phi below which damping is classical.
CLASSICAL_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class ModalData:
    """omega [rad/s] ascending; Phi (columns, mass-normalised: Phi^T m Phi = 1);
    M, K, C the modal matrices of Eq. 14; classical: whether C is diagonal."""

    omega: np.ndarray
    Phi: np.ndarray
    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    classical: bool

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.omega / (2.0 * np.pi)

    @property
    def damping_ratios(self) -> np.ndarray:
        """Modal damping ratios from the diagonal of C (exact only if classical)."""
        return np.diag(self.C) / (2.0 * self.omega)


def sprung_modal_analysis(vehicle: LinearVehicle) -> ModalData:
    """Modes of the sprung part with the wheel(s) fixed (Eqs. 11–14)."""
    keep = [i for i in range(vehicle.n) if i not in vehicle.wheels]
    idx = np.ix_(keep, keep)
    m, k, c = vehicle.M[idx], vehicle.K[idx], vehicle.C[idx]
    if not keep:
        empty = np.zeros((0, 0))
        return ModalData(np.zeros(0), empty, empty, empty, empty, True)
    lam, Phi = linalg.eigh(k, m)
    omega = np.sqrt(np.clip(lam, 0.0, None))
    Mm, Km, Cm = (Phi.T @ A @ Phi for A in (m, k, c))
    off = Cm - np.diag(np.diag(Cm))
    scale = max(np.abs(np.diag(Cm)).max(), np.abs(Km).max() * 1e-300, 1e-300)
    classical = bool(np.abs(off).max() <= CLASSICAL_TOL * scale) if Cm.size else True
    return ModalData(omega, Phi, Mm, Km, Cm, classical)

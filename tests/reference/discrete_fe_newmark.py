"""Independent reference: a wheel on a long finite-element track on discrete supports, fixed frame,
implicit Newmark (trapezoidal), absorbing ends.

Written for checking track_model.discrete.moving (issue 22) and sharing no code with it: a finite
beam of n_bays bays (no ring, no Bloch waves, no modes), each bay cut into n_el Timoshenko
elements (Przemieniecki's exact static stiffness; mass consistent with the exact static shapes,
translation and rotary inertia, by 4-point Gauss), a pad, a half-sleeper and the ballast at
every support; the last ``absorb`` metres at each end get dashpots to ground growing as the
square of the depth into the zone, so that the waves leaving the middle do not come back.
Newmark's average acceleration (gamma = 1/2, beta = 1/4: second order, no numerical damping)
with the constant matrix M + h/2 C + h^2/4 K factorised once.  The load enters through the
element's shape functions at the contact (the consistent load vector), and the contact
deflection is the nodal interpolation plus the element's clamped–clamped compliance under the
load (so that the static compliance is exact and smooth in the position: no spurious line at v/h).

The wheel: mass m, applied force F (positive down, as w and u), Hertz P = C_H max(u - w, 0)^1.5,
trapezoidal rule; P at each step end by Newton, w affine in it.  Static equilibrium start.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu


@dataclass(frozen=True)
class FETrack:
    """d [m]; EI [N m^2]; shear_flex 1/(kappa G A) [1/N]; rhoA [kg/m]; rhoI [kg m]; beta [s];
    k_p, c_p, m_s, k_b, c_b the support; n_bays, n_el the mesh; absorb [m], c_abs [N s/m^2]."""

    d: float
    EI: float
    shear_flex: float
    rhoA: float
    rhoI: float
    beta: float
    k_p: float
    c_p: float
    m_s: float
    k_b: float
    c_b: float
    n_bays: int = 160
    n_el: int = 12
    absorb: float = 24.0
    c_abs: float = 2.0e5


def _element(t: FETrack, L: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stiffness, mass, and the map from (w1, th1, w2, th2) to the cubic's coefficients."""
    phi = 12.0 * t.EI * t.shear_flex / L**2
    k = t.EI / ((1.0 + phi) * L**3)
    K = k * np.array([[12, 6 * L, -12, 6 * L], [6 * L, (4 + phi) * L * L, -6 * L, (2 - phi) * L * L],
                      [-12, -6 * L, 12, -6 * L], [6 * L, (2 - phi) * L * L, -6 * L, (4 + phi) * L * L]])
    # exact static fields: w = c0 + c1 x + c2 x^2 + c3 x^3, rotation = c1 + 6 g c3 + 2 c2 x + 3 c3 x^2
    g = t.EI * t.shear_flex
    B = np.array([[1, 0, 0, 0], [0, 1, 0, 6 * g], [1, L, L * L, L**3], [0, 1, 2 * L, 3 * L * L + 6 * g]])
    coef = np.linalg.inv(B)
    gx, gw = np.polynomial.legendre.leggauss(4)
    x, wts = 0.5 * L * (gx + 1.0), 0.5 * L * gw
    Nw = np.stack([x**0, x, x * x, x**3], 1) @ coef
    Nr = np.stack([0 * x, x**0, 2 * x, 3 * x * x + 6 * g], 1) @ coef
    M = t.rhoA * (Nw.T * wts) @ Nw + t.rhoI * (Nr.T * wts) @ Nr
    return K, M, coef


def _clamped_self(t: FETrack, L: float, a: float) -> float:
    """Deflection under a unit load at a of an element clamped at both ends: the two parts
    (lengths a and L - a) as exact elements, their common node solved."""
    if a <= 1e-9 * L or a >= (1 - 1e-9) * L:
        return 0.0
    Ka, Kb = _element(t, a)[0], _element(t, L - a)[0]
    return float(np.linalg.inv(Ka[2:, 2:] + Kb[:2, :2])[0, 0])


class FEWheelTrack:
    """The assembled track and the wheel's time stepping (see the module docstring)."""

    def __init__(self, t: FETrack, h: float) -> None:
        self.t, self.h = t, h
        self.L = L = t.d / t.n_el
        n_nodes = t.n_bays * t.n_el + 1
        self.n_rail = 2 * n_nodes
        n = self.n_rail + t.n_bays + 1  # a support at every bay end
        Ke, Me, self.coef = _element(t, L)
        rows, cols, kv, mv = [], [], [], []
        for e in range(n_nodes - 1):
            idx = np.arange(2 * e, 2 * e + 4)
            rows.append(np.repeat(idx, 4))
            cols.append(np.tile(idx, 4))
            kv.append(Ke.ravel())
            mv.append(Me.ravel())
        r, c = np.concatenate(rows), np.concatenate(cols)
        Kr = sp.coo_matrix((np.concatenate(kv), (r, c)), shape=(n, n)).tocsc()
        M = sp.coo_matrix((np.concatenate(mv), (r, c)), shape=(n, n)).tocsc()
        S, D, Ms = sp.lil_matrix((n, n)), sp.lil_matrix((n, n)), sp.lil_matrix((n, n))
        for j in range(t.n_bays + 1):
            w, z = 2 * j * t.n_el, self.n_rail + j
            for (a, b, sgn) in ((w, w, 1), (z, z, 1), (w, z, -1), (z, w, -1)):
                S[a, b] += sgn * t.k_p
                D[a, b] += sgn * t.c_p
            S[z, z] += t.k_b
            D[z, z] += t.c_b
            Ms[z, z] += t.m_s
        x_nodes = np.arange(n_nodes) * L
        depth = np.maximum(np.maximum(t.absorb - x_nodes, x_nodes - (x_nodes[-1] - t.absorb)), 0.0) / t.absorb
        A = sp.lil_matrix((n, n))
        dashpots = np.repeat(t.c_abs * L * depth**2, 2) * np.tile([1.0, 0.0], n_nodes)  # on w, not theta
        A.setdiag(np.r_[dashpots, np.zeros(t.n_bays + 1)])
        self.K = (Kr + S.tocsc()).tocsc()
        self.C = (t.beta * Kr + D.tocsc() + A.tocsc()).tocsc()
        self.M = (M + Ms.tocsc()).tocsc()
        self.lu = splu((self.M + 0.5 * h * self.C + 0.25 * h * h * self.K).tocsc())
        self.lu_static = splu(self.K)

    def _columns(self, idx: np.ndarray) -> np.ndarray:
        """Columns idx of (M + h/2 C + h^2/4 K)^-1, solved once each (the wheel passes few DOFs)."""
        cache = self.__dict__.setdefault("_cols", {})
        key = int(idx[0])
        if key not in cache:
            unit = np.zeros((self.K.shape[0], idx.size))
            unit[idx, np.arange(idx.size)] = 1.0
            cache[key] = self.lu.solve(unit)
        return cache[key]

    def load(self, x: float) -> tuple[np.ndarray, np.ndarray, float]:
        """DOF indices, shape values at x [m] from the beam's start, the clamped correction."""
        e = min(int(x / self.L), self.t.n_bays * self.t.n_el - 1)
        a = x - e * self.L
        N = np.array([1.0, a, a * a, a**3]) @ self.coef
        return np.arange(2 * e, 2 * e + 4), N, _clamped_self(self.t, self.L, a)

    def run(self, x_start: float, v: float, m: float, F: float, C_H: float, n_steps: int) -> np.ndarray:
        """P [N] at each step end for the wheel from x_start [m] (static equilibrium there)."""
        h, n = self.h, self.K.shape[0]
        idx, N, g = self.load(x_start)
        f = np.zeros(n)
        f[idx] = N * F
        u = self.lu_static.solve(f)
        vel, acc = np.zeros(n), np.zeros(n)
        P = F
        uw, vw = float(N @ u[idx] + g * F) + (F / C_H) ** (2.0 / 3.0), 0.0
        out = np.empty(n_steps)
        for k in range(n_steps):
            idx, N, g = self.load(x_start + v * (k + 1) * h)
            pred = u + h * vel + 0.25 * h * h * acc
            rhs = -(self.C @ (vel + 0.5 * h * acc)) - self.K @ pred
            a_free = self.lu.solve(rhs)
            a_unit = self._columns(idx) @ N  # (M + h/2 C + h^2/4 K)^-1 times the load vector
            w0 = float(N @ (pred[idx] + 0.25 * h * h * a_free[idx]))
            cw = float(0.25 * h * h * N @ a_unit[idx]) + g
            u0 = uw + h * vw + h * h / (4.0 * m) * (2.0 * F - P)
            cu = -h * h / (4.0 * m)
            P1 = P
            for _ in range(50):
                xi = u0 + cu * P1 - w0 - cw * P1
                res = C_H * max(xi, 0.0) ** 1.5 - P1
                step = res / (1.5 * C_H * math.sqrt(max(xi, 0.0)) * (cu - cw) - 1.0)
                P1 -= step
                if abs(step) < 1e-9 * F:
                    break
            acc_new = a_free + a_unit * P1
            u = pred + 0.25 * h * h * acc_new
            vel = vel + 0.5 * h * (acc + acc_new)
            acc = acc_new
            out[k] = P1
            vw1 = vw + h / (2.0 * m) * (2.0 * F - P - P1)
            uw, vw, P = uw + 0.5 * h * (vw + vw1), vw1, P1
        return out

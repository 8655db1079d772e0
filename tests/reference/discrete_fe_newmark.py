"""Independent reference: wheels on a long finite-element track on discrete supports, fixed frame,
implicit Newmark (trapezoidal), absorbing ends.

Written for checking track_model.discrete.moving (issue 22) and sharing no code with it: a finite
beam of n_bays bays (no ring, no Bloch waves, no modes), each bay cut into n_el Timoshenko
elements (Przemieniecki's exact static stiffness; mass consistent with the exact static shapes,
translation and rotary inertia, by 4-point Gauss), a pad, a half-sleeper and the ballast at
every support; the last ``absorb`` metres at each end get dashpots to ground growing as the
square of the depth into the zone, so that the waves leaving the middle do not come back.
Newmark's average acceleration (gamma = 1/2, beta = 1/4: second order, no numerical damping)
with the constant matrix M + h/2 C + h^2/4 K factorised once (banded Cholesky: the DOFs are
numbered along the beam, each sleeper after its support node, so the half-bandwidth is 4; a
step is one banded solve, and four more when a wheel enters an element).  The load enters
through the element's shape functions at the contact (the consistent load vector), and the contact
deflection is the nodal interpolation plus the element's clamped–clamped compliance under the
load (so that the static compliance is exact and smooth in the position: no spurious line at v/h).

The wheels: each a mass m under an applied force F (positive down, as w and u), Hertz
P = C_H max(u - w, 0)^1.5, independent of one another but for the rail, trapezoidal rule; the
wheels' P at each step end by Newton on all of them at once, the rail deflections under the wheels
affine in them (the cross terms through the rail included).  Static equilibrium start.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.linalg import cho_solve_banded, cholesky_banded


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


def _stiffness(t: FETrack, L: float) -> np.ndarray:
    """Przemieniecki's exact static stiffness of a Timoshenko element of length L [m]."""
    phi = 12.0 * t.EI * t.shear_flex / L**2
    k = t.EI / ((1.0 + phi) * L**3)
    return k * np.array([[12, 6 * L, -12, 6 * L], [6 * L, (4 + phi) * L * L, -6 * L, (2 - phi) * L * L],
                         [-12, -6 * L, 12, -6 * L], [6 * L, (2 - phi) * L * L, -6 * L, (4 + phi) * L * L]])


def _element(t: FETrack, L: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stiffness, mass, and the map from (w1, th1, w2, th2) to the cubic's coefficients."""
    K = _stiffness(t, L)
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
    ww = th = wt = 0.0  # the common node's 2x2 stiffness (w, theta): _stiffness's entries, summed
    for length, sign in ((a, -1.0), (L - a, 1.0)):  # the part ending at the node, the one starting there
        phi = 12.0 * t.EI * t.shear_flex / length**2
        k = t.EI / ((1.0 + phi) * length**3)
        ww, wt, th = ww + 12.0 * k, wt + sign * 6.0 * k * length, th + (4.0 + phi) * k * length**2
    return th / (ww * th - wt * wt)


def _banded(A: sp.spmatrix) -> tuple[np.ndarray, bool]:
    """The Cholesky factor of the symmetric positive definite A in LAPACK's lower banded storage."""
    low = sp.tril(A).tocoo()
    ab = np.zeros((int(np.max(low.row - low.col)) + 1, A.shape[0]))
    np.add.at(ab, (low.row - low.col, low.col), low.data)
    return cholesky_banded(ab, lower=True), True


class FEWheelTrack:
    """The assembled track and the wheels' time stepping (see the module docstring)."""

    def __init__(self, t: FETrack, h: float) -> None:
        self.t, self.h = t, h
        self.L = L = t.d / t.n_el
        n_nodes = t.n_bays * t.n_el + 1
        support = np.arange(n_nodes) % t.n_el == 0  # a support at every bay end
        per_node = 2 + support.astype(int)  # w, theta (and the sleeper after a support node)
        first = np.r_[0, np.cumsum(per_node)[:-1]]
        self.node_dofs = np.stack([first, first + 1], 1)  # (n_nodes, 2): w, theta
        w_sup, z = first[support], first[support] + 2
        n = int(first[-1] + per_node[-1])
        Ke, Me, self.coef = _element(t, L)
        el = np.concatenate([self.node_dofs[:-1], self.node_dofs[1:]], 1)  # (n_elements, 4)
        r, c = np.repeat(el, 4, 1).ravel(), np.tile(el, (1, 4)).ravel()
        n_e = el.shape[0]
        Kr = sp.coo_matrix((np.tile(Ke.ravel(), n_e), (r, c)), shape=(n, n)).tocsr()
        M = sp.coo_matrix((np.tile(Me.ravel(), n_e), (r, c)), shape=(n, n)).tocsr()
        pr = np.r_[w_sup, z, w_sup, z]
        pc = np.r_[w_sup, z, z, w_sup]
        sign = np.r_[np.ones(2 * z.size), -np.ones(2 * z.size)]
        S = sp.coo_matrix((t.k_p * sign, (pr, pc)), shape=(n, n)) + sp.coo_matrix(
            (np.full(z.size, t.k_b), (z, z)), shape=(n, n))
        D = sp.coo_matrix((t.c_p * sign, (pr, pc)), shape=(n, n)) + sp.coo_matrix(
            (np.full(z.size, t.c_b), (z, z)), shape=(n, n))
        Ms = sp.coo_matrix((np.full(z.size, t.m_s), (z, z)), shape=(n, n))
        x_nodes = np.arange(n_nodes) * L
        depth = np.maximum(np.maximum(t.absorb - x_nodes, x_nodes - (x_nodes[-1] - t.absorb)), 0.0) / t.absorb
        A = sp.coo_matrix((t.c_abs * L * depth**2, (first, first)), shape=(n, n))  # on w, not theta
        self.K = (Kr + S).tocsr()
        self.C = (t.beta * Kr + D + A).tocsr()
        self.M = (M + Ms).tocsr()
        self.chol = _banded(self.M + 0.5 * h * self.C + 0.25 * h * h * self.K)
        self.chol_static = _banded(self.K)

    def _columns(self, wheel: int, idx: np.ndarray) -> np.ndarray:
        """Columns idx of (M + h/2 C + h^2/4 K)^-1 (n, 4), solved when wheel enters the element;
        only each wheel's current element is kept."""
        cache = self.__dict__.setdefault("_cols", {})
        if wheel not in cache or cache[wheel][0] != int(idx[0]):
            unit = np.zeros((self.K.shape[0], idx.size))
            unit[idx, np.arange(idx.size)] = 1.0
            cache[wheel] = (int(idx[0]), cho_solve_banded(self.chol, unit))
        return cache[wheel][1]

    def load(self, x: float) -> tuple[np.ndarray, np.ndarray, float]:
        """DOF indices, shape values at x [m] from the beam's start, the clamped correction."""
        if not 0.0 <= x <= self.t.n_bays * self.t.d:
            raise ValueError(f"`x` must be on the beam, 0 to {self.t.n_bays * self.t.d} m, got {x}")
        e = min(int(x / self.L), self.t.n_bays * self.t.n_el - 1)
        a = x - e * self.L
        N = np.array([1.0, a, a * a, a**3]) @ self.coef
        return self.node_dofs[e:e + 2].ravel(), N, _clamped_self(self.t, self.L, a)

    def run(self, x_start: float, v: float, m: float, F: float, C_H: float, n_steps: int) -> np.ndarray:
        """P [N] at each step end for one wheel from x_start [m] (static equilibrium there)."""
        return self.run_wheels([x_start], v, m, F, C_H, n_steps)[0]

    def _loads(self, xs: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, float]]:
        loads = [self.load(float(x)) for x in xs]
        firsts = [int(ld[0][0]) for ld in loads]
        if len(set(firsts)) < len(firsts):  # the clamped correction is each wheel's own element's
            raise ValueError(f"`x_starts` must put the wheels in different elements, got {xs}")
        return loads

    def run_wheels(self, x_starts, v: float, m: float, F: float, C_H: float,  # noqa: ANN001
                   n_steps: int) -> np.ndarray:
        """P [N] (n_wheels, n_steps) at each step end for wheels at x_starts [m] at t = 0, all
        moving at v [m/s], each of mass m [kg] under F [N] with Hertz C_H [N/m^1.5]; from the
        static equilibrium of all of them there."""
        h, n = self.h, self.K.shape[0]
        xs = np.asarray(x_starts, dtype=float)
        nw = xs.size
        loads = self._loads(xs)
        f = np.zeros(n)
        for idx, N, _ in loads:
            f[idx] += N * F
        u = cho_solve_banded(self.chol_static, f)
        vel, acc = np.zeros(n), np.zeros(n)
        P = np.full(nw, float(F))
        uw = np.array([N @ u[idx] + g * F for idx, N, g in loads]) + (F / C_H) ** (2.0 / 3.0)
        vw = np.zeros(nw)
        cu, eye = -h * h / (4.0 * m), np.eye(nw)
        out = np.empty((nw, n_steps))
        for k in range(n_steps):
            loads = self._loads(xs + v * (k + 1) * h)
            pred = u + h * vel + 0.25 * h * h * acc
            a_free = cho_solve_banded(self.chol, -(self.C @ (vel + 0.5 * h * acc)) - self.K @ pred)
            cols = [self._columns(i, idx) for i, (idx, _, _) in enumerate(loads)]  # wheel j's unit load: cols[j] @ N_j
            w0 = np.array([N @ (pred[idx] + 0.25 * h * h * a_free[idx]) for idx, N, _ in loads])
            cw = 0.25 * h * h * np.array([[Ni @ cols[j][idx] @ loads[j][1] for j in range(nw)]
                                          for idx, Ni, _ in loads])  # (i, j): at wheel i, load at j
            cw += np.diag([g for _, _, g in loads])
            u0 = uw + h * vw + h * h / (4.0 * m) * (2.0 * F - P)
            P1 = P.copy()
            for _ in range(50):
                xi = u0 + cu * P1 - w0 - cw @ P1
                res = C_H * np.maximum(xi, 0.0) ** 1.5 - P1
                jac = 1.5 * C_H * np.sqrt(np.maximum(xi, 0.0))[:, None] * (cu * eye - cw) - eye
                step = res / jac[0, 0] if nw == 1 else np.linalg.solve(jac, res)
                P1 -= step
                if np.max(np.abs(step)) < 1e-9 * F:
                    break
            acc_new = a_free
            for j in range(nw):
                acc_new += cols[j] @ (loads[j][1] * P1[j])
            u = pred + 0.25 * h * h * acc_new
            vel = vel + 0.5 * h * (acc + acc_new)
            acc = acc_new
            out[:, k] = P1
            vw1 = vw + h / (2.0 * m) * (2.0 * F - P - P1)
            uw, vw, P = uw + 0.5 * h * (vw + vw1), vw1, P1
        return out
